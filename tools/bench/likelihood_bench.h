#pragma once

#include <string>

namespace mocap::bench {

struct LikelihoodBenchOptions {
  std::string body_file;
  int poses = 4096;          // distinct particle poses scored by the fast implementation
  int reference_poses = 48;  // of which the reference scores the first ones
  double seconds = 1.5;      // minimum timing per measurement
  bool json = false;
};

int run_likelihood_bench(const LikelihoodBenchOptions& o);

}  // namespace mocap::bench

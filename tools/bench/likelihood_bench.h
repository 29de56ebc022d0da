#pragma once

#include <string>
#include <vector>

namespace mocap::bench {

struct LikelihoodBenchOptions {
  /// Bodies scored one after the other, each reported under its file's stem ("default", ...);
  /// the bodytrack body (mocap's default with a PARSEC sequence's proportions and flat-ended
  /// parts, as mocap-run builds it) is added when `bodytrack_dir` names a sequence folder.
  std::vector<std::string> body_files;
  std::string bodytrack_dir;
  int poses = 4096;          // distinct particle poses scored by the fast implementation
  int reference_poses = 48;  // of which the reference scores the first ones
  double seconds = 1.5;      // minimum timing per measurement, split over the rounds
  int rounds = 3;            // rounds in which the bodies take turns; each rate is its body's best round
  bool json = false;
};

int run_likelihood_bench(const LikelihoodBenchOptions& o);

}  // namespace mocap::bench

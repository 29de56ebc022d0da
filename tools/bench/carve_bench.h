#pragma once

#include <string>

namespace mocap::bench {

struct CarveBenchOptions {
  std::string body_file;
  double seconds = 1.5;  // minimum timing per measurement of the carver
  bool json = false;
};

int run_carve_bench(const CarveBenchOptions& o);

}  // namespace mocap::bench

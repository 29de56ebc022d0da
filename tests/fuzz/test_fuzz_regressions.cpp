// Every saved fuzz input (tests/fuzz/regressions/<target>/: the inputs that once found a bug,
// and small seeds) replayed through its harness: each must return without a crash, a
// sanitizer report or an exception other than mocap::Error.
#include "fuzz_entry.h"

#include <doctest/doctest.h>

#include <fstream>
#include <iterator>
#include <map>
#include <vector>

#define MOCAP_FUZZ_DECLARE(name) int fuzz_##name(const std::uint8_t*, std::size_t);
MOCAP_FUZZ_DECLARE(bvh)
MOCAP_FUZZ_DECLARE(cal)
MOCAP_FUZZ_DECLARE(opencv_yml)
MOCAP_FUZZ_DECLARE(opencv_json)
MOCAP_FUZZ_DECLARE(dataset)
MOCAP_FUZZ_DECLARE(run_config)
MOCAP_FUZZ_DECLARE(body)
MOCAP_FUZZ_DECLARE(joints_csv)
MOCAP_FUZZ_DECLARE(poses_csv)
MOCAP_FUZZ_DECLARE(rig)
MOCAP_FUZZ_DECLARE(trc)
MOCAP_FUZZ_DECLARE(metrics_json)
MOCAP_FUZZ_DECLARE(qca)
MOCAP_FUZZ_DECLARE(calib_toml)

TEST_CASE("saved fuzz inputs replay cleanly through every harness") {
  const std::map<std::string, int (*)(const std::uint8_t*, std::size_t)> targets = {{"bvh", fuzz_bvh},
                                                                                    {"cal", fuzz_cal},
                                                                                    {"opencv_yml", fuzz_opencv_yml},
                                                                                    {"opencv_json", fuzz_opencv_json},
                                                                                    {"dataset", fuzz_dataset},
                                                                                    {"run_config", fuzz_run_config},
                                                                                    {"body", fuzz_body},
                                                                                    {"joints_csv", fuzz_joints_csv},
                                                                                    {"poses_csv", fuzz_poses_csv},
                                                                                    {"rig", fuzz_rig},
                                                                                    {"trc", fuzz_trc},
                                                                                    {"metrics_json", fuzz_metrics_json},
                                                                                    {"qca", fuzz_qca},
                                                                                    {"calib_toml", fuzz_calib_toml}};
  const std::filesystem::path root = MOCAP_FUZZ_REGRESSION_DIR;
  int replayed = 0;
  for (const auto& [name, fn] : targets) {
    // Always at least the empty input and some garbage.
    const std::vector<std::uint8_t> empty, garbage = {0xff, 0x00, 0x5b, 0x5b, 0x22, 0x0a, 0x80, 0x7f};
    CHECK(fn(empty.data(), 0) == 0);
    CHECK(fn(garbage.data(), garbage.size()) == 0);
    if (!std::filesystem::is_directory(root / name)) continue;
    for (const auto& e : std::filesystem::directory_iterator(root / name)) {
      std::ifstream in(e.path(), std::ios::binary);
      const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      INFO(e.path().string());
      CHECK(fn(bytes.data(), bytes.size()) == 0);
      ++replayed;
    }
  }
  MESSAGE(replayed << " saved inputs replayed");
}

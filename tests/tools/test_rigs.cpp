// Real rigs' files in mocap-run: the same cameras in another calibration format track the same.
#include "mocap/calibration.h"
#include "mocap/dataset.h"
#include "support/test_paths.h"
#include "tools/run_fixture.h"

#include <doctest/doctest.h>
#include <fmt/format.h>

using namespace mocap;
using namespace mocap::test_run;

TEST_CASE("the dataset's cameras as one Pose2Sim Calib.toml track to the same joints (within 0.1 mm)") {
  const Dataset original = Dataset::load(dataset());
  const auto d = test::scratch_dir("rig-calib-toml");
  // The same dataset, its cameras all from one Calib.toml (Rodrigues vectors and all).
  std::filesystem::copy(dataset(), d / "ds", std::filesystem::copy_options::recursive);
  write_pose2sim_calibration(original.camera_models(), d / "ds" / "Calib.toml");
  Dataset converted = Dataset::load(d / "ds");
  for (auto& c : converted.cameras) c.calibration = d / "ds" / "Calib.toml";
  std::filesystem::remove_all(d / "ds" / "calib");
  converted.save(d / "ds");
  REQUIRE(slurp(d / "ds" / "dataset.toml").find("calibration = \"Calib.toml\"") != std::string::npos);
  const Dataset back = Dataset::load(d / "ds");
  REQUIRE(back.cameras.size() == original.cameras.size());
  for (std::size_t k = 0; k < back.cameras.size(); ++k)
    CHECK((back.cameras[k].camera.project({0.2, -0.1, 1.2}) - original.cameras[k].camera.project({0.2, -0.1, 1.2}))
              .norm() < 1e-9);
  REQUIRE(run(fmt::format("--dataset {} --filter hsapf --seed 3 --threads 2 --out {}", dataset().string(),
                          (d / "a").string())) == 0);
  REQUIRE(run(fmt::format("--dataset {} --filter hsapf --seed 3 --threads 2 --out {}", (d / "ds").string(),
                          (d / "b").string())) == 0);
  const auto a = read_joints_csv(d / "a" / "joints.csv"), b = read_joints_csv(d / "b" / "joints.csv");
  REQUIRE(a.size() == b.size());
  double worst = 0;
  for (std::size_t f = 0; f < a.size(); ++f)
    for (std::size_t j = 0; j < kJointCount; ++j) worst = std::max(worst, (a[f][j] - b[f][j]).norm());
  MESSAGE("largest joint difference between the two calibration formats: " << worst * 1000 << " mm");
  CHECK(worst < 1e-4);
}

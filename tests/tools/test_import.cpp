// mocap-import as a user runs it: the real Pose2Sim rig (Qualisys calibration, four videos)
// to a dataset mocap-run reads, the estimated volume seen by every camera, and bad input.
#include "mocap/dataset.h"
#include "mocap/pipeline/import.h"
#include "support/test_paths.h"
#include "tools/run_fixture.h"

#include <doctest/doctest.h>
#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>

using namespace mocap;
using namespace mocap::test_run;

namespace {

int import(const std::string& args, const std::filesystem::path& log) {
  const std::string cmd =
      fmt::format("{} {} > {} 2>&1", (test::bin_dir() / "mocap-import").string(), args, log.string());
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

std::string videos(const std::filesystem::path& dir) {
  std::string s;
  for (int k = 1; k <= 4; ++k) s += fmt::format(" --video {}", (dir / fmt::format("cam0{}.mp4", k)).string());
  return s;
}

}  // namespace

TEST_CASE("the Pose2Sim rig: Calib.qca.txt and four videos to a dataset, the volume in every camera's view") {
  if (!test::have_data("mocap/pose2sim/Calib.qca.txt")) return;
  const auto p2s = test::data_dir() / "mocap/pose2sim";
  const auto d = test::scratch_dir("import-pose2sim");
  REQUIRE(
      import(fmt::format("--calib {}{} --out {}", (p2s / "Calib.qca.txt").string(), videos(p2s), (d / "ds").string()),
             d / "log") == 0);
  const std::string log = slurp(d / "log");
  MESSAGE(log);
  CHECK(log.find("4, 100 frames at 60 fps") != std::string::npos);
  CHECK(log.find("cam01.mp4 is 1080x1920, its calibration 1088x1920") != std::string::npos);
  // Read back as mocap-run reads it.
  const Dataset ds = Dataset::load(d / "ds");
  CHECK(ds.frames == 100);
  CHECK(ds.fps == 60);
  REQUIRE(ds.cameras.size() == 4);
  for (std::size_t k = 0; k < 4; ++k) {
    CHECK(ds.cameras[k].camera.name == fmt::format("cam0{}", k + 1));
    REQUIRE(ds.cameras[k].video);
    CHECK(ds.cameras[k].video->filename() == fmt::format("cam0{}.mp4", k + 1));
  }
  // The volume stands on the floor, holds a person, and is no bigger than 4 m x 4 m; its centre
  // (the treadmill she stands on) is in front of every camera and inside its image.
  CHECK(ds.volume_min.z() == 0.0);
  CHECK(ds.volume_max.z() >= 2.0);
  const Eigen::Vector3d size = ds.volume_max - ds.volume_min;
  CHECK(size.x() >= 1.0);
  CHECK(size.y() >= 1.0);
  CHECK(size.x() <= 4.0);
  CHECK(size.y() <= 4.0);
  const Eigen::Vector3d centre = (ds.volume_min + ds.volume_max) / 2;
  for (const auto& c : ds.cameras) {
    const Eigen::Vector2d uv = c.camera.project({centre.x(), centre.y(), 1.0});
    CHECK(uv.allFinite());
    CHECK(c.camera.in_image(uv));
  }
  const cv::Mat rig = cv::imread((d / "ds" / "rig.png").string());
  CHECK(rig.rows == 480);
  CHECK(rig.cols > 4 * 250);
  // mocap-run on it, a few frames: every camera decodes, the clip's median is the background.
  // (The refined backgrounds track the whole clip first: docs/RESULTS.md measures them here.)
  REQUIRE(run(fmt::format("--dataset {} --filter hsapf --frames 2 --set carve.tolerance=1 --set segmentation.refine=0 "
                          "--out {}",
                          (d / "ds").string(), (d / "run").string())) == 0);
  const std::string runlog = slurp("run.log");
  CHECK(runlog.find("camera cam04: no background plates") != std::string::npos);
  CHECK(json_number(slurp(d / "run" / "metrics.json"), "frames") == 2);
}

TEST_CASE("mocap-import refuses what it cannot use, naming it, and writes nothing") {
  if (!test::have_data("mocap/pose2sim/Calib.qca.txt")) return;
  const auto p2s = test::data_dir() / "mocap/pose2sim";
  const auto d = test::scratch_dir("import-bad");
  const std::string calib = (p2s / "Calib.qca.txt").string();
  struct Case {
    std::string args, expect;
  };
  const Case cases[] = {
      {fmt::format("--calib {} --video {} --out {}", calib, (p2s / "cam01.mp4").string(), (d / "a").string()),
       ""},  // one camera by name: fine
      {fmt::format("--calib {} --video {} --video {} --out {}", calib, (p2s / "cam01.mp4").string(),
                   (p2s / "LICENSE-BSD-3-Clause.txt").string(), (d / "b").string()),
       "4 cameras (cam01, cam02, cam03, cam04) for 2 videos"},
      {fmt::format("--calib {}{} --out {}", (p2s / "cam01.mp4").string(), videos(p2s), (d / "c").string()),
       "not a rig's calibration"},
      {fmt::format("--calib {}{} --offset 0 --offset 1 --out {}", calib, videos(p2s), (d / "e").string()),
       "2 frame offsets for 4 videos"},
      {fmt::format("--calib {}{} --frames 200 --out {}", calib, videos(p2s), (d / "f").string()),
       "200 frames asked for, the cameras have 100"},
      {fmt::format("--calib {}{} --out {}", calib, videos(p2s), (d / "a").string()), "exists (--force replaces it)"},
  };
  for (const auto& c : cases) {
    CAPTURE(c.args);
    const int rc = import(c.args, d / "log");
    const std::string log = slurp(d / "log");
    CAPTURE(log);
    if (c.expect.empty()) {
      CHECK(rc == 0);
      continue;
    }
    CHECK(rc == 1);
    CHECK(log.find(c.expect) != std::string::npos);
  }
  for (const char* name : {"b", "c", "e", "f"}) CHECK(!std::filesystem::exists(d / name));
  for (const auto& e : std::filesystem::directory_iterator(d))
    CHECK(e.path().filename().string().find(".importing") == std::string::npos);
}

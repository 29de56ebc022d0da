// mocap-run as a user runs it: on a dataset folder (rendered masks of a walking subject with
// ground truth), with each tracker, a missing frame of one camera, and bad input.
#include "common/scene.h"
#include "mocap/bvh.h"
#include "mocap/camera.h"
#include "mocap/dataset.h"
#include "support/test_paths.h"

#include <doctest/doctest.h>
#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>

#include <cstdlib>
#include <fstream>
#include <sstream>

using namespace mocap;

namespace {

const BodyModel& body() {
  static const BodyModel b = BodyModel::load(test::config_dir() / "body" / "default.toml");
  return b;
}

constexpr int kFrames = 10;

// A dataset in mocap's format: 4 cameras, rendered masks, ground truth.
const std::filesystem::path& dataset() {
  static const std::filesystem::path dir = [] {
    const auto d = test::scratch_dir("run-dataset");
    const auto cams = tools::room_rig();
    const BodyModel subject = body().varied(11, 0.08);
    std::vector<JointPositions> joints;
    std::vector<Eigen::VectorXd> truth;
    for (int f = 0; f < kFrames; ++f) {
      const Eigen::VectorXd q = tools::walking_motion(body(), f);
      truth.push_back(q);
      joints.push_back(subject.joint_positions(q));
      const auto masks = tools::render_masks(subject, q, cams);
      for (std::size_t c = 0; c < cams.size(); ++c) {
        std::filesystem::create_directories(d / "masks" / cams[c].name);
        cv::imwrite((d / "masks" / cams[c].name / fmt::format("{:04d}.png", f)).string(), masks[c]);
      }
    }
    std::filesystem::create_directories(d / "calib");
    std::filesystem::create_directories(d / "gt");
    std::ofstream toml(d / "dataset.toml");
    toml << "name = \"walk\"\nfps = 25\nframes = " << kFrames << "\n[volume]\nmin = [-1.5, -1.5, 0]\nmax = [1.5, 1.5, 2]\n"
         << "voxel_size = 0.02\n[ground_truth]\njoints = \"gt/joints.csv\"\nangles = \"gt/angles.csv\"\n";
    for (const auto& c : cams) {
      write_opencv_camera(c, d / "calib" / (c.name + ".yml"));
      toml << "[[camera]]\nname = \"" << c.name << "\"\ncalibration = \"calib/" << c.name << ".yml\"\nmasks = \"masks/"
           << c.name << "/%04d.png\"\n";
    }
    toml.close();
    write_joints_csv(d / "gt" / "joints.csv", joints);
    write_poses_csv(d / "gt" / "angles.csv", body(), truth);
    return d;
  }();
  return dir;
}

int run(const std::string& args) {
  const std::string cmd = (test::bin_dir() / "mocap-run").string() + " " + args + " > /dev/null 2> run.log";
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

double json_number(const std::string& json, const std::string& key) {
  const auto at = json.find("\"" + key + "\":");
  REQUIRE(at != std::string::npos);
  return std::atof(json.c_str() + at + key.size() + 3);
}

}  // namespace

TEST_CASE("swapping trackers is one argument; each writes poses, joints and metrics") {
  for (const char* f : {"spf", "apf", "hsapf"}) {
    const auto out = test::scratch_dir(std::string("run-out-") + f);
    REQUIRE(run(fmt::format("--dataset {} --filter {} --out {} --threads 2", dataset().string(), f, out.string())) == 0);
    const std::string m = slurp(out / "metrics.json");
    const double mu = json_number(m, "mean_joint_error_mm");
    MESSAGE(std::string(f) << ": mean joint error " << mu << " mm, mean angle error " << json_number(m, "mean_angle_error_deg")
                           << " deg, " << json_number(m, "fps") << " frames/s");
    CHECK(mu < 150);
    CHECK(json_number(m, "frames") == kFrames);
    CHECK(read_poses_csv(out / "poses.csv", body(), kFrames).size() == kFrames);
    CHECK(read_joints_csv(out / "joints.csv", kFrames).size() == kFrames);
    BvhReadOptions keep;
    keep.skip_tpose = false;
    CHECK(read_bvh(out / "motion.bvh", keep).frames() == kFrames);
    CHECK(!cv::imread((out / "angles.png").string()).empty());
    CHECK(!cv::imread((out / "overlays" / "00000_C1.png").string()).empty());
  }
}

TEST_CASE("a missing frame of one camera: the run goes on and says so") {
  const auto d = test::scratch_dir("run-missing");
  std::filesystem::copy(dataset(), d, std::filesystem::copy_options::recursive);
  std::filesystem::remove(d / "masks" / "C2" / "0004.png");
  const auto out = d / "out";
  REQUIRE(run(fmt::format("--dataset {} --filter apf --out {}", d.string(), out.string())) == 0);
  CHECK(slurp("run.log").find("frame 4:") != std::string::npos);
  CHECK(slurp("run.log").find("C2 sits this frame out") != std::string::npos);
  CHECK(std::filesystem::exists(out / "metrics.json"));
}

TEST_CASE("bad input: a clear message, a non-zero exit, no output") {
  const auto d = test::scratch_dir("run-bad");
  std::filesystem::copy(dataset(), d, std::filesystem::copy_options::recursive);
  std::filesystem::remove(d / "calib" / "C3.yml");
  const auto out = d / "out";
  CHECK(run(fmt::format("--dataset {} --filter hsapf --out {}", d.string(), out.string())) == 1);
  CHECK(slurp("run.log").find("C3.yml") != std::string::npos);
  CHECK_FALSE(std::filesystem::exists(out / "metrics.json"));
  CHECK(run(fmt::format("--dataset {} --filter nosuchfilter", dataset().string())) == 1);
  CHECK(slurp("run.log").find("filter plugin 'nosuchfilter' not found") != std::string::npos);
  CHECK(run("--frobnicate") == 2);
}

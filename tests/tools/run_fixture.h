// The fixture of the mocap-run tests (test_run.cpp, test_outputs.cpp): a dataset in mocap's
// format (4 cameras, rendered masks of a walking subject, ground truth) and helpers.
#pragma once

#include "mocap/bvh.h"
#include "mocap/camera.h"
#include "mocap/dataset.h"
#include "mocap/pipeline/render.h"
#include "mocap/pipeline/scene.h"
#include "support/test_paths.h"

#include <doctest/doctest.h>
#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>

#include <cstdlib>
#include <fstream>
#include <sstream>

namespace mocap::test_run {

using namespace mocap;

inline const BodyModel& body() {
  static const BodyModel b = BodyModel::load(test::config_dir() / "body" / "default.toml");
  return b;
}

constexpr int kFrames = 10;

// A dataset in mocap's format: 4 cameras, rendered masks, ground truth.
inline const std::filesystem::path& dataset() {
  static const std::filesystem::path dir = [] {
    // One per CTest entry (each runs in its own working folder), since entries run in parallel.
    const auto d = test::scratch_dir("run-dataset-" + std::filesystem::current_path().filename().string());
    const auto cams = pipeline::room_rig();
    const BodyModel subject = body().varied(11, 0.08);
    std::vector<JointPositions> joints;
    std::vector<Eigen::VectorXd> truth;
    // Silhouettes by the Embree renderer (test_synth checks it against the pixel-ray reference).
    pipeline::RenderOptions ro;
    ro.room = false;
    ro.noise_sigma = 0;
    const pipeline::SubjectRenderer renderer(cams, ro);
    for (int f = 0; f < kFrames; ++f) {
      const Eigen::VectorXd q = pipeline::walking_motion(body(), f);
      truth.push_back(q);
      joints.push_back(subject.joint_positions(q));
      const auto masks = renderer.render(subject, q, 0, f).masks;
      for (std::size_t c = 0; c < cams.size(); ++c) {
        std::filesystem::create_directories(d / "masks" / cams[c].name);
        cv::imwrite((d / "masks" / cams[c].name / fmt::format("{:04d}.png", f)).string(), masks[c]);
      }
    }
    std::filesystem::create_directories(d / "calib");
    std::filesystem::create_directories(d / "gt");
    std::ofstream toml(d / "dataset.toml");
    toml << "name = \"walk\"\nfps = 25\nframes = " << kFrames
         << "\n[volume]\nmin = [-1.5, -1.5, 0]\nmax = [1.5, 1.5, 2]\n"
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

// The subject calibration (on by default without a body file) is tested by test_calibration and
// by the cases that ask for it; the other runs leave it out, for time. Calibration::as_default
// keeps mocap-run's default.
inline constexpr const char* kNoCalibration = " --set body.calibrate=false";
enum class Calibration { off, as_default };

// mocap-run with `args`, its stderr in run.log; returns the exit code.
inline int run(const std::string& args, Calibration c = Calibration::off) {
  const std::string cmd = (test::bin_dir() / "mocap-run").string() + " " + args +
                          (c == Calibration::off ? kNoCalibration : "") + " > /dev/null 2> run.log";
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline double json_number(const std::string& json, const std::string& key) {
  const auto at = json.find("\"" + key + "\":");
  REQUIRE(at != std::string::npos);
  return std::atof(json.c_str() + at + key.size() + 3);
}

}  // namespace mocap::test_run

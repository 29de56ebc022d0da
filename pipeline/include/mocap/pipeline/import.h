// mocap-import: a runnable dataset folder from a real rig's calibration file and its videos
// (or image patterns), with the capture volume estimated from the cameras (docs/import.md).
#pragma once

#include "mocap/camera.h"
#include "mocap/dataset.h"

#include <Eigen/Core>

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace mocap::pipeline {

struct ImportOptions {
  std::filesystem::path calibration;                      // a rig's file (Qualisys .qca.txt, Pose2Sim Calib.toml)
  std::vector<std::string> videos;                        // per camera: a video file or a printf image pattern
  std::filesystem::path out;                              // the dataset folder to write
  std::optional<Eigen::Vector3d> volume_min, volume_max;  // --volume (default: estimated)
  char up = 'z';  // the calibration world's up axis: 'z' or 'y' (then rotated to z up)
  double voxel_size = 0.02;
  int frames = 0;                  // 0: all that every camera has
  std::vector<int> frame_offsets;  // per camera (default 0)
  bool force = false;              // replace an existing dataset folder
};

struct ImportedCamera {
  std::string name, calibration_camera, source;
  int width = 0, height = 0, frames = 0;
  double fps = 0;
  bool video = false;
};

struct ImportSummary {
  std::vector<ImportedCamera> cameras;
  int frames = 0;
  double fps = 0;
  Eigen::Vector3d volume_min = Eigen::Vector3d::Zero(), volume_max = Eigen::Vector3d::Zero();
  bool volume_estimated = false;
  std::vector<int> cameras_seeing_volume;  // per camera: how many of the volume's lattice points it sees, in %
  std::vector<std::string> warnings;
};

/// The region at least two cameras see (every camera, where that is at least 1 m across), from
/// the floor (z = 0) to 2.2 m, clipped to 4 m x 4 m around its centre.
std::pair<Eigen::Vector3d, Eigen::Vector3d> estimate_volume(const std::vector<Camera>& cameras);

/// Writes out/dataset.toml (through Dataset::save, read back by Dataset::load before it
/// returns), out/rig.png (each camera's first frame with the volume drawn in), and, when the
/// world is rotated to z up, out/calib/Calib.toml. Errors name the file at fault.
ImportSummary import_rig(const ImportOptions& options);

}  // namespace mocap::pipeline

// TRC marker files (Motion Analysis' format, read by OpenSim, Pose2Sim and most biomechanics
// tools): mocap writes its 15 joints as markers, and reads any TRC back.
#pragma once

#include "mocap/body_model.h"

#include <Eigen/Core>

#include <filesystem>
#include <string>
#include <vector>

namespace mocap {

struct TrcData {
  double data_rate = 0;              // frames per second
  std::string units;                 // "mm" or "m" as the file says
  std::vector<std::string> markers;  // names in column order
  std::vector<int> frame_numbers;
  std::vector<double> times;  // seconds
  Eigen::MatrixXd values;     // frames x (3 * markers): X, Y, Z per marker; NaN where a marker is missing
  int frames() const { return int(values.rows()); }
  int marker_index(const std::string& name) const;  // -1 if absent
  /// The marker's position at a frame, in the file's units and axes.
  Eigen::Vector3d at(int frame, int marker) const { return values.block<1, 3>(frame, 3 * marker).transpose(); }
};

/// Reads a TRC file. Every problem (a missing header line, a count that does not match, a
/// value that is not a number, a truncated row) is a mocap::Error naming the file and line.
TrcData read_trc(const std::filesystem::path& file);
TrcData parse_trc(const std::string& text, const std::string& source);

/// Writes the 15 HumanEva joints (kJointNames) as TRC markers, atomically, as OpenSim expects:
/// millimetres, y up (mocap's (x, y, z) become (x, z, -y), the same axes as motion.bvh), frames
/// numbered from 1 at time 0.
void write_joints_trc(const std::filesystem::path& file, const std::vector<JointPositions>& joints, double fps);

}  // namespace mocap

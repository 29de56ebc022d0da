// Pictures a run writes: the paper's Fig. 5 (elbow and knee angles over time), the root's
// trajectory, and overlays of the estimated body on camera images. All written atomically as PNG.
#pragma once

#include "mocap/body_model.h"
#include "mocap/camera.h"

#include <opencv2/core.hpp>

#include <filesystem>
#include <optional>
#include <vector>

namespace mocap::pipeline {

/// Elbow and knee flexion (degrees) over time: the estimate, and the ground truth if given.
void write_angles_plot(const std::filesystem::path& file, const BodyModel& body,
                       const std::vector<Eigen::VectorXd>& estimate, const std::vector<Eigen::VectorXd>* truth,
                       double fps);

/// The root (pelvis joint) over time: a top view (x right, y up, metres) with the capture
/// volume's footprint, and x, y and z against time (metres); the ground truth in green if given.
void write_trajectory_plot(const std::filesystem::path& file, const std::vector<JointPositions>& estimate,
                           const std::vector<JointPositions>* truth, double fps, const Eigen::Vector3d& volume_min,
                           const Eigen::Vector3d& volume_max);

/// The estimated skeleton (the 15 joints and the bones between them) drawn over `image`
/// (grey or colour) as `camera` sees it, the picture then resized by `scale` (0 < scale <= 1).
void write_overlay(const std::filesystem::path& file, const cv::Mat& image, const Camera& camera, const BodyModel& body,
                   const Eigen::VectorXd& pose, double scale = 1.0);

/// Encodes `image` as PNG and writes it atomically.
void write_png(const std::filesystem::path& file, const cv::Mat& image);

}  // namespace mocap::pipeline

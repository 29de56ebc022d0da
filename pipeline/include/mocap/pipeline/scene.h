// Synthetic scenes for the demo and the benchmarks: a person rendered into a voxel grid, and
// particle-like poses around a pose.
#pragma once

#include "mocap/body_model.h"
#include "mocap/camera.h"
#include "mocap/voxel_grid.h"

#include <Eigen/Core>

#include <opencv2/core.hpp>

#include <cstdint>
#include <vector>

namespace mocap::pipeline {

/// A mid-stride walking pose of `body`, standing at (x, y).
Eigen::VectorXd walking_pose(const BodyModel& body, double x = 0, double y = 0);

/// A procedural walk of `body`: at `fps`, 1.1 m/s along +y from y = -0.8 m, with a 1.1 s
/// stride cycle (hips, knees, shoulders, elbows, a little trunk twist and bounce).
Eigen::VectorXd walking_motion(const BodyModel& body, int frame, double fps = 25.0);

/// The occupancy grid of a person in the 3 x 3 x 2 m volume [-1.5, 1.5]^2 x [0, 2]: another
/// subject (the body varied by 10%, from `seed`) in `pose`, voxelized by the reference
/// rasterizer, with 2% holes and scattered spurious foreground near the person (from
/// `noise_seed`, by default `seed`).
VoxelGrid person_grid(const BodyModel& body, const Eigen::VectorXd& pose, double voxel_size, std::uint64_t seed,
                      std::uint64_t noise_seed = ~std::uint64_t(0));

/// `n` poses around `centre`, each DoF moved by N(0, (motion / 2)^2) like propagated particles.
Eigen::MatrixXd perturbed_poses(const BodyModel& body, const Eigen::VectorXd& centre, int n, std::uint64_t seed);

/// Four 640 x 480 cameras about 2.5 m up at the corners of a 5 x 4.4 m room, looking down at
/// the centre, with the lens distortion of bodytrack's cameras (k1 -0.32, k2 0.14).
std::vector<Camera> room_rig();

/// Silhouette masks (0/255) of `body` in `pose` seen by each camera, by casting every pixel's
/// ray at the posed shapes (ellipsoids analytically; other exponents by sampling the ray).
std::vector<cv::Mat> render_masks(const BodyModel& body, const Eigen::VectorXd& pose, const std::vector<Camera>& cams);

}  // namespace mocap::pipeline

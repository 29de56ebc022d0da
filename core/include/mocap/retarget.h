// Retargeting: from a BVH skeleton's motion to mocap's body model.
//
// The 15 HumanEva joints are found among the BVH joints by name (CMU's ASF names or the
// MotionBuilder names of the cgspeed release). The BVH world (y up) becomes mocap's (z up):
// (x, y, z)_bvh -> (x, -z, y). Limb lengths are fitted to the subject: with the angles fixed,
// joint positions are linear in per-axis scales of the body's offsets and joint sites, so
// scales and angles are fitted in turn over a spread of frames; then every frame's angles are
// fitted by Levenberg-Marquardt within the joint limits, starting from the previous frame.
#pragma once

#include "mocap/body_model.h"
#include "mocap/bvh.h"

#include <Eigen/Core>

#include <array>
#include <string>
#include <vector>

namespace mocap {

/// Which BVH joint is each of the 15 HumanEva joints (kJointNames order). Throws a mocap::Error
/// naming the file and the joints it lacks when the skeleton uses neither naming.
std::array<int, 15> map_bvh_joints(const BvhMotion& motion);

/// The 15 joints of a BVH frame in mocap's world (metres, z up).
JointPositions bvh_joints(const BvhMotion& motion, const std::array<int, 15>& map, int frame);

struct RetargetOptions {
  int fit_frames = 40;      // frames (evenly spread) used to fit the limb lengths
  int rounds = 10;          // alternations of scale and angle fits
  bool fit_lengths = true;  // false: keep the body's own lengths
  bool centre = true;       // move the motion: the root's extent centred over (0, 0), the lowest BVH point at z = 0
  bool align = true;        // turn the motion about z so that it travels along +x (when it travels 0.5 m or more)
};

struct Retargeting {
  BodyModel body;                        // the body with fitted limb lengths
  BodyScales scales;                     // the fitted proportions (on the body given)
  std::vector<JointPositions> joints;    // the BVH's joints per frame, mocap world (after centring)
  std::vector<Eigen::VectorXd> poses;    // fitted angles per frame
  std::array<double, 15> residual_mm{};  // mean over frames of each joint's fit error
  double mean_residual_mm = 0;           // mean over joints and frames
  double max_residual_mm = 0;
  double turn = 0;                                  // radians about z, applied first (align)
  Eigen::Vector3d shift = Eigen::Vector3d::Zero();  // then added to every BVH position (centring)
};

Retargeting retarget(const BvhMotion& motion, const BodyModel& body, const RetargetOptions& options = {});

/// The pose of `body` whose joints best reproduce `target` (least squares over the 15 joints,
/// limits respected, rotations of full range wrapped), starting from `start`.
Eigen::VectorXd fit_pose(const BodyModel& body, const JointPositions& target, const Eigen::VectorXd& start,
                         int iterations = 60);

/// Root-mean-square distance between the body's joints in `q` and `target`, metres.
double joint_rms(const BodyModel& body, const Eigen::VectorXd& q, const JointPositions& target);

}  // namespace mocap

// Biovision Hierarchy (BVH) motion capture files: the skeleton, its channels and the motion.
//
// Channels may come in any order per joint; rotations compose in the order listed, each about
// the joint's own (parent-frame) axis: R = R(c1) R(c2) R(c3). A joint's world transform is
// its parent's, moved by OFFSET plus any position channels, then turned by R. End Sites are
// kept as joints without channels (their name is the parent's plus "_end"). CRLF and LF line
// endings both read. Every error names the file, the line and the problem.
#pragma once

#include "mocap/body_model.h"

#include <Eigen/Core>

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace mocap {

enum class BvhChannel { Xposition, Yposition, Zposition, Xrotation, Yrotation, Zrotation };

struct BvhJoint {
  std::string name;
  int parent = -1;
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();  // scaled by the read's unit_scale
  std::vector<BvhChannel> channels;
  int first_channel = 0;  // index of its first channel in a frame's values
  bool end_site = false;
};

struct BvhReadOptions {
  double unit_scale = 1.0;           // multiplies OFFSETs and position channels (e.g. CMU units -> m)
  std::optional<double> frame_time;  // replaces the file's Frame Time (CMU's files say 1/30 s, are 1/120 s)
  bool skip_tpose = true;            // drop a leading synthetic T-pose: whole-number angles, > 10 deg from frame 2
};

struct BvhMotion {
  std::string source;
  std::vector<BvhJoint> joints;  // parents before children
  int channel_count = 0;
  double frame_time = 0;  // seconds
  bool skipped_tpose = false;
  Eigen::MatrixXd values;  // frames x channel_count; rotations in degrees, positions scaled

  int frames() const { return int(values.rows()); }
  int joint_index(const std::string& name) const;  // -1 if absent
  /// World positions of every joint (End Sites included) at a frame.
  std::vector<Eigen::Vector3d> positions(int frame) const;
  /// World rotation of every joint at a frame.
  std::vector<Eigen::Matrix3d> rotations(int frame) const;
};

BvhMotion read_bvh(const std::filesystem::path& file, const BvhReadOptions& options = {});

/// Skeleton names in a written BVH: mocap's own link names, or MotionBuilder / CMU-style names
/// (Hips, Spine, Neck, Head, LeftArm, LeftForeArm, LeftHand, LeftUpLeg, LeftLeg, LeftFoot, ...)
/// that retargeting tools and mocap-synth map by themselves.
enum class BvhNames { Mocap, Cmu };

/// Writes a body model's motion as BVH, atomically, for the field's tools: y up (mocap's
/// (x, y, z) become (x, z, -y)), OFFSETs in metres with the rest pose standing upright, every
/// joint with three rotation channels (the link's own DoFs in their order, exactly, then zeros
/// for the axes it does not turn about), Euler curves unwrapped so that no channel jumps by a
/// full turn between frames, End Sites (or, with BvhNames::Cmu, hand, foot and head joints) at
/// the tip joints. docs/outputs.md has the details and the tools that open it.
void write_body_bvh(const std::filesystem::path& file, const BodyModel& body, const std::vector<Eigen::VectorXd>& poses,
                    double fps, BvhNames names = BvhNames::Mocap);
/// The same from text (`source` names it in messages).
BvhMotion parse_bvh(const std::string& text, const std::string& source, const BvhReadOptions& options = {});

}  // namespace mocap

// The articulated body: a kinematic tree of links, each with its degrees of freedom, joint
// limits and one super-ellipsoid; forward kinematics to the 15 HumanEva joints.
//
// Conventions (docs/body-model.md): metres and radians inside; a body file gives rotation
// limits and motions in degrees. At the zero pose the subject stands upright facing +y, with
// +x to the subject's right and +z up, arms hanging. A link's frame is its parent's frame
// moved by `offset` and then turned by its rotational DoFs in the order listed
// (R = R(dof_1) R(dof_2) ...); translational DoFs (the root's) move it along the parent axes.
#pragma once

#include "mocap/shbm.h"
#include "mocap/super_ellipsoid.h"

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace mocap {

class Config;

enum class DofType { Tx, Ty, Tz, Rx, Ry, Rz };

struct Dof {
  std::string name;
  DofType type = DofType::Rx;
  double sign = 1;          // axis direction, +1 or -1 ("-x" in a body file)
  double min = 0, max = 0;  // limits, radians or metres
  double motion = 0;        // largest expected change between two frames, radians or metres
  int link = -1;
  bool rotational() const { return type == DofType::Rx || type == DofType::Ry || type == DofType::Rz; }
};

struct Link {
  std::string name;
  int parent = -1;  // -1 for the root
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
  std::vector<int> dofs;  // indices into BodyModel::dofs(), in application order
  std::optional<SuperEllipsoid> shape;
};

/// Where a named joint sits: a point fixed in a link's frame.
struct JointSite {
  std::string name;
  int link = -1;
  Eigen::Vector3d at = Eigen::Vector3d::Zero();
};

/// World placement of one link: x_world = R * x_link + p.
struct LinkPose {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
};

/// The number of joints mocap reports (HumanEva's 15).
inline constexpr std::size_t kJointCount = 15;
/// The 15 HumanEva joints, in the order mocap reports them.
inline constexpr std::array<std::string_view, kJointCount> kJointNames = {
    "pelvis", "thorax", "head",  "lshoulder", "lelbow", "lwrist", "rshoulder", "relbow",
    "rwrist", "lhip",   "lknee", "lankle",    "rhip",   "rknee",  "rankle"};
using JointPositions = std::array<Eigen::Vector3d, kJointCount>;

/// Per-axis factors on a body's kinematic vectors (see BodyModel::with_scales).
struct BodyScales {
  std::vector<Eigen::Vector3d> offset;            // per link, on its offset in the parent's frame
  std::array<Eigen::Vector3d, kJointCount> site;  // per joint, on its place in its link's frame
  std::vector<double> girth;                      // per link, on its shape's two cross semi-axes (x, y)
  static BodyScales ones(int links);
};

class BodyModel {
 public:
  /// Reads a body file (TOML). Every problem is a mocap::Error naming file, line and key.
  static BodyModel load(const std::filesystem::path& file);
  static BodyModel from_config(const Config& config);

  const std::string& name() const { return name_; }
  /// The frame rate the DoFs' `motion` values are given for (body file key motion_fps, 25).
  double motion_fps() const { return motion_fps_; }
  /// This body for a sequence at `fps`: every motion scaled by motion_fps() / fps (smooth
  /// motion changes in proportion to the time between frames).
  BodyModel at_frame_rate(double fps) const;
  int dof_count() const { return int(dofs_.size()); }
  int link_count() const { return int(links_.size()); }
  const std::vector<Dof>& dofs() const { return dofs_; }
  const std::vector<Link>& links() const { return links_; }
  const std::array<JointSite, 15>& joints() const { return joints_; }
  /// The hierarchy the body file defines (the paper's refinement hierarchy by default).
  const Shbm& shbm() const { return shbm_; }

  int dof_index(std::string_view name) const;   // -1 if absent
  int link_index(std::string_view name) const;  // -1 if absent

  /// All zeros (clamped into the limits).
  Eigen::VectorXd zero_pose() const;
  /// Zero pose lifted so the lowest joint is `ankle_height` above z = 0, at (x, y).
  Eigen::VectorXd standing_pose(double x = 0, double y = 0, double ankle_height = 0.08) const;
  Eigen::VectorXd clamp(const Eigen::VectorXd& q) const;
  /// Another subject of the same build: every link offset, joint site and shape size scaled by
  /// its own factor in [1 - fraction, 1 + fraction], exponents likewise (kept in (0, 2]),
  /// drawn from `seed`. Data made with it is never scored by the model that made it.
  /// With `lengths` false only the shapes vary (sizes, centres, exponents); the kinematics
  /// (offsets, joint sites) stay, so the varied subject's joints are this body's joints.
  BodyModel varied(std::uint64_t seed, double fraction, bool lengths = true) const;
  /// This body with each link's offset and each joint site multiplied per axis by its own
  /// factors: a subject of other proportions (what retargeting fits). A link's shape follows
  /// the change of its longest vector (centre and long semi-axis) and its girth factor (the
  /// cross semi-axes).
  BodyModel with_scales(const BodyScales& scales, std::string name) const;
  /// This body with link `link`'s shape exponents replaced (each in (0, 2]).
  BodyModel with_shape_exponents(int link, double e1, double e2) const;
  /// This body with link `link`'s shape replaced (semi-axes positive and finite, exponents in (0, 2]).
  BodyModel with_shape(int link, const SuperEllipsoid& shape) const;
  /// This body under another name.
  BodyModel renamed(std::string name) const;
  /// Writes this body as a body file (TOML) that load() reads back to the same model, atomically.
  void save(const std::filesystem::path& file) const;
  bool within_limits(const Eigen::VectorXd& q) const;
  /// Throws mocap::Error if q has the wrong size or a non-finite entry.
  void check_pose(const Eigen::VectorXd& q, std::string_view what) const;

  /// Forward kinematics of every link; `out` must hold link_count() entries.
  void forward(const double* q, LinkPose* out) const;
  std::vector<LinkPose> forward(const Eigen::VectorXd& q) const;
  JointPositions joint_positions(const Eigen::VectorXd& q) const;
  JointPositions joint_positions(const std::vector<LinkPose>& links) const;

 private:
  std::string name_;
  double motion_fps_ = 25;
  std::vector<Dof> dofs_;
  std::vector<Link> links_;
  std::array<JointSite, 15> joints_;
  Shbm shbm_;
};

}  // namespace mocap

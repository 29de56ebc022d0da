// A link's super-ellipsoid placed in the world by a pose: what both rasterizers consume.
#pragma once

#include "mocap/body_model.h"
#include "mocap/super_ellipsoid.h"

#include <Eigen/Core>

#include <span>
#include <vector>

namespace mocap::likelihood {

struct PosedShape {
  const SuperEllipsoid* shape = nullptr;
  Eigen::Matrix3d Rt = Eigen::Matrix3d::Identity();  // world -> shape axes (transpose of the link rotation)
  Eigen::Vector3d c = Eigen::Vector3d::Zero();       // centre in the world

  /// The one way a world point is brought into the shape's frame (all rasterizers use it,
  /// so their inside tests agree bit for bit).
  Eigen::Vector3d to_local(const Eigen::Vector3d& world) const { return Rt * (world - c); }
  bool contains(const Eigen::Vector3d& world) const { return shape->contains(to_local(world)); }
  /// Half extents of the world-axis-aligned box around the shape (it lies in its local box).
  Eigen::Vector3d half_extent() const { return Rt.transpose().cwiseAbs() * shape->semi_axes; }
};

/// `shape` (in its link's frame) placed by the link's world pose.
PosedShape posed(const SuperEllipsoid& shape, const LinkPose& link);

/// Poses the shapes of `links` (links without a shape are skipped). `link_poses` is scratch
/// with BodyModel::link_count() entries.
void pose_shapes(const BodyModel& body, const double* q, std::span<const int> links, std::span<LinkPose> link_poses,
                 std::vector<PosedShape>& out);

/// |D| and |D ∩ Z|: voxel centres inside the union of the shapes (clipped to the volume), and
/// those of them that are occupied.
struct OverlapCounts {
  std::int64_t body = 0;
  std::int64_t overlap = 0;
  bool operator==(const OverlapCounts&) const = default;
};

}  // namespace mocap::likelihood

#include "common/scene.h"

#include "mocap/likelihood/posed_shape.h"
#include "mocap/likelihood/reference.h"
#include "mocap/rng.h"

#include <numbers>

namespace mocap::tools {

Eigen::VectorXd walking_pose(const BodyModel& body, double x, double y) {
  Eigen::VectorXd q = body.standing_pose(x, y);
  constexpr double deg = std::numbers::pi / 180;
  const std::pair<const char*, double> angles[] = {
      {"lhip_flex", 22}, {"rhip_flex", -12}, {"lknee_flex", 35}, {"rknee_flex", 8},  {"lshoulder_flex", -18},
      {"rshoulder_flex", 20}, {"lelbow_flex", 15}, {"relbow_flex", 30}, {"spine_twist", 6}, {"root_yaw", 25}};
  for (const auto& [name, a] : angles)
    if (const int i = body.dof_index(name); i >= 0) q[i] = a * deg;
  return body.clamp(q);
}

VoxelGrid person_grid(const BodyModel& body, const Eigen::VectorXd& pose, double voxel_size, std::uint64_t seed) {
  const VoxelGrid empty = VoxelGrid::covering({-1.5, -1.5, 0.0}, {1.5, 1.5, 2.0}, voxel_size);
  const BodyModel subject = body.varied(seed, 0.10);
  std::vector<LinkPose> lp(std::size_t(subject.link_count()));
  std::vector<likelihood::PosedShape> shapes;
  std::vector<int> all(std::size_t(subject.link_count()));
  for (int l = 0; l < subject.link_count(); ++l) all[std::size_t(l)] = l;
  likelihood::pose_shapes(subject, pose.data(), all, lp, shapes);
  VoxelGrid g = likelihood::reference_rasterize(empty, shapes);
  Rng rng(seed, 0, rng_stage(RngStep::User, 2), 0);
  const auto root = g.index_of(pose.head<3>());
  const int r = int(0.6 / voxel_size);
  for (int y = 0; y < g.ny(); ++y)
    for (int x = 0; x < g.nx(); ++x) {
      const bool near = root && std::abs(x - root->x()) < r && std::abs(y - root->y()) < r;
      for (int z = 0; z < g.nz(); ++z) {
        if (g.get(x, y, z)) {
          if (rng.uniform() < 0.02) g.set(x, y, z, false);  // holes
        } else if (near && rng.uniform() < 0.003) {
          g.set(x, y, z);  // spurious foreground
        }
      }
    }
  return g;
}

Eigen::MatrixXd perturbed_poses(const BodyModel& body, const Eigen::VectorXd& centre, int n, std::uint64_t seed) {
  Eigen::MatrixXd poses(body.dof_count(), n);
  for (int j = 0; j < n; ++j) {
    Rng rng(seed, 0, rng_stage(RngStep::Propagate), std::uint64_t(j));
    for (int i = 0; i < body.dof_count(); ++i) poses(i, j) = centre[i] + 0.5 * body.dofs()[std::size_t(i)].motion * rng.normal();
    poses.col(j) = body.clamp(poses.col(j));
  }
  return poses;
}

}  // namespace mocap::tools

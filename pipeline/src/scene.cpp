#include "mocap/pipeline/scene.h"

#include "mocap/likelihood/posed_shape.h"
#include "mocap/likelihood/reference.h"
#include "mocap/rng.h"

#include <fmt/format.h>

#include <numbers>

namespace mocap::pipeline {

Eigen::VectorXd walking_pose(const BodyModel& body, double x, double y) {
  Eigen::VectorXd q = body.standing_pose(x, y);
  constexpr double deg = std::numbers::pi / 180;
  const std::pair<const char*, double> angles[] = {
      {"lhip_flex", 22},      {"rhip_flex", -12},  {"lknee_flex", 35},  {"rknee_flex", 8},  {"lshoulder_flex", -18},
      {"rshoulder_flex", 20}, {"lelbow_flex", 15}, {"relbow_flex", 30}, {"spine_twist", 6}, {"root_yaw", 25}};
  for (const auto& [name, a] : angles)
    if (const int i = body.dof_index(name); i >= 0) q[i] = a * deg;
  return body.clamp(q);
}

Eigen::VectorXd walking_motion(const BodyModel& body, int frame, double fps) {
  const double t = frame / fps, phase = 2 * std::numbers::pi * t / 1.1;
  constexpr double deg = std::numbers::pi / 180;
  Eigen::VectorXd q = body.standing_pose(0.0, -0.8 + 1.1 * t);
  auto set = [&](const char* name, double degrees) {
    if (const int i = body.dof_index(name); i >= 0) q[i] = degrees * deg;
  };
  const double s = std::sin(phase), c = std::cos(phase);
  set("lhip_flex", 22 * s);
  set("rhip_flex", -22 * s);
  set("lknee_flex", 30 * std::max(0.0, -c) + 5);
  set("rknee_flex", 30 * std::max(0.0, c) + 5);
  set("lshoulder_flex", -18 * s);
  set("rshoulder_flex", 18 * s);
  set("lelbow_flex", 20 - 10 * s);
  set("relbow_flex", 20 + 10 * s);
  set("spine_twist", 5 * s);
  if (const int z = body.dof_index("root_tz"); z >= 0) q[z] += 0.015 * std::cos(2 * phase);
  return body.clamp(q);
}

VoxelGrid person_grid(const BodyModel& body, const Eigen::VectorXd& pose, double voxel_size, std::uint64_t seed,
                      std::uint64_t noise_seed) {
  if (noise_seed == ~std::uint64_t(0)) noise_seed = seed;
  const VoxelGrid empty = VoxelGrid::covering({-1.5, -1.5, 0.0}, {1.5, 1.5, 2.0}, voxel_size);
  const BodyModel subject = body.varied(seed, 0.10);
  std::vector<LinkPose> lp(std::size_t(subject.link_count()));
  std::vector<likelihood::PosedShape> shapes;
  std::vector<int> all(std::size_t(subject.link_count()));
  for (int l = 0; l < subject.link_count(); ++l) all[std::size_t(l)] = l;
  likelihood::pose_shapes(subject, pose.data(), all, lp, shapes);
  VoxelGrid g = likelihood::reference_rasterize(empty, shapes);
  Rng rng(noise_seed, 0, rng_stage(RngStep::User, 2), 0);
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

std::vector<Camera> room_rig() {
  std::vector<Camera> cams;
  const Eigen::Vector3d target(0, 0, 0.9);
  const double xs[4] = {2.5, -2.5, -2.5, 2.5}, ys[4] = {2.2, 2.2, -2.2, -2.2};
  for (int i = 0; i < 4; ++i) {
    Camera c = look_at(fmt::format("C{}", i + 1), {xs[i], ys[i], 2.5}, target, 584.0, 640, 480);
    c.kc = {-0.32, 0.14, 0, 0, 0};
    cams.push_back(c);
  }
  return cams;
}

std::vector<cv::Mat> render_masks(const BodyModel& body, const Eigen::VectorXd& pose, const std::vector<Camera>& cams) {
  std::vector<LinkPose> lp(std::size_t(body.link_count()));
  std::vector<likelihood::PosedShape> shapes;
  std::vector<int> all(std::size_t(body.link_count()));
  for (int l = 0; l < body.link_count(); ++l) all[std::size_t(l)] = l;
  likelihood::pose_shapes(body, pose.data(), all, lp, shapes);
  std::vector<cv::Mat> masks;
  for (const Camera& cam : cams) {
    cv::Mat m(cam.height, cam.width, CV_8U, cv::Scalar(0));
    const Eigen::Vector3d C = cam.centre();
    for (int v = 0; v < cam.height; ++v)
      for (int u = 0; u < cam.width; ++u) {
        const Eigen::Vector3d d = cam.pixel_ray({double(u), double(v)}).direction;
        for (const auto& s : shapes) {
          const Eigen::Vector3d a = s.shape->semi_axes;
          const Eigen::Vector3d o = s.to_local(C).cwiseQuotient(a), dl = (s.Rt * d).cwiseQuotient(a);
          // The ray meets the bounding ellipsoid of the shape's box at all?
          const double A = dl.squaredNorm(), B = o.dot(dl),
                       Cq = o.squaredNorm() - (s.shape->is_ellipsoid() ? 1.0 : 3.0);
          const double disc = B * B - A * Cq;
          if (disc < 0) continue;
          const double t1 = (-B + std::sqrt(disc)) / A;
          if (t1 <= 0) continue;
          if (s.shape->is_ellipsoid()) {
            m.at<std::uint8_t>(v, u) = 255;
            break;
          }
          const double t0 = std::max(0.0, (-B - std::sqrt(disc)) / A);
          bool hit = false;
          for (int k = 0; k <= 64 && !hit; ++k) {
            const double t = t0 + (t1 - t0) * k / 64.0;
            hit = s.contains(C + t * d);
          }
          if (hit) {
            m.at<std::uint8_t>(v, u) = 255;
            break;
          }
        }
      }
    masks.push_back(m);
  }
  return masks;
}

Eigen::MatrixXd perturbed_poses(const BodyModel& body, const Eigen::VectorXd& centre, int n, std::uint64_t seed) {
  Eigen::MatrixXd poses(body.dof_count(), n);
  for (int j = 0; j < n; ++j) {
    Rng rng(seed, 0, rng_stage(RngStep::Propagate), std::uint64_t(j));
    for (int i = 0; i < body.dof_count(); ++i)
      poses(i, j) = centre[i] + 0.5 * body.dofs()[std::size_t(i)].motion * rng.normal();
    poses.col(j) = body.clamp(poses.col(j));
  }
  return poses;
}

}  // namespace mocap::pipeline

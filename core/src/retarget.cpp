#include "mocap/retarget.h"

#include "mocap/error.h"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>

namespace mocap {

namespace {

// kJointNames order; a name ending in "_end" is an End Site (the parent's name plus "_end").
constexpr std::array<const char*, 15> kCmuNames = {"hip",    "lowerneck", "head_end", "lhumerus", "lradius",
                                                   "lwrist", "rhumerus",  "rradius",  "rwrist",   "lfemur",
                                                   "ltibia", "lfoot",     "rfemur",   "rtibia",   "rfoot"};
constexpr std::array<const char*, 15> kMotionBuilderNames = {
    "Hips",      "Neck",      "Head_end", "LeftArm",  "LeftForeArm", "LeftHand", "RightArm", "RightForeArm",
    "RightHand", "LeftUpLeg", "LeftLeg",  "LeftFoot", "RightUpLeg",  "RightLeg", "RightFoot"};

Eigen::Vector3d to_mocap(const Eigen::Vector3d& p) { return {p.x(), -p.z(), p.y()}; }

bool full_turn(const Dof& d) { return d.rotational() && d.max - d.min >= 2 * std::numbers::pi - 1e-9; }

Eigen::VectorXd project(const BodyModel& body, Eigen::VectorXd q) {
  for (int i = 0; i < body.dof_count(); ++i) {
    const Dof& d = body.dofs()[std::size_t(i)];
    if (full_turn(d)) q[i] = std::remainder(q[i], 2 * std::numbers::pi);
    q[i] = std::clamp(q[i], d.min, d.max);
  }
  return q;
}

Eigen::Matrix<double, 45, 1> residual(const BodyModel& body, const Eigen::VectorXd& q, const JointPositions& target) {
  const JointPositions j = body.joint_positions(q);
  Eigen::Matrix<double, 45, 1> r;
  for (int k = 0; k < 15; ++k) r.segment<3>(3 * k) = j[std::size_t(k)] - target[std::size_t(k)];
  return r;
}

}  // namespace

std::array<int, 15> map_bvh_joints(const BvhMotion& motion) {
  std::string missing[2];
  for (int naming = 0; naming < 2; ++naming) {
    const auto& names = naming == 0 ? kCmuNames : kMotionBuilderNames;
    std::array<int, 15> map{};
    bool ok = true;
    for (std::size_t j = 0; j < 15; ++j) {
      map[j] = motion.joint_index(names[j]);
      if (map[j] < 0) {
        ok = false;
        missing[naming] += fmt::format("{}{}", missing[naming].empty() ? "" : ", ", names[j]);
      }
    }
    if (ok) return map;
  }
  throw Error(
      fmt::format("{}: cannot find the 15 HumanEva joints by CMU names (missing {}) or MotionBuilder names "
                  "(missing {})",
                  motion.source, missing[0], missing[1]));
}

JointPositions bvh_joints(const BvhMotion& motion, const std::array<int, 15>& map, int frame) {
  const auto p = motion.positions(frame);
  JointPositions out;
  for (std::size_t j = 0; j < 15; ++j) out[j] = to_mocap(p[std::size_t(map[j])]);
  return out;
}

double joint_rms(const BodyModel& body, const Eigen::VectorXd& q, const JointPositions& target) {
  return std::sqrt(residual(body, q, target).squaredNorm() / 15.0);
}

Eigen::VectorXd fit_pose(const BodyModel& body, const JointPositions& target, const Eigen::VectorXd& start,
                         int iterations) {
  const int n = body.dof_count();
  Eigen::VectorXd q = project(body, start);
  Eigen::Matrix<double, 45, 1> r = residual(body, q, target);
  double cost = r.squaredNorm();
  double lambda = 1e-3;
  Eigen::MatrixXd J(45, n);
  for (int it = 0; it < iterations; ++it) {
    for (int i = 0; i < n; ++i) {
      Eigen::VectorXd qh = q;
      const double h = 1e-6;
      qh[i] += h;
      J.col(i) = (residual(body, qh, target) - r) / h;
    }
    const Eigen::MatrixXd H = J.transpose() * J;
    const Eigen::VectorXd g = J.transpose() * r;
    bool accepted = false;
    while (lambda < 1e10) {
      Eigen::MatrixXd A = H;
      A.diagonal() += lambda * (H.diagonal().array() + 1e-9).matrix();
      const Eigen::VectorXd qn = project(body, q - A.ldlt().solve(g));
      const auto rn = residual(body, qn, target);
      if (rn.squaredNorm() < cost) {
        const double gain = cost - rn.squaredNorm();
        q = qn;
        r = rn;
        cost = rn.squaredNorm();
        lambda = std::max(lambda / 3, 1e-9);
        accepted = true;
        if (gain < 1e-12 * (1 + cost)) return q;
        break;
      }
      lambda *= 4;
    }
    if (!accepted) break;
  }
  return q;
}

namespace {

// Fits a frame from scratch: the root over the pelvis, every heading tried.
Eigen::VectorXd fit_from_scratch(const BodyModel& body, const JointPositions& target) {
  Eigen::VectorXd best;
  double best_rms = 1e300;
  const int yaw = body.dof_index("root_yaw");
  for (int k = 0; k < 12; ++k) {
    Eigen::VectorXd q = body.standing_pose(target[0].x(), target[0].y());
    for (const int d : body.links()[0].dofs)
      if (body.dofs()[std::size_t(d)].type == DofType::Tz) q[d] = target[0].z();
    if (yaw >= 0) q[yaw] = std::remainder(k * std::numbers::pi / 6, 2 * std::numbers::pi);
    q = fit_pose(body, target, q, 100);
    const double rms = joint_rms(body, q, target);
    if (rms < best_rms) {
      best_rms = rms;
      best = q;
    }
  }
  return best;
}

// With the angles fixed, a joint is the root's position plus, along its chain, each link's
// rotation times its per-axis scaled offset (and the joint site's): linear in the scales.
// Unknowns: 3 per link offset, 3 per joint site, and each frame's root position (so the root
// does not hold the scales where the previous angle fit left them).
BodyScales fit_scales(const BodyModel& body, const std::vector<Eigen::VectorXd>& poses,
                      const std::vector<JointPositions>& targets) {
  const int L = body.link_count(), m = 3 * (L + 15), n = m + 3 * int(poses.size());
  Eigen::MatrixXd AtA = Eigen::MatrixXd::Zero(n, n);
  Eigen::VectorXd Atb = Eigen::VectorXd::Zero(n);
  for (std::size_t f = 0; f < poses.size(); ++f) {
    const auto links = body.forward(poses[f]);
    for (std::size_t j = 0; j < 15; ++j) {
      const JointSite& site = body.joints()[j];
      Eigen::MatrixXd A = Eigen::MatrixXd::Zero(3, n);
      auto add = [&](int frame_link, int unknown, const Eigen::Vector3d& v) {
        for (int a = 0; a < 3; ++a) A.col(3 * unknown + a) += links[std::size_t(frame_link)].R.col(a) * v[a];
      };
      add(site.link, L + int(j), site.at);
      for (int k = site.link; body.links()[std::size_t(k)].parent >= 0; k = body.links()[std::size_t(k)].parent)
        add(body.links()[std::size_t(k)].parent, k, body.links()[std::size_t(k)].offset);
      A.middleCols<3>(m + 3 * int(f)).setIdentity();
      const Eigen::Vector3d& b = targets[f][j];
      AtA += A.transpose() * A;
      Atb += A.transpose() * b;
    }
  }
  // A weak pull towards 1 keeps the scales no joint depends on (zero components) where they are.
  const double lambda = 1e-4 * double(poses.size());
  AtA.diagonal().head(m).array() += lambda;
  Atb.head(m).array() += lambda;
  const Eigen::VectorXd s = AtA.ldlt().solve(Atb).head(m).cwiseMax(0.3).cwiseMin(3.0);
  BodyScales out = BodyScales::ones(L);
  for (int l = 0; l < L; ++l) out.offset[std::size_t(l)] = s.segment<3>(3 * l);
  for (int j = 0; j < 15; ++j) out.site[std::size_t(j)] = s.segment<3>(3 * (L + j));
  return out;
}

}  // namespace

Retargeting retarget(const BvhMotion& motion, const BodyModel& body, const RetargetOptions& options) {
  if (motion.frames() < 1) throw Error(fmt::format("{}: no frames to retarget", motion.source));
  const auto map = map_bvh_joints(motion);
  Retargeting out{body, BodyScales::ones(body.link_count()), {}, {}, {}, 0, 0, 0, Eigen::Vector3d::Zero()};
  out.joints.resize(std::size_t(motion.frames()));
  double lowest = 1e300;
  for (int f = 0; f < motion.frames(); ++f) {
    out.joints[std::size_t(f)] = bvh_joints(motion, map, f);
    for (const auto& p : motion.positions(f)) lowest = std::min(lowest, p.y());
  }
  const Eigen::Vector2d travel = (out.joints.back()[0] - out.joints.front()[0]).head<2>();
  if (options.align && travel.norm() >= 0.5) {
    out.turn = -std::atan2(travel.y(), travel.x());
    const Eigen::Matrix3d Rz = Eigen::AngleAxisd(out.turn, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    for (auto& frame : out.joints)
      for (auto& p : frame) p = Rz * p;
  }
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(1e300), hi = -lo;
  for (const auto& frame : out.joints) {
    lo = lo.cwiseMin(frame[0].head<2>());
    hi = hi.cwiseMax(frame[0].head<2>());
  }
  if (options.centre) {
    out.shift.head<2>() = -(lo + hi) / 2;
    out.shift.z() = -lowest;
    for (auto& frame : out.joints)
      for (auto& p : frame) p += out.shift;
  }
  for (const auto& frame : out.joints)
    for (const auto& p : frame)
      if (!p.allFinite()) throw Error(fmt::format("{}: a joint position is not finite", motion.source));

  // Limb lengths: alternate angle fits and linear scale fits over a spread of frames.
  out.scales = BodyScales::ones(body.link_count());
  if (options.fit_lengths) {
    const int m = std::clamp(options.fit_frames, 1, motion.frames());
    std::vector<JointPositions> targets;
    for (int k = 0; k < m; ++k)
      targets.push_back(out.joints[std::size_t(k * (motion.frames() - 1) / std::max(1, m - 1))]);
    std::vector<Eigen::VectorXd> poses(targets.size());
    for (int round = 0; round < options.rounds; ++round) {
      for (std::size_t k = 0; k < targets.size(); ++k)
        poses[k] = round == 0 ? fit_from_scratch(out.body, targets[k]) : fit_pose(out.body, targets[k], poses[k], 100);
      out.scales = fit_scales(body, poses, targets);
      out.body = body.with_scales(out.scales, fmt::format("{} fitted to {}", body.name(),
                                                          std::filesystem::path(motion.source).filename().string()));
    }
  }

  // Every frame, from the previous one; from scratch when that fits badly (a jump).
  out.poses.resize(out.joints.size());
  std::array<double, 15> sum{};
  for (std::size_t f = 0; f < out.joints.size(); ++f) {
    const auto& target = out.joints[f];
    Eigen::VectorXd q = f == 0 ? fit_from_scratch(out.body, target) : fit_pose(out.body, target, out.poses[f - 1]);
    if (f > 0 && joint_rms(out.body, q, target) > 0.05) {
      const Eigen::VectorXd fresh = fit_from_scratch(out.body, target);
      if (joint_rms(out.body, fresh, target) < joint_rms(out.body, q, target)) q = fresh;
    }
    out.poses[f] = q;
    const JointPositions got = out.body.joint_positions(q);
    for (std::size_t j = 0; j < 15; ++j) {
      const double e = 1000 * (got[j] - target[j]).norm();
      sum[j] += e;
      out.max_residual_mm = std::max(out.max_residual_mm, e);
    }
  }
  for (std::size_t j = 0; j < 15; ++j) {
    out.residual_mm[j] = sum[j] / double(out.joints.size());
    out.mean_residual_mm += out.residual_mm[j] / 15;
  }
  return out;
}

}  // namespace mocap

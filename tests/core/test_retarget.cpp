// Retargeting: a body fitted to poses it can reach exactly (known poses back), the joint maps
// of both namings, a saved body reading back, and CMU 02_01 with its per-joint residuals.
#include "mocap/bvh.h"
#include "mocap/error.h"
#include "mocap/retarget.h"
#include "support/test_paths.h"

#include <doctest/doctest.h>
#include <fmt/format.h>

#include <numbers>

using namespace mocap;

namespace {
const BodyModel& body() {
  static const BodyModel b = BodyModel::load(test::config_dir() / "body" / "default.toml");
  return b;
}
constexpr double kDeg = std::numbers::pi / 180;
constexpr double kCmuUnit = 0.056444;
}  // namespace

TEST_CASE("fit_pose recovers a known pose from its joints") {
  Eigen::VectorXd truth = body().standing_pose(0.3, -0.2);
  const std::pair<const char*, double> set[] = {{"root_yaw", 70},         {"lhip_flex", 30},   {"lknee_flex", 45},
                                                {"rshoulder_flex", 50},   {"relbow_flex", 60}, {"spine_flex", 10},
                                                {"lshoulder_abduct", 30}, {"rhip_abduct", 10}, {"root_pitch", 5}};
  for (const auto& [n, a] : set) truth[body().dof_index(n)] = a * kDeg;
  const JointPositions target = body().joint_positions(truth);
  Eigen::VectorXd start = body().standing_pose(0.25, -0.15);
  start[body().dof_index("root_yaw")] = 50 * kDeg;
  const Eigen::VectorXd q = fit_pose(body(), target, start, 200);
  CHECK(joint_rms(body(), q, target) < 1e-4);
  CHECK(body().within_limits(q));
}

TEST_CASE("link scales: a body with other lengths is recovered by the scale fit") {
  BodyScales s = BodyScales::ones(body().link_count());
  s.offset[std::size_t(body().link_index("l_shin"))].z() = 1.1;      // a longer left thigh
  s.offset[std::size_t(body().link_index("head"))].z() = 0.92;       // a shorter torso
  s.site[1].z() = 0.92;                                              // (the thorax with it)
  s.offset[std::size_t(body().link_index("r_upperarm"))].x() = 1.1;  // a wider right shoulder
  const BodyModel other = body().with_scales(s, "other");
  CHECK(other.joint_positions(other.zero_pose())[10].z() ==
        doctest::Approx(body().joint_positions(body().zero_pose())[10].z() - 0.043));
  // A BVH-like motion of the other body: write it as BVH, read it back, retarget.
  std::vector<Eigen::VectorXd> poses;
  const int frames = test::kSanitized ? 12 : 30;  // (Eigen's small products run slowly under the sanitizers)
  for (int f = 0; f < frames; ++f) {
    Eigen::VectorXd q = other.standing_pose(0.01 * f, 0);
    q[other.dof_index("lhip_flex")] = 30 * std::sin(0.2 * f) * kDeg;
    q[other.dof_index("rhip_flex")] = -30 * std::sin(0.2 * f) * kDeg;
    q[other.dof_index("lknee_flex")] = (20 + 20 * std::cos(0.2 * f)) * kDeg;
    q[other.dof_index("lshoulder_flex")] = 40 * std::sin(0.1 * f) * kDeg;
    q[other.dof_index("relbow_flex")] = 50 * kDeg;
    q[other.dof_index("spine_twist")] = 10 * std::sin(0.3 * f) * kDeg;
    poses.push_back(q);
  }
  const auto file = test::scratch_dir("retarget") / "other.bvh";
  write_body_bvh(file, other, poses, 30);
  BvhMotion m = read_bvh(file);
  // Name the joints as CMU does, so map_bvh_joints finds them.
  const std::pair<const char*, const char*> names[] = {
      {"pelvis", "hip"},           {"head", "lowerneck"},       {"head_end", "head_end"},   {"l_upperarm", "lhumerus"},
      {"l_forearm", "lradius"},    {"l_forearm_end", "lwrist"}, {"r_upperarm", "rhumerus"}, {"r_forearm", "rradius"},
      {"r_forearm_end", "rwrist"}, {"l_thigh", "lfemur"},       {"l_shin", "ltibia"},       {"l_shin_end", "lfoot"},
      {"r_thigh", "rfemur"},       {"r_shin", "rtibia"},        {"r_shin_end", "rfoot"}};
  for (auto& j : m.joints)
    for (const auto& [from, to] : names)
      if (j.name == from) {
        j.name = to;
        break;
      }
  // The End Sites of the writer sit at the tip joints (head top, wrists, ankles), as retargeting expects.
  RetargetOptions o;
  o.centre = false;
  o.align = false;
  const Retargeting r = retarget(m, body(), o);
  CHECK(r.mean_residual_mm < 2.0);
  CHECK(r.scales.offset[std::size_t(body().link_index("l_shin"))].z() == doctest::Approx(1.1).epsilon(0.01));
  CHECK(r.scales.site[1].z() == doctest::Approx(0.92).epsilon(0.01));  // the thorax
  CHECK(r.scales.offset[std::size_t(body().link_index("r_upperarm"))].x() == doctest::Approx(1.1).epsilon(0.01));
}

TEST_CASE("a body saved and loaded is the same body") {
  const BodyModel v = body().varied(5, 0.1);
  const auto file = test::scratch_dir("retarget") / "saved.toml";
  v.save(file);
  const BodyModel w = BodyModel::load(file);
  REQUIRE(w.dof_count() == v.dof_count());
  CHECK(w.shbm().size() == v.shbm().size());
  Eigen::VectorXd q = v.standing_pose();
  q[v.dof_index("lelbow_flex")] = 1.0;
  const auto a = v.joint_positions(q), b = w.joint_positions(q);
  for (std::size_t j = 0; j < 15; ++j) CHECK((a[j] - b[j]).norm() < 1e-12);
  for (int l = 0; l < v.link_count(); ++l) {
    CHECK(w.links()[std::size_t(l)].shape->e1 == v.links()[std::size_t(l)].shape->e1);
    CHECK(w.links()[std::size_t(l)].shape->semi_axes == v.links()[std::size_t(l)].shape->semi_axes);
  }
  for (int d = 0; d < v.dof_count(); ++d)
    CHECK(w.dofs()[std::size_t(d)].max == doctest::Approx(v.dofs()[std::size_t(d)].max));
}

TEST_CASE("a skeleton with neither naming is refused, naming the joints it lacks") {
  BvhMotion m = parse_bvh(
      "HIERARCHY\nROOT a\n{\n OFFSET 0 0 0\n CHANNELS 3 Xposition Yposition Zposition\n}\nMOTION\n"
      "Frames: 1\nFrame Time: 0.1\n0 0 0\n",
      "odd.bvh");
  CHECK_THROWS_WITH_AS(map_bvh_joints(m), doctest::Contains("odd.bvh: cannot find the 15 HumanEva joints"), Error);
}

TEST_CASE("CMU 02_01 retargets with a mean joint residual under 25 mm") {
  if (!test::have_data("mocap/cmu/02_01.bvh")) return;
  BvhReadOptions o;
  o.unit_scale = kCmuUnit;
  o.frame_time = 1.0 / 120;
  BvhMotion m = read_bvh(test::data_dir() / "mocap/cmu/02_01.bvh", o);
  if (test::kSanitized) m.values = Eigen::MatrixXd(m.values.topRows(20));  // a sixth of a second of the walk
  const Retargeting r = retarget(m, body());
  std::string report;
  for (std::size_t j = 0; j < 15; ++j) report += fmt::format(" {} {:.1f}", kJointNames[j], r.residual_mm[j]);
  MESSAGE("02_01 residual per joint (mm):" << report << "; mean " << r.mean_residual_mm << ", max "
                                           << r.max_residual_mm);
  CHECK(r.mean_residual_mm < 25);
  for (std::size_t j = 0; j < 15; ++j) CHECK(r.residual_mm[j] < 25);
  CHECK(r.poses.size() == (test::kSanitized ? 20u : 343u));
  for (const auto& q : r.poses) CHECK(r.body.within_limits(q));
  // Mapped to z up, standing on the floor, the walk centred.
  double lowest = 1e9;
  for (const auto& f : r.joints) lowest = std::min(lowest, f[11].z());
  CHECK(lowest > 0.0);
  CHECK(lowest < 0.2);
  CHECK(r.joints[0][1].z() > 1.1);  // the thorax is well above the floor
  CHECK(std::abs((r.joints.front()[0] + r.joints.back()[0]).x() / 2) < 0.5);
}

TEST_CASE("MotionBuilder names (CMU 49_04) map too") {
  if (!test::have_data("mocap/cmu/49_04.bvh")) return;
  BvhReadOptions o;
  o.unit_scale = kCmuUnit;
  const BvhMotion m = read_bvh(test::data_dir() / "mocap/cmu/49_04.bvh", o);
  const auto map = map_bvh_joints(m);
  CHECK(m.joints[std::size_t(map[0])].name == "Hips");
  CHECK(m.joints[std::size_t(map[2])].name == "Head_end");
}

// Forward kinematics against hand-computed poses of the default body, the SHBM's nesting and
// mapping, body-file validation, and the super-ellipsoid's closed-form volume.
#include "mocap/body_model.h"
#include "mocap/config.h"
#include "mocap/error.h"
#include "support/test_paths.h"

#include <doctest/doctest.h>

#include <numbers>

using mocap::BodyModel;
using mocap::BodyScales;
using mocap::Error;

namespace {

const BodyModel& body() {
  static const BodyModel b = BodyModel::load(mocap::test::config_dir() / "body" / "default.toml");
  return b;
}

int joint(std::string_view name) {
  for (std::size_t i = 0; i < mocap::kJointNames.size(); ++i)
    if (mocap::kJointNames[i] == name) return int(i);
  FAIL("no joint " << name);
  return -1;
}

void check_near(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  CAPTURE(a.transpose());
  CAPTURE(b.transpose());
  CHECK((a - b).norm() < 1e-12);
}

constexpr double kPi = std::numbers::pi;

}  // namespace

TEST_CASE("default body: 25 DoF, 11 links, the 15 HumanEva joints") {
  CHECK(body().dof_count() == 25);
  CHECK(body().link_count() == 11);
  CHECK(body().zero_pose().size() == 25);
}

TEST_CASE("forward kinematics: zero pose, by hand from the body file's offsets") {
  const auto j = body().joint_positions(body().zero_pose());
  check_near(j[joint("pelvis")], {0, 0, 0});
  check_near(j[joint("thorax")], {0, 0, 0.08 + 0.45});
  check_near(j[joint("head")], {0, 0, 0.08 + 0.45 + 0.245});
  check_near(j[joint("lshoulder")], {-0.19, 0, 0.49});
  check_near(j[joint("lelbow")], {-0.19, 0, 0.20});
  check_near(j[joint("lwrist")], {-0.19, 0, -0.07});
  check_near(j[joint("rwrist")], {0.19, 0, -0.07});
  check_near(j[joint("lhip")], {-0.09, 0, -0.06});
  check_near(j[joint("lknee")], {-0.09, 0, -0.49});
  check_near(j[joint("rankle")], {0.09, 0, -0.91});
}

TEST_CASE("forward kinematics: a bent elbow and a bent knee") {
  Eigen::VectorXd q = body().zero_pose();
  q[body().dof_index("lelbow_flex")] = kPi / 2;  // forearm swings forward (+y)
  q[body().dof_index("rknee_flex")] = kPi / 2;   // shin swings backward (-y)
  const auto j = body().joint_positions(q);
  check_near(j[joint("lelbow")], {-0.19, 0, 0.20});
  check_near(j[joint("lwrist")], {-0.19, 0.27, 0.20});
  check_near(j[joint("rankle")], {0.09, -0.42, -0.49});
  check_near(j[joint("rwrist")], {0.19, 0, -0.07});  // untouched

  // 60 degrees of elbow flexion: the wrist at 0.27 (sin 60, -cos 60) from the elbow.
  q[body().dof_index("lelbow_flex")] = kPi / 3;
  check_near(body().joint_positions(q)[joint("lwrist")],
             {-0.19, 0.27 * std::sin(kPi / 3), 0.20 - 0.27 * std::cos(kPi / 3)});
}

TEST_CASE("forward kinematics: a translated, rotated root") {
  Eigen::VectorXd q = body().zero_pose();
  q[body().dof_index("root_tx")] = 1;
  q[body().dof_index("root_ty")] = 2;
  q[body().dof_index("root_tz")] = 1;
  q[body().dof_index("root_yaw")] = kPi / 2;  // facing -x
  const auto j = body().joint_positions(q);
  // Rz(90) maps (x, y, z) to (-y, x, z).
  check_near(j[joint("pelvis")], {1, 2, 1});
  check_near(j[joint("lhip")], {1, 2 - 0.09, 0.94});
  check_near(j[joint("lshoulder")], {1, 2 - 0.19, 1.49});
  // The root turns by R = Rz(yaw) Rx(pitch) Ry(roll), in the order the body file lists them.
  q[body().dof_index("root_pitch")] = kPi / 2;
  const double h = 0.08 + 0.45 + 0.245;
  // Rx(90) (0,0,h) = (0,-h,0); Rz(90) (0,-h,0) = (h, 0, 0).
  check_near(body().joint_positions(q)[joint("head")], {1 + h, 2, 1});
}

TEST_CASE("standing pose puts the ankles at the given height") {
  const auto q = body().standing_pose(0.5, -0.25, 0.08);
  const auto j = body().joint_positions(q);
  CHECK(j[joint("lankle")].z() == doctest::Approx(0.08));
  CHECK(j[joint("pelvis")].x() == doctest::Approx(0.5));
  CHECK(j[joint("pelvis")].y() == doctest::Approx(-0.25));
  CHECK(body().within_limits(q));
}

TEST_CASE("limits: clamp and check_pose") {
  Eigen::VectorXd q = body().zero_pose();
  q[body().dof_index("lknee_flex")] = -1.0;  // knees do not bend forward
  CHECK_FALSE(body().within_limits(q));
  CHECK(body().clamp(q)[body().dof_index("lknee_flex")] == 0.0);
  q[3] = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_WITH_AS(body().check_pose(q, "test"), doctest::Contains("not finite"), mocap::Error);
  CHECK_THROWS_AS(body().check_pose(Eigen::VectorXd::Zero(3), "test"), mocap::Error);
}

TEST_CASE("SHBM: the default refinement hierarchy, nested, with an explicit mapping") {
  const mocap::Shbm& s = body().shbm();
  REQUIRE(s.size() == 3);
  CHECK(s.level(0).dofs.size() == 9);   // root 6 + spine 2 + neck 1
  CHECK(s.level(1).dofs.size() == 21);  // + shoulders 6 + hips 6
  CHECK(s.level(2).dofs.size() == 25);  // + elbows 2 + knees 2
  CHECK(s.level(2).new_dofs.size() == 4);
  for (int i = 0; i + 1 < s.size(); ++i) {
    const auto& lv = s.level(i);
    REQUIRE(lv.to_next.size() == lv.dofs.size());
    for (std::size_t j = 0; j < lv.dofs.size(); ++j)
      CHECK(s.level(i + 1).dofs[std::size_t(lv.to_next[j])] == lv.dofs[j]);
  }
  const auto c = mocap::Shbm::load(mocap::test::config_dir() / "shbm" / "constructive.toml", body());
  CHECK(c.level(0).dofs.size() == 8);
  CHECK(c.level(2).dofs.size() == 25);
  CHECK(mocap::Shbm::single(body()).size() == 1);
}

TEST_CASE("SHBM: a child before its parent is refused") {
  const auto cfg = mocap::Config::parse(
      "[[shbm]]\nadds = [\"pelvis\", \"l_forearm\"]\n[[shbm]]\nadds = [\"torso\", \"head\", \"l_upperarm\", "
      "\"r_upperarm\", \"r_forearm\", \"l_thigh\", \"l_shin\", \"r_thigh\", \"r_shin\"]\n",
      "bad_shbm.toml");
  CHECK_THROWS_WITH_AS(mocap::Shbm::from_config(cfg.tables("shbm"), body()),
                       doctest::Contains("'l_forearm' comes before its parent 'l_upperarm'"), mocap::Error);
}

namespace {
const char* kTinyBody = R"(
name = "tiny"
[[link]]
name = "root"
dof = [ { name = "tx", axis = "tx", min = -1, max = 1, motion = 0.1 } ]
shape = { semi_axes = [0.1, 0.1, 0.1] }
[joints]
)";
std::string tiny_with_joints(const std::string& extra_link = "") {
  std::string s = kTinyBody;
  s.insert(s.find("[joints]"), extra_link);
  s += "\n";
  for (auto n : mocap::kJointNames) s += std::string(n) + " = { link = \"root\" }\n";
  return s;
}
}  // namespace

TEST_CASE("body file validation names file, line and key") {
  CHECK(BodyModel::from_config(mocap::Config::parse(tiny_with_joints(), "tiny.toml")).dof_count() == 1);
  CHECK_THROWS_WITH_AS(BodyModel::from_config(mocap::Config::parse(
                           tiny_with_joints("[[link]]\nname = \"a\"\nparent = \"nope\"\n"), "b.toml")),
                       doctest::Contains("b.toml:9:10: key 'link[1].parent': parent 'nope' is not a link"),
                       mocap::Error);
  CHECK_THROWS_WITH_AS(
      BodyModel::from_config(mocap::Config::parse(
          tiny_with_joints("[[link]]\nname = \"a\"\nparent = \"root\"\nshape = { semi_axes = [0.1, -0.1, 0.1] }\n"),
          "b.toml")),
      doctest::Contains("semi-axis must be positive"), mocap::Error);
  CHECK_THROWS_WITH_AS(BodyModel::from_config(
                           mocap::Config::parse(tiny_with_joints("[[link]]\nname = \"a\"\nparent = \"root\"\nshape = { "
                                                                 "semi_axes = [0.1, 0.1, 0.1], exponents = [0, 1] }\n"),
                                                "b.toml")),
                       doctest::Contains("exponents must lie in (0, 2]"), mocap::Error);
  CHECK_THROWS_WITH_AS(
      BodyModel::from_config(mocap::Config::parse(
          tiny_with_joints("[[link]]\nname = \"a\"\nparent = \"root\"\ncolour = \"red\"\n"), "b.toml")),
      doctest::Contains("unknown key 'link[1].colour'"), mocap::Error);
  CHECK_THROWS_WITH_AS(BodyModel::from_config(mocap::Config::parse(kTinyBody, "nojoints.toml")),
                       doctest::Contains("key 'joints.pelvis'"), mocap::Error);
  CHECK_THROWS_WITH_AS(BodyModel::load("/nonexistent/body.toml"),
                       doctest::Contains("/nonexistent/body.toml: cannot open"), mocap::Error);
}

TEST_CASE("super-ellipsoid closed-form volume against known solids") {
  mocap::SuperEllipsoid s;
  s.semi_axes = {0.1, 0.2, 0.3};
  CHECK(s.volume() == doctest::Approx(4.0 / 3.0 * kPi * 0.006));  // ellipsoid
  s.e1 = s.e2 = 2;                                                // octahedron |x|+|y|+|z| <= 1
  CHECK(s.volume() == doctest::Approx(4.0 / 3.0 * 0.006));
  s.e1 = s.e2 = 0.01;  // nearly a box
  CHECK(s.volume() == doctest::Approx(8 * 0.006).epsilon(0.02));
  s.e1 = 0.01;
  s.e2 = 1;  // nearly a cylinder of radii a1, a2 and half height a3
  CHECK(s.volume() == doctest::Approx(kPi * 0.1 * 0.2 * 0.6).epsilon(0.02));
}

TEST_CASE("motions scale with the frame rate; girth and exponents change the shapes") {
  const BodyModel b = BodyModel::load(mocap::test::config_dir() / "body" / "default.toml");
  CHECK(b.motion_fps() == 25.0);
  const BodyModel b60 = b.at_frame_rate(60);
  const int knee = b.dof_index("lknee_flex");
  CHECK(b60.dofs()[std::size_t(knee)].motion == doctest::Approx(b.dofs()[std::size_t(knee)].motion * 25.0 / 60.0));
  CHECK(b60.motion_fps() == 60.0);
  CHECK_THROWS_AS(b.at_frame_rate(0), Error);
  BodyScales s = BodyScales::ones(b.link_count());
  const int shin = b.link_index("l_shin");
  s.girth[std::size_t(shin)] = 1.5;
  const BodyModel g = b.with_scales(s, "girth");
  CHECK(g.links()[std::size_t(shin)].shape->semi_axes.x() ==
        doctest::Approx(1.5 * b.links()[std::size_t(shin)].shape->semi_axes.x()));
  CHECK(g.links()[std::size_t(shin)].shape->semi_axes.z() ==
        doctest::Approx(b.links()[std::size_t(shin)].shape->semi_axes.z()));
  const BodyModel e = b.with_shape_exponents(shin, 0.4, 1.0);
  CHECK(e.links()[std::size_t(shin)].shape->e1 == 0.4);
  CHECK_THROWS_AS(b.with_shape_exponents(shin, 2.5, 1.0), Error);
}

// The BVH reader on CMU's files (counts from their PROVENANCE.md), forward kinematics against a
// hand-computed chain, and malformed files.
#include "mocap/bvh.h"
#include "mocap/error.h"
#include "mocap/retarget.h"
#include "support/test_paths.h"

#include <doctest/doctest.h>

#include <fstream>
#include <numbers>
#include <sstream>

using namespace mocap;

namespace {
const std::filesystem::path kCmu = "mocap/cmu";
constexpr double kCmuUnit = 0.056444;  // metres per CMU ASF length unit

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

const char* kChain = R"(HIERARCHY
ROOT hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT knee
  {
    OFFSET 0 -2 0
    CHANNELS 3 Xrotation Yrotation Zrotation
    End Site
    {
      OFFSET 0 -3 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.01
1 2 3 90 0 0 0 0 0
0 0 0 0 0 0 90 0 0
)";
}  // namespace

TEST_CASE("CMU 02_01: 31 joints and 7 End Sites, 96 channels, 343 frames, ASF names") {
  if (!test::have_data(kCmu / "02_01.bvh")) return;
  BvhReadOptions o;
  o.unit_scale = kCmuUnit;
  o.frame_time = 1.0 / 120;
  const BvhMotion m = read_bvh(test::data_dir() / kCmu / "02_01.bvh", o);
  int ends = 0;
  for (const auto& j : m.joints) ends += j.end_site;
  CHECK(m.joints.size() - std::size_t(ends) == 31);
  CHECK(ends == 7);
  CHECK(m.channel_count == 96);
  CHECK(m.frames() == 343);
  CHECK_FALSE(m.skipped_tpose);
  CHECK(m.frame_time == doctest::Approx(1.0 / 120));
  for (const char* n :
       {"hip", "lfemur", "ltibia", "lfoot", "lowerback", "thorax", "head", "lhumerus", "lradius", "lwrist"})
    CHECK(m.joint_index(n) >= 0);
  // Rotations keep bone lengths: the femur (ltibia's offset) is 7.59 units = 0.43 m in every frame.
  const int femur = m.joint_index("lfemur"), tibia = m.joint_index("ltibia");
  const double len = m.joints[std::size_t(tibia)].offset.norm();
  CHECK(len == doctest::Approx(0.43).epsilon(0.02));
  for (int f : {0, 100, 342}) {
    const auto p = m.positions(f);
    CHECK((p[std::size_t(tibia)] - p[std::size_t(femur)]).norm() == doctest::Approx(len).epsilon(1e-9));
  }
}

TEST_CASE("CMU 49_04: MotionBuilder names, mixed CRLF/LF, a leading T-pose skipped") {
  if (!test::have_data(kCmu / "49_04.bvh")) return;
  BvhReadOptions o;
  o.unit_scale = kCmuUnit;
  const BvhMotion m = read_bvh(test::data_dir() / kCmu / "49_04.bvh", o);
  CHECK(m.skipped_tpose);
  CHECK(m.frames() == 251);
  CHECK(m.channel_count == 96);
  CHECK(m.frame_time == doctest::Approx(1.0 / 120).epsilon(1e-3));
  for (const char* n :
       {"Hips", "LeftUpLeg", "LeftLeg", "LeftFoot", "Spine", "Head", "LeftArm", "LeftForeArm", "LeftHand"})
    CHECK(m.joint_index(n) >= 0);
  o.skip_tpose = false;
  CHECK(read_bvh(test::data_dir() / kCmu / "49_04.bvh", o).frames() == 252);
}

TEST_CASE("forward kinematics of a hand-computed chain, channels in any order") {
  BvhReadOptions keep;
  keep.skip_tpose = false;  // whole-number angles far apart would look like a converter's T-pose
  CHECK(parse_bvh(kChain, "chain.bvh").skipped_tpose);
  const BvhMotion m = parse_bvh(kChain, "chain.bvh", keep);
  REQUIRE(m.joints.size() == 3);
  CHECK(m.frames() == 2);
  // Frame 0: root at (1,2,3), turned 90 degrees about z: the knee's (0,-2,0) becomes (2,0,0).
  auto p = m.positions(0);
  CHECK((p[0] - Eigen::Vector3d(1, 2, 3)).norm() < 1e-12);
  CHECK((p[1] - Eigen::Vector3d(3, 2, 3)).norm() < 1e-12);
  CHECK((p[2] - Eigen::Vector3d(6, 2, 3)).norm() < 1e-12);
  // Frame 1: the knee bends 90 degrees about x: the foot's (0,-3,0) becomes (0,0,-3).
  p = m.positions(1);
  CHECK((p[1] - Eigen::Vector3d(0, -2, 0)).norm() < 1e-12);
  CHECK((p[2] - Eigen::Vector3d(0, -2, -3)).norm() < 1e-12);
  // CRLF reads the same, and lengths scale.
  std::string crlf;
  for (char ch : std::string(kChain)) {
    if (ch == '\n') crlf += '\r';
    crlf += ch;
  }
  BvhReadOptions o = keep;
  o.unit_scale = 0.5;
  const BvhMotion half = parse_bvh(crlf, "chain_crlf.bvh", o);
  CHECK((half.positions(0)[2] - Eigen::Vector3d(3, 1, 1.5)).norm() < 1e-12);
}

TEST_CASE("malformed BVH files name the line and the problem") {
  const std::string good = kChain;
  auto bad = [&](const std::string& text, const char* what) {
    CAPTURE(what);
    CHECK_THROWS_WITH_AS(parse_bvh(text, "bad.bvh"), doctest::Contains(what), Error);
  };
  bad(good.substr(0, good.size() - 10), "bad.bvh:20: the motion ends in frame 2 of 2");
  std::string s = good;
  s.replace(s.find("CHANNELS 3"), 10, "CHANNELS 4");
  bad(s, "bad.bvh:9: joint 'knee' declares 4 channels but lists 3");
  s = good;
  s.replace(s.find("Yrotation Zrotation"), 9, "Qrotation");
  bad(s, "bad.bvh:9: unknown channel name 'Qrotation'");
  s = good;
  s.replace(s.find("Frames: 2"), 9, "Frames: -5");
  bad(s, "bad.bvh:17: negative frame count -5");
  bad(good + "7\n", "more values than 2 frames");
  bad("HIERARCHY\nROOT hips\n{\n OFFSET 0 0\n", "bad.bvh:5: the file ends where an OFFSET value was expected");
  bad("MOTION\n", "bad.bvh:1: expected 'HIERARCHY'");
  CHECK_THROWS_WITH_AS(read_bvh("/no/such.bvh"), doctest::Contains("/no/such.bvh: cannot open"), Error);
  if (test::have_data(kCmu / "02_01.bvh")) {
    // The real file cut mid-motion.
    const std::string real = slurp(test::data_dir() / kCmu / "02_01.bvh");
    CHECK_THROWS_WITH_AS(parse_bvh(real.substr(0, real.size() * 2 / 3), "02_01_cut.bvh"),
                         doctest::Contains("truncated"), Error);
  }
}

TEST_CASE("a body model's motion written as BVH reads back to the same joint positions") {
  const BodyModel body = BodyModel::load(test::config_dir() / "body" / "default.toml");
  std::vector<Eigen::VectorXd> poses = {body.standing_pose(0.2, -0.1), body.standing_pose(0.5, 0.3)};
  poses[1][body.dof_index("root_yaw")] = 2.5;
  poses[1][body.dof_index("root_pitch")] = 0.3;
  poses[1][body.dof_index("lknee_flex")] = 1.1;
  poses[1][body.dof_index("rshoulder_abduct")] = 0.7;
  poses[1][body.dof_index("spine_flex")] = 0.4;
  const auto file = test::scratch_dir("bvh-write") / "motion.bvh";
  write_body_bvh(file, body, poses, 25.0);
  BvhReadOptions o;
  o.skip_tpose = false;
  const BvhMotion m = read_bvh(file, o);
  CHECK(m.frames() == 2);
  CHECK(m.frame_time == doctest::Approx(0.04));
  for (int f = 0; f < 2; ++f) {
    const auto links = body.forward(poses[std::size_t(f)]);
    const auto p = m.positions(f);
    for (int l = 0; l < body.link_count(); ++l) {
      const int j = m.joint_index(body.links()[std::size_t(l)].name);
      REQUIRE(j >= 0);
      const Eigen::Vector3d y_up = p[std::size_t(j)];
      const Eigen::Vector3d z_up(y_up.x(), -y_up.z(), y_up.y());  // back from (x, z, -y)
      CHECK((z_up - links[std::size_t(l)].p).norm() < 1e-5);
    }
  }
}

TEST_CASE("written BVH: three rotation channels everywhere, upright rest pose, no full-turn jumps") {
  const BodyModel body = BodyModel::load(test::config_dir() / "body" / "default.toml");
  // The root turning through +-180 degrees, as a tracker reports it (wrapped).
  std::vector<Eigen::VectorXd> poses;
  for (const double yaw_deg : {170.0, 176.0, -178.0, -172.0, -166.0}) {
    Eigen::VectorXd q = body.zero_pose();
    q[body.dof_index("root_tz")] = 0.95;
    q[body.dof_index("root_yaw")] = yaw_deg * std::numbers::pi / 180;
    poses.push_back(q);
  }
  const auto file = test::scratch_dir("bvh-channels") / "motion.bvh";
  write_body_bvh(file, body, poses, 25.0);
  const std::string text = slurp(file);
  std::istringstream in(text);
  std::string line;
  int channel_lines = 0;
  while (std::getline(in, line)) {
    const auto at = line.find("CHANNELS ");
    if (at == std::string::npos) continue;
    ++channel_lines;
    std::istringstream ls(line.substr(at + 9));
    int n = 0;
    ls >> n;
    std::vector<std::string> names(static_cast<std::size_t>(n));
    for (auto& c : names) ls >> c;
    int rotations = 0;
    for (const auto& c : names) rotations += c.find("rotation") != std::string::npos;
    CHECK(rotations == 3);
    // Three different axes: the order is one of the six Euler orders BVH readers know.
    CHECK(names[std::size_t(n - 3)][0] != names[std::size_t(n - 2)][0]);
    CHECK(names[std::size_t(n - 2)][0] != names[std::size_t(n - 1)][0]);
    CHECK(names[std::size_t(n - 3)][0] != names[std::size_t(n - 1)][0]);
  }
  CHECK(channel_lines == body.link_count());
  BvhReadOptions o;
  o.skip_tpose = false;
  const BvhMotion m = read_bvh(file, o);
  // Rest pose (all channels zero) standing upright in y: the head above the pelvis above the ankles.
  BvhMotion rest = m;
  rest.values.setZero();
  const auto p = rest.positions(0);
  const double head = p[std::size_t(m.joint_index("head_end"))].y(),
               pelvis = p[std::size_t(m.joint_index("pelvis"))].y(),
               ankle = p[std::size_t(m.joint_index("l_shin_end"))].y();
  CHECK(head > pelvis + 0.4);
  CHECK(pelvis > ankle + 0.7);
  // The yaw curve goes on through 180 degrees instead of jumping by 360.
  for (int f = 1; f < m.frames(); ++f)
    for (int c = 3; c < m.channel_count; ++c) CHECK(std::abs(m.values(f, c) - m.values(f - 1, c)) < 20.0);
  CHECK(m.values(4, 3) == doctest::Approx(194.0).epsilon(1e-6));  // -166 unwrapped
}

TEST_CASE("written BVH with MotionBuilder names: the 15 joints found by name, at the body's joints") {
  const BodyModel body = BodyModel::load(test::config_dir() / "body" / "default.toml");
  std::vector<Eigen::VectorXd> poses = {body.standing_pose(0.2, -0.1), body.standing_pose(0.5, 0.3)};
  poses[1][body.dof_index("root_yaw")] = 2.5;
  poses[1][body.dof_index("lknee_flex")] = 1.1;
  poses[1][body.dof_index("relbow_flex")] = 0.9;
  poses[1][body.dof_index("neck_flex")] = 0.3;
  const auto file = test::scratch_dir("bvh-cmu") / "motion.bvh";
  write_body_bvh(file, body, poses, 25.0, BvhNames::Cmu);
  BvhReadOptions o;
  o.skip_tpose = false;
  const BvhMotion m = read_bvh(file, o);
  for (const char* n : {"Hips", "Spine", "Neck", "Head", "LeftArm", "LeftForeArm", "LeftHand", "LeftUpLeg", "LeftLeg",
                        "LeftFoot", "RightArm", "RightForeArm", "RightHand", "RightUpLeg", "RightLeg", "RightFoot"})
    CHECK_MESSAGE(m.joint_index(n) >= 0, n);
  const auto map = map_bvh_joints(m);
  for (int f = 0; f < 2; ++f) {
    const JointPositions truth = body.joint_positions(poses[std::size_t(f)]);
    const JointPositions got = bvh_joints(m, map, f);
    for (std::size_t j = 0; j < 15; ++j) CHECK_MESSAGE((got[j] - truth[j]).norm() < 1e-5, kJointNames[j]);
  }
}

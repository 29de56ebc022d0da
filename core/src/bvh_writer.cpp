// Writes a body model's motion as BVH that the field's tools open (Blender's stock importer,
// MotionBuilder, retargeting tools, mocap-synth): y up, every joint with three rotation
// channels, the rest pose standing upright.
#include "mocap/atomic_file.h"
#include "mocap/bvh.h"
#include "mocap/error.h"

#include <Eigen/Geometry>
#include <fmt/format.h>

#include <cmath>
#include <numbers>

namespace mocap {

namespace {

constexpr double kToDeg = 180.0 / std::numbers::pi;

// mocap's world is z up; BVH's is y up: (x, y, z) -> (x, z, -y). The whole skeleton is mapped
// by C, so a link's rotation becomes C R C^T: a turn about mocap's x is one about BVH's X, about
// y one about -Z, about z one about Y.
Eigen::Vector3d to_y_up(const Eigen::Vector3d& v) { return {v.x(), v.z(), -v.y()}; }

struct Channel {
  char axis;     // 'X', 'Y', 'Z' in the y-up file
  int dof = -1;  // the body's DoF it carries, -1 for a padding channel (always 0)
  double sign = 1;
};

// A link's three rotation channels: its rotational DoFs in their order (exact: each DoF is one
// elementary turn), then the axes it does not turn about, as zeros.
std::vector<Channel> rotation_channels(const BodyModel& body, const Link& link, const std::string& file) {
  std::vector<Channel> ch;
  for (const int d : link.dofs) {
    const Dof& dof = body.dofs()[std::size_t(d)];
    if (!dof.rotational()) continue;
    const char axis = dof.type == DofType::Rx ? 'X' : dof.type == DofType::Ry ? 'Z' : 'Y';
    const double sign = dof.type == DofType::Ry ? -dof.sign : dof.sign;
    for (const auto& c : ch)
      if (c.axis == axis)
        throw Error(fmt::format("{}: link '{}' turns twice about one axis; BVH cannot carry it", file, link.name));
    ch.push_back({axis, d, sign});
  }
  for (const char axis : {'Z', 'X', 'Y'}) {
    bool used = false;
    for (const auto& c : ch) used = used || c.axis == axis;
    if (!used) ch.push_back({axis, -1, 1});
  }
  return ch;
}

// The names each link (and each tip joint) gets.
struct Naming {
  BvhNames names;
  std::string link(const BodyModel& body, int l) const {
    const std::string& n = body.links()[std::size_t(l)].name;
    if (names == BvhNames::Mocap) return n;
    static const std::pair<const char*, const char*> cmu[] = {{"pelvis", "Hips"},
                                                              {"torso", "Spine"},
                                                              {"head", "Neck"},
                                                              {"l_upperarm", "LeftArm"},
                                                              {"l_forearm", "LeftForeArm"},
                                                              {"r_upperarm", "RightArm"},
                                                              {"r_forearm", "RightForeArm"},
                                                              {"l_thigh", "LeftUpLeg"},
                                                              {"l_shin", "LeftLeg"},
                                                              {"r_thigh", "RightUpLeg"},
                                                              {"r_shin", "RightLeg"}};
    for (const auto& [from, to] : cmu)
      if (n == from) return to;
    return n;
  }
  // With MotionBuilder names the HumanEva joints at a link's tip (wrist, ankle, head top) are
  // joints of their own (LeftHand, LeftFoot, Head), as retargeting tools expect; mocap's names
  // keep them as End Sites.
  std::string tip_joint(const BodyModel& body, int l) const {
    if (names == BvhNames::Mocap) return {};
    const std::string& n = body.links()[std::size_t(l)].name;
    if (n == "head") return "Head";
    if (n == "l_forearm") return "LeftHand";
    if (n == "r_forearm") return "RightHand";
    if (n == "l_shin") return "LeftFoot";
    if (n == "r_shin") return "RightFoot";
    return {};
  }
};

struct Written {
  int link;                       // the link whose channels follow (or -1: a tip joint's zeros)
  std::vector<Channel> channels;  // rotations (the root's positions come first, apart)
};

void write_joint(const BodyModel& body, const Naming& naming, int l, int depth, const std::string& file,
                 std::string& out, std::vector<Written>& order) {
  const Link& link = body.links()[std::size_t(l)];
  const std::string pad(std::size_t(depth), '\t');
  const bool root = link.parent < 0;
  const Eigen::Vector3d off = root ? Eigen::Vector3d::Zero() : to_y_up(link.offset);
  Written w{l, rotation_channels(body, link, file)};
  out += fmt::format("{}{} {}\n{}{{\n", pad, root ? "ROOT" : "JOINT", naming.link(body, l), pad);
  out += fmt::format("{}\tOFFSET {:.6f} {:.6f} {:.6f}\n", pad, off.x(), off.y(), off.z());
  out += fmt::format("{}\tCHANNELS {}{} {}rotation {}rotation {}rotation\n", pad, root ? 6 : 3,
                     root ? " Xposition Yposition Zposition" : "", w.channels[0].axis, w.channels[1].axis,
                     w.channels[2].axis);
  order.push_back(w);
  bool child = false;
  for (int c = 0; c < body.link_count(); ++c)
    if (body.links()[std::size_t(c)].parent == l) {
      write_joint(body, naming, c, depth + 1, file, out, order);
      child = true;
    }
  if (!child) {
    // The tip: the joint site farthest along this link (wrist, ankle, head top), else a stub.
    Eigen::Vector3d tip(0, 0, -0.05);
    for (const auto& j : body.joints())
      if (j.link == l && j.at.norm() > 1e-9) tip = j.at;
    const std::string tj = naming.tip_joint(body, l);
    if (tj.empty()) {
      const Eigen::Vector3d t = to_y_up(tip);
      out += fmt::format("{}\tEnd Site\n{}\t{{\n{}\t\tOFFSET {:.6f} {:.6f} {:.6f}\n{}\t}}\n", pad, pad, pad, t.x(),
                         t.y(), t.z(), pad);
    } else if (tj == "Head") {
      // Neck -> Head half-way up, its End Site (Head_end) at the head top.
      const Eigen::Vector3d h = to_y_up(tip / 2);
      out += fmt::format(
          "{0}\tJOINT Head\n{0}\t{{\n{0}\t\tOFFSET {1:.6f} {2:.6f} {3:.6f}\n"
          "{0}\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n{0}\t\tEnd Site\n{0}\t\t{{\n"
          "{0}\t\t\tOFFSET {1:.6f} {2:.6f} {3:.6f}\n{0}\t\t}}\n{0}\t}}\n",
          pad, h.x(), h.y(), h.z());
      order.push_back({-1, {{'Z'}, {'X'}, {'Y'}}});
    } else {
      // A hand or a foot at the tip, with a short End Site along the link.
      const Eigen::Vector3d t = to_y_up(tip), stub = to_y_up(tip.normalized() * 0.08);
      out += fmt::format(
          "{0}\tJOINT {1}\n{0}\t{{\n{0}\t\tOFFSET {2:.6f} {3:.6f} {4:.6f}\n"
          "{0}\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n{0}\t\tEnd Site\n{0}\t\t{{\n"
          "{0}\t\t\tOFFSET {5:.6f} {6:.6f} {7:.6f}\n{0}\t\t}}\n{0}\t}}\n",
          pad, tj, t.x(), t.y(), t.z(), stub.x(), stub.y(), stub.z());
      order.push_back({-1, {{'Z'}, {'X'}, {'Y'}}});
    }
  }
  out += fmt::format("{}}}\n", pad);
}

// The value nearest `previous` among v + k * 360 (Euler curves without 360-degree flips).
double unwrap(double v, double previous) { return v - 360.0 * std::round((v - previous) / 360.0); }

}  // namespace

void write_body_bvh(const std::filesystem::path& file, const BodyModel& body, const std::vector<Eigen::VectorXd>& poses,
                    double fps, BvhNames names) {
  if (!(fps > 0)) throw Error(fmt::format("{}: frame rate must be positive", file.string()));
  std::string out = "HIERARCHY\n";
  std::vector<Written> order;
  write_joint(body, Naming{names}, 0, 0, file.string(), out, order);
  out += fmt::format("MOTION\nFrames: {}\nFrame Time: {:.8f}\n", poses.size(), 1.0 / fps);
  std::vector<LinkPose> lp(std::size_t(body.link_count()));
  std::vector<double> row, previous;
  for (const auto& q : poses) {
    body.check_pose(q, file.string());
    body.forward(q.data(), lp.data());
    row.clear();
    const Eigen::Vector3d p = to_y_up(lp[0].p);
    row.insert(row.end(), {p.x(), p.y(), p.z()});
    for (const auto& w : order)
      for (const auto& c : w.channels) row.push_back(c.dof < 0 ? 0.0 : c.sign * q[c.dof] * kToDeg);
    if (!previous.empty())
      for (std::size_t i = 3; i < row.size(); ++i) row[i] = unwrap(row[i], previous[i]);
    previous = row;
    for (std::size_t i = 0; i < row.size(); ++i) out += fmt::format("{}{:.6f}", i ? " " : "", row[i]);
    out += '\n';
  }
  write_text_atomically(file, out);
}

}  // namespace mocap

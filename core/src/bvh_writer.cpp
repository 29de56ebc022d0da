// Writes a body model's motion as BVH (Blender, MotionBuilder, ...), y up as BVH tools expect.
#include "mocap/atomic_file.h"
#include "mocap/bvh.h"
#include "mocap/error.h"

#include <Eigen/Geometry>
#include <fmt/format.h>

#include <numbers>

namespace mocap {

namespace {

constexpr double kToDeg = 180.0 / std::numbers::pi;

const char* rotation_channel(DofType t) {
  return t == DofType::Rx ? "Xrotation" : t == DofType::Ry ? "Yrotation" : "Zrotation";
}

// mocap's world is z up; BVH's is y up: (x, y, z) -> (x, z, -y).
Eigen::Matrix3d to_y_up() {
  Eigen::Matrix3d C;
  C << 1, 0, 0, 0, 0, 1, 0, -1, 0;
  return C;
}

// The hierarchy depth first; `order` receives the links in the order their channels follow.
void write_joint(const BodyModel& body, int l, int depth, std::string& out, std::vector<int>& order) {
  order.push_back(l);
  const Link& link = body.links()[std::size_t(l)];
  const std::string pad(std::size_t(depth), '\t');
  const bool root = link.parent < 0;
  out += fmt::format("{}{} {}\n{}{{\n", pad, root ? "ROOT" : "JOINT", link.name, pad);
  out += fmt::format("{}\tOFFSET {:.6f} {:.6f} {:.6f}\n", pad, root ? 0.0 : link.offset.x(), root ? 0.0 : link.offset.y(),
                     root ? 0.0 : link.offset.z());
  if (root) {
    out += fmt::format("{}\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n", pad);
  } else {
    std::vector<std::string> ch;
    for (int d : link.dofs) ch.push_back(rotation_channel(body.dofs()[std::size_t(d)].type));
    out += fmt::format("{}\tCHANNELS {}{}{}\n", pad, ch.size(), ch.empty() ? "" : " ", fmt::join(ch, " "));
  }
  bool child = false;
  for (int c = 0; c < body.link_count(); ++c)
    if (body.links()[std::size_t(c)].parent == l) {
      write_joint(body, c, depth + 1, out, order);
      child = true;
    }
  if (!child) {
    // The tip: the joint site farthest along this link (wrist, ankle, head top), else a stub.
    Eigen::Vector3d tip(0, 0, -0.05);
    for (const auto& j : body.joints())
      if (j.link == l && j.at.norm() > 1e-9) tip = j.at;
    out += fmt::format("{}\tEnd Site\n{}\t{{\n{}\t\tOFFSET {:.6f} {:.6f} {:.6f}\n{}\t}}\n", pad, pad, pad, tip.x(), tip.y(),
                       tip.z(), pad);
  }
  out += fmt::format("{}}}\n", pad);
}

}  // namespace

void write_body_bvh(const std::filesystem::path& file, const BodyModel& body, const std::vector<Eigen::VectorXd>& poses,
                    double fps) {
  if (!(fps > 0)) throw Error(fmt::format("{}: frame rate must be positive", file.string()));
  std::string out = "HIERARCHY\n";
  std::vector<int> order;
  write_joint(body, 0, 0, out, order);
  out += fmt::format("MOTION\nFrames: {}\nFrame Time: {:.8f}\n", poses.size(), 1.0 / fps);
  const Eigen::Matrix3d C = to_y_up();
  std::vector<LinkPose> lp(std::size_t(body.link_count()));
  for (const auto& q : poses) {
    body.check_pose(q, file.string());
    body.forward(q.data(), lp.data());
    // Root: position and orientation in the y-up world, as Z, X, Y Euler angles.
    const Eigen::Vector3d p = C * lp[0].p;
    const Eigen::Matrix3d R = C * lp[0].R;
    const Eigen::Vector3d e = R.eulerAngles(2, 0, 1) * kToDeg;
    out += fmt::format("{:.6f} {:.6f} {:.6f} {:.6f} {:.6f} {:.6f}", p.x(), p.y(), p.z(), e[0], e[1], e[2]);
    for (std::size_t k = 1; k < order.size(); ++k)
      for (int d : body.links()[std::size_t(order[k])].dofs) {
        const Dof& dof = body.dofs()[std::size_t(d)];
        out += fmt::format(" {:.6f}", dof.sign * q[d] * kToDeg);
      }
    out += '\n';
  }
  write_text_atomically(file, out);
}

}  // namespace mocap

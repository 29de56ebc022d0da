#include "mocap/body_model.h"

#include "mocap/atomic_file.h"
#include "mocap/config.h"
#include "mocap/error.h"
#include "mocap/rng.h"

#include <Eigen/Geometry>
#include <fmt/format.h>

#include <cmath>
#include <numbers>

namespace mocap {

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

void parse_axis(const Config& c, const std::string& axis, Dof& d) {
  std::string a = axis;
  d.sign = 1;
  if (!a.empty() && (a[0] == '-' || a[0] == '+')) {
    d.sign = a[0] == '-' ? -1 : 1;
    a = a.substr(1);
  }
  if (a == "tx") d.type = DofType::Tx;
  else if (a == "ty") d.type = DofType::Ty;
  else if (a == "tz") d.type = DofType::Tz;
  else if (a == "x" || a == "rx") d.type = DofType::Rx;
  else if (a == "y" || a == "ry") d.type = DofType::Ry;
  else if (a == "z" || a == "rz") d.type = DofType::Rz;
  else c.fail("axis", fmt::format("'{}' is not one of x, y, z (rotations, optionally '-x') or tx, ty, tz", axis));
}

}  // namespace

double SuperEllipsoid::volume() const {
  return 2 * semi_axes.prod() * e1 * e2 * std::beta(e1 / 2 + 1, e1) * std::beta(e2 / 2, e2 / 2);
}

BodyModel BodyModel::load(const std::filesystem::path& file) { return from_config(Config::load(file)); }

BodyModel BodyModel::from_config(const Config& cfg) {
  BodyModel b;
  b.name_ = cfg.get<std::string>("name", "body");
  b.motion_fps_ = cfg.get_in_range("motion_fps", 25.0, 0.1, 10000.0);
  const auto links = cfg.tables("link");
  if (links.empty()) cfg.fail("link", "a body file needs at least one [[link]]");
  for (const auto& lc : links) {
    Link l;
    l.name = lc.require<std::string>("name");
    if (b.link_index(l.name) >= 0) lc.fail("name", fmt::format("link '{}' is defined twice", l.name));
    const std::string parent = lc.get<std::string>("parent", "");
    if (parent.empty()) {
      if (!b.links_.empty()) lc.fail("parent", "only the first link may be the root (no parent)");
    } else {
      l.parent = b.link_index(parent);
      if (l.parent < 0) lc.fail("parent", fmt::format("parent '{}' is not a link defined above this one", parent));
    }
    l.offset = lc.get<Eigen::Vector3d>("offset", Eigen::Vector3d::Zero());
    const int link_id = int(b.links_.size());
    for (const auto& dc : lc.tables("dof")) {
      Dof d;
      d.name = dc.require<std::string>("name");
      if (b.dof_index(d.name) >= 0) dc.fail("name", fmt::format("DoF '{}' is defined twice", d.name));
      parse_axis(dc, dc.require<std::string>("axis"), d);
      const double unit = d.rotational() ? kDeg : 1.0;
      d.min = dc.require<double>("min") * unit;
      d.max = dc.require<double>("max") * unit;
      if (!(d.min <= d.max)) dc.fail("max", "max must not be below min");
      if (d.rotational() && (d.min < -std::numbers::pi - 1e-9 || d.max > std::numbers::pi + 1e-9))
        dc.fail("min", "rotation limits must lie within [-180, 180] degrees");
      d.motion = dc.require<double>("motion") * unit;
      if (!(d.motion > 0)) dc.fail("motion", "the largest expected motion per frame must be positive");
      if (!d.rotational() && l.parent >= 0) dc.fail("axis", "only the root link may translate");
      d.link = link_id;
      l.dofs.push_back(int(b.dofs_.size()));
      b.dofs_.push_back(std::move(d));
    }
    if (lc.has("shape")) {
      const Config sc = lc.table("shape");
      SuperEllipsoid s;
      s.centre = sc.get<Eigen::Vector3d>("centre", Eigen::Vector3d::Zero());
      s.semi_axes = sc.require<Eigen::Vector3d>("semi_axes");
      if (!(s.semi_axes.minCoeff() > 0)) sc.fail("semi_axes", "every semi-axis must be positive");
      const auto ex = sc.get<std::vector<double>>("exponents", {1.0, 1.0});
      if (ex.size() != 2) sc.fail("exponents", "expected two exponents [e1, e2]");
      s.e1 = ex[0];
      s.e2 = ex[1];
      if (!(s.e1 > 0 && s.e1 <= 2 && s.e2 > 0 && s.e2 <= 2))
        sc.fail("exponents", fmt::format("exponents must lie in (0, 2] (convex shapes), got [{}, {}]", s.e1, s.e2));
      l.shape = s;
    }
    b.links_.push_back(std::move(l));
  }
  const Config jc = cfg.table("joints");
  for (std::size_t j = 0; j < kJointNames.size(); ++j) {
    const std::string jn(kJointNames[j]);
    if (!jc.has(jn))
      jc.fail(jn,
              "every HumanEva joint must be placed (pelvis, thorax, head, shoulders, elbows, "
              "wrists, hips, knees, ankles)");
    const Config one = jc.table(jn);
    JointSite s;
    s.name = jn;
    const std::string ln = one.require<std::string>("link");
    s.link = b.link_index(ln);
    if (s.link < 0) one.fail("link", fmt::format("'{}' is not a link of this body", ln));
    s.at = one.get<Eigen::Vector3d>("at", Eigen::Vector3d::Zero());
    b.joints_[j] = s;
  }
  const auto levels = cfg.tables("shbm");
  b.shbm_ = levels.empty() ? Shbm::single(b) : Shbm::from_config(levels, b);
  cfg.check_unused();
  return b;
}

int BodyModel::dof_index(std::string_view name) const {
  for (std::size_t i = 0; i < dofs_.size(); ++i)
    if (dofs_[i].name == name) return int(i);
  return -1;
}

int BodyModel::link_index(std::string_view name) const {
  for (std::size_t i = 0; i < links_.size(); ++i)
    if (links_[i].name == name) return int(i);
  return -1;
}

Eigen::VectorXd BodyModel::zero_pose() const { return clamp(Eigen::VectorXd::Zero(dof_count())); }

Eigen::VectorXd BodyModel::standing_pose(double x, double y, double ankle_height) const {
  Eigen::VectorXd q = zero_pose();
  const auto joints = joint_positions(q);
  double lowest = joints[0].z();
  for (const auto& p : joints) lowest = std::min(lowest, p.z());
  Eigen::Vector3d lift(x, y, ankle_height - lowest);
  for (const int d : links_[0].dofs) {
    const Dof& dof = dofs_[std::size_t(d)];
    const int axis = dof.type == DofType::Tx ? 0 : dof.type == DofType::Ty ? 1 : dof.type == DofType::Tz ? 2 : -1;
    if (axis >= 0) q[d] += dof.sign * lift[axis];
  }
  return clamp(q);
}

Eigen::VectorXd BodyModel::clamp(const Eigen::VectorXd& q) const {
  Eigen::VectorXd out = q;
  for (int i = 0; i < dof_count(); ++i) out[i] = std::clamp(q[i], dofs_[std::size_t(i)].min, dofs_[std::size_t(i)].max);
  return out;
}

BodyModel BodyModel::varied(std::uint64_t seed, double fraction, bool lengths) const {
  if (!(fraction >= 0 && fraction < 1)) throw Error(fmt::format("body variation {} must lie in [0, 1)", fraction));
  BodyModel b = *this;
  Rng rng(seed, 0, rng_stage(RngStep::User, 1), 0);
  auto factor = [&] { return 1.0 + fraction * (2.0 * rng.uniform() - 1.0); };
  std::vector<double> length(links_.size());
  for (std::size_t l = 0; l < b.links_.size(); ++l) {
    Link& link = b.links_[l];
    length[l] = factor();
    if (!lengths) length[l] = 1.0;
    link.offset *= link.parent >= 0 ? length[std::size_t(link.parent)] : 1.0;
    if (link.shape) {
      auto& s = *link.shape;
      const double along = lengths ? length[l] : factor();
      s.centre *= along;
      s.semi_axes.z() *= along;
      const double girth = factor();
      s.semi_axes.x() *= girth;
      s.semi_axes.y() *= girth;
      s.e1 = std::clamp(s.e1 * factor(), 0.05, 2.0);
      s.e2 = std::clamp(s.e2 * factor(), 0.05, 2.0);
    }
  }
  for (auto& j : b.joints_) j.at *= length[std::size_t(j.link)];
  b.name_ = fmt::format("{} (varied by up to {:.0f}%, seed {})", name_, 100 * fraction, seed);
  return b;
}

BodyModel BodyModel::at_frame_rate(double fps) const {
  if (!(fps > 0 && std::isfinite(fps))) throw Error(fmt::format("frame rate {} must be positive", fps));
  BodyModel b = *this;
  for (auto& d : b.dofs_) d.motion *= motion_fps_ / fps;
  b.motion_fps_ = fps;
  return b;
}

BodyModel BodyModel::with_shape_exponents(int link, double e1, double e2) const {
  if (link < 0 || link >= link_count() || !links_[std::size_t(link)].shape)
    throw Error(fmt::format("body '{}': link {} has no shape", name_, link));
  SuperEllipsoid s = *links_[std::size_t(link)].shape;
  s.e1 = e1;
  s.e2 = e2;
  return with_shape(link, s);
}

BodyModel BodyModel::with_shape(int link, const SuperEllipsoid& shape) const {
  if (link < 0 || link >= link_count() || !links_[std::size_t(link)].shape)
    throw Error(fmt::format("body '{}': link {} has no shape", name_, link));
  if (!(shape.e1 > 0 && shape.e1 <= 2 && shape.e2 > 0 && shape.e2 <= 2))
    throw Error(fmt::format("exponents [{}, {}] must lie in (0, 2]", shape.e1, shape.e2));
  if (!shape.centre.allFinite() || !shape.semi_axes.allFinite() || !(shape.semi_axes.minCoeff() > 0))
    throw Error(fmt::format("body '{}', link '{}': semi-axes must be positive and finite, centre finite", name_,
                            links_[std::size_t(link)].name));
  BodyModel b = *this;
  b.links_[std::size_t(link)].shape = shape;
  return b;
}

BodyModel BodyModel::renamed(std::string name) const {
  BodyModel b = *this;
  b.name_ = std::move(name);
  return b;
}

BodyScales BodyScales::ones(int links) {
  BodyScales s;
  s.offset.assign(std::size_t(links), Eigen::Vector3d::Ones());
  s.site.fill(Eigen::Vector3d::Ones());
  s.girth.assign(std::size_t(links), 1.0);
  return s;
}

BodyModel BodyModel::with_scales(const BodyScales& scales, std::string name) const {
  if (scales.offset.size() != links_.size())
    throw Error(
        fmt::format("{} link scales given, body '{}' has {} links", scales.offset.size(), name_, links_.size()));
  auto check = [](const Eigen::Vector3d& s) {
    if (!(s.minCoeff() > 0 && s.allFinite())) throw Error("body scales must be positive and finite");
  };
  for (const auto& s : scales.offset) check(s);
  for (const auto& s : scales.site) check(s);
  if (!scales.girth.empty() && scales.girth.size() != links_.size())
    throw Error(
        fmt::format("{} girth factors given, body '{}' has {} links", scales.girth.size(), name_, links_.size()));
  for (const double g : scales.girth)
    if (!(g > 0 && std::isfinite(g))) throw Error("body girth factors must be positive and finite");
  BodyModel b = *this;
  // Per link: its longest vector (a child's offset or a joint site), before and after.
  std::vector<double> before(links_.size(), 0.0), after(links_.size(), 0.0);
  auto note = [&](int l, const Eigen::Vector3d& v, const Eigen::Vector3d& s) {
    if (v.norm() > before[std::size_t(l)]) {
      before[std::size_t(l)] = v.norm();
      after[std::size_t(l)] = v.cwiseProduct(s).norm();
    }
  };
  for (std::size_t l = 0; l < links_.size(); ++l) {
    b.links_[l].offset = links_[l].offset.cwiseProduct(scales.offset[l]);
    if (links_[l].parent >= 0) note(links_[l].parent, links_[l].offset, scales.offset[l]);
  }
  for (std::size_t j = 0; j < joints_.size(); ++j) {
    b.joints_[j].at = joints_[j].at.cwiseProduct(scales.site[j]);
    note(joints_[j].link, joints_[j].at, scales.site[j]);
  }
  for (std::size_t l = 0; l < links_.size(); ++l) {
    if (!b.links_[l].shape) continue;
    if (before[l] > 0) {
      const double r = after[l] / before[l];
      b.links_[l].shape->centre *= r;
      b.links_[l].shape->semi_axes.z() *= r;
    }
    if (!scales.girth.empty()) {
      b.links_[l].shape->semi_axes.x() *= scales.girth[l];
      b.links_[l].shape->semi_axes.y() *= scales.girth[l];
    }
  }
  b.name_ = std::move(name);
  return b;
}

bool BodyModel::within_limits(const Eigen::VectorXd& q) const {
  if (q.size() != dof_count()) return false;
  for (int i = 0; i < dof_count(); ++i)
    if (!(q[i] >= dofs_[std::size_t(i)].min && q[i] <= dofs_[std::size_t(i)].max)) return false;
  return true;
}

void BodyModel::check_pose(const Eigen::VectorXd& q, std::string_view what) const {
  if (q.size() != dof_count())
    throw Error(fmt::format("{}: pose has {} values, body '{}' has {} DoFs", what, q.size(), name_, dof_count()));
  for (int i = 0; i < dof_count(); ++i)
    if (!std::isfinite(q[i]))
      throw Error(fmt::format("{}: pose value {} ({}) is not finite", what, i, dofs_[std::size_t(i)].name));
}

void BodyModel::forward(const double* q, LinkPose* out) const {
  for (std::size_t l = 0; l < links_.size(); ++l) {
    const Link& link = links_[l];
    Eigen::Vector3d t = link.offset;
    for (const int d : link.dofs) {
      const Dof& dof = dofs_[std::size_t(d)];
      if (dof.type == DofType::Tx) t.x() += dof.sign * q[d];
      else if (dof.type == DofType::Ty) t.y() += dof.sign * q[d];
      else if (dof.type == DofType::Tz) t.z() += dof.sign * q[d];
    }
    LinkPose& o = out[l];
    if (link.parent < 0) {
      o.R.setIdentity();
      o.p = t;
    } else {
      const LinkPose& P = out[link.parent];
      o.R = P.R;
      o.p = P.p + P.R * t;
    }
    // R <- R * R_axis(angle), in place: an elementary rotation mixes two columns.
    for (const int d : link.dofs) {
      const Dof& dof = dofs_[std::size_t(d)];
      if (!dof.rotational()) continue;
      const double a = dof.sign * q[d];
      const double c = std::cos(a), s = std::sin(a);
      const int u = dof.type == DofType::Rx ? 1 : dof.type == DofType::Ry ? 2 : 0;
      const int v = dof.type == DofType::Rx ? 2 : dof.type == DofType::Ry ? 0 : 1;
      const Eigen::Vector3d cu = o.R.col(u), cv = o.R.col(v);
      o.R.col(u) = c * cu + s * cv;
      o.R.col(v) = c * cv - s * cu;
    }
  }
}

std::vector<LinkPose> BodyModel::forward(const Eigen::VectorXd& q) const {
  check_pose(q, "forward kinematics");
  std::vector<LinkPose> out(links_.size());
  forward(q.data(), out.data());
  return out;
}

JointPositions BodyModel::joint_positions(const std::vector<LinkPose>& links) const {
  JointPositions j;
  for (std::size_t i = 0; i < joints_.size(); ++i) {
    const LinkPose& L = links.at(std::size_t(joints_[i].link));
    j[i] = L.p + L.R * joints_[i].at;
  }
  return j;
}

JointPositions BodyModel::joint_positions(const Eigen::VectorXd& q) const { return joint_positions(forward(q)); }

}  // namespace mocap

namespace mocap {

void BodyModel::save(const std::filesystem::path& file) const {
  auto vec = [](const Eigen::Vector3d& v) { return fmt::format("[{}, {}, {}]", v.x(), v.y(), v.z()); };
  auto quoted = [](const std::string& s) {
    std::string out = "\"";
    for (const char c : s) {
      if (c == '"' || c == '\\') out += '\\';
      out += c;
    }
    return out + "\"";
  };
  std::string t =
      fmt::format("# Written by mocap (BodyModel::save); format: docs/body-model.md.\nname = {}\nmotion_fps = {}\n",
                  quoted(name_), motion_fps_);
  for (const Link& l : links_) {
    t += fmt::format("\n[[link]]\nname = {}\n", quoted(l.name));
    if (l.parent >= 0) t += fmt::format("parent = {}\n", quoted(links_[std::size_t(l.parent)].name));
    t += fmt::format("offset = {}\n", vec(l.offset));
    if (!l.dofs.empty()) {
      t += "dof = [\n";
      for (const int d : l.dofs) {
        const Dof& dof = dofs_[std::size_t(d)];
        static constexpr const char* kAxis[] = {"tx", "ty", "tz", "x", "y", "z"};
        const double unit = dof.rotational() ? 180.0 / std::numbers::pi : 1.0;
        t += fmt::format("  {{ name = {}, axis = \"{}{}\", min = {}, max = {}, motion = {} }},\n", quoted(dof.name),
                         dof.sign < 0 ? "-" : "", kAxis[int(dof.type)], dof.min * unit, dof.max * unit,
                         dof.motion * unit);
      }
      t += "]\n";
    }
    if (l.shape)
      t += fmt::format("shape = {{ centre = {}, semi_axes = {}, exponents = [{}, {}] }}\n", vec(l.shape->centre),
                       vec(l.shape->semi_axes), l.shape->e1, l.shape->e2);
  }
  t += "\n[joints]\n";
  for (const JointSite& j : joints_)
    t += fmt::format("{} = {{ link = {}, at = {} }}\n", j.name, quoted(links_[std::size_t(j.link)].name), vec(j.at));
  for (const ShbmLevel& level : shbm_.levels()) {
    t += fmt::format("\n[[shbm]]\nname = {}\nadds = [", quoted(level.name));
    for (std::size_t i = 0; i < level.new_links.size(); ++i)
      t += fmt::format("{}{}", i ? ", " : "", quoted(links_[std::size_t(level.new_links[i])].name));
    t += "]\n";
  }
  write_text_atomically(file, t);
}

}  // namespace mocap

#include "mocap/pipeline/gltf_writer.h"

#include "mocap/atomic_file.h"
#include "mocap/error.h"

#include <Eigen/Geometry>
#include <fmt/format.h>
#include <tiny_gltf.h>

#include <cmath>
#include <cstring>
#include <numbers>
#include <sstream>

namespace mocap::pipeline {

namespace {

// mocap z up -> glTF y up, and rotations conjugated alike (see bvh_writer.cpp).
Eigen::Matrix3d y_up() {
  Eigen::Matrix3d C;
  C << 1, 0, 0, 0, 0, 1, 0, -1, 0;
  return C;
}

struct Blob {
  std::vector<unsigned char> bytes;
  // Appends floats (4-byte aligned) and returns the byte offset.
  std::size_t add(const void* data, std::size_t n) {
    while (bytes.size() % 4) bytes.push_back(0);
    const std::size_t at = bytes.size();
    bytes.resize(at + n);
    std::memcpy(bytes.data() + at, data, n);
    return at;
  }
};

int accessor(tinygltf::Model& m, Blob& blob, const std::vector<float>& v, int components, int type, int target,
             bool min_max) {
  tinygltf::BufferView view;
  view.buffer = 0;
  view.byteOffset = blob.add(v.data(), v.size() * sizeof(float));
  view.byteLength = v.size() * sizeof(float);
  if (target) view.target = target;
  m.bufferViews.push_back(view);
  tinygltf::Accessor a;
  a.bufferView = int(m.bufferViews.size()) - 1;
  a.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
  a.count = v.size() / std::size_t(components);
  a.type = type;
  if (min_max) {
    a.minValues.assign(std::size_t(components), 1e300);
    a.maxValues.assign(std::size_t(components), -1e300);
    for (std::size_t i = 0; i < v.size(); ++i) {
      auto& lo = a.minValues[i % std::size_t(components)];
      auto& hi = a.maxValues[i % std::size_t(components)];
      lo = std::min(lo, double(v[i]));
      hi = std::max(hi, double(v[i]));
    }
  }
  m.accessors.push_back(a);
  return int(m.accessors.size()) - 1;
}

// The link's super-ellipsoid as a triangle mesh in the link's (y-up) frame.
int shape_mesh(tinygltf::Model& m, Blob& blob, const SuperEllipsoid& s, const std::string& name) {
  constexpr int kRings = 12, kSegments = 20;
  auto spow = [](double x, double e) { return std::copysign(std::pow(std::abs(x), e), x); };
  const Eigen::Matrix3d C = y_up();
  std::vector<float> pos;
  for (int i = 0; i <= kRings; ++i) {
    const double eta = -std::numbers::pi / 2 + std::numbers::pi * i / kRings;
    for (int j = 0; j <= kSegments; ++j) {
      const double om = -std::numbers::pi + 2 * std::numbers::pi * j / kSegments;
      const Eigen::Vector3d p(s.semi_axes.x() * spow(std::cos(eta), s.e1) * spow(std::cos(om), s.e2),
                              s.semi_axes.y() * spow(std::cos(eta), s.e1) * spow(std::sin(om), s.e2),
                              s.semi_axes.z() * spow(std::sin(eta), s.e1));
      const Eigen::Vector3d q = C * (p + s.centre);
      pos.insert(pos.end(), {float(q.x()), float(q.y()), float(q.z())});
    }
  }
  std::vector<std::uint16_t> idx;
  for (int i = 0; i < kRings; ++i)
    for (int j = 0; j < kSegments; ++j) {
      const auto a = std::uint16_t(i * (kSegments + 1) + j), b = std::uint16_t(a + kSegments + 1);
      idx.insert(idx.end(), {a, b, std::uint16_t(a + 1), std::uint16_t(a + 1), b, std::uint16_t(b + 1)});
    }
  const int position = accessor(m, blob, pos, 3, TINYGLTF_TYPE_VEC3, TINYGLTF_TARGET_ARRAY_BUFFER, true);
  tinygltf::BufferView view;
  view.buffer = 0;
  view.byteOffset = blob.add(idx.data(), idx.size() * sizeof(std::uint16_t));
  view.byteLength = idx.size() * sizeof(std::uint16_t);
  view.target = TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER;
  m.bufferViews.push_back(view);
  tinygltf::Accessor ia;
  ia.bufferView = int(m.bufferViews.size()) - 1;
  ia.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT;
  ia.count = idx.size();
  ia.type = TINYGLTF_TYPE_SCALAR;
  m.accessors.push_back(ia);
  tinygltf::Primitive prim;
  prim.attributes["POSITION"] = position;
  prim.indices = int(m.accessors.size()) - 1;
  prim.mode = TINYGLTF_MODE_TRIANGLES;
  prim.material = 0;
  tinygltf::Mesh mesh;
  mesh.name = name;
  mesh.primitives.push_back(prim);
  m.meshes.push_back(mesh);
  return int(m.meshes.size()) - 1;
}

}  // namespace

void write_body_gltf(const std::filesystem::path& file, const BodyModel& body,
                     const std::vector<Eigen::VectorXd>& poses, double fps) {
  if (!(fps > 0)) throw Error(fmt::format("{}: frame rate must be positive", file.string()));
  if (poses.empty()) throw Error(fmt::format("{}: no frames to write", file.string()));
  tinygltf::Model m;
  m.asset.version = "2.0";
  m.asset.generator = "mocap";
  Blob blob;
  tinygltf::Material skin;
  skin.name = "body";
  skin.pbrMetallicRoughness.baseColorFactor = {0.8, 0.55, 0.4, 1.0};
  skin.pbrMetallicRoughness.metallicFactor = 0.0;
  m.materials.push_back(skin);
  const Eigen::Matrix3d C = y_up();
  const int links = body.link_count();
  // Nodes 0 .. links-1 are the links; then their shapes; then the tip joints.
  m.nodes.resize(static_cast<std::size_t>(links));
  for (int l = 0; l < links; ++l) m.nodes[std::size_t(l)].name = body.links()[std::size_t(l)].name;
  for (int l = 0; l < links; ++l) {
    const Link& link = body.links()[std::size_t(l)];
    if (link.parent >= 0) m.nodes[std::size_t(link.parent)].children.push_back(l);
    if (link.shape) {
      tinygltf::Node n;
      n.name = link.name + "_shape";
      n.mesh = shape_mesh(m, blob, *link.shape, link.name);
      m.nodes.push_back(n);
      m.nodes[std::size_t(l)].children.push_back(int(m.nodes.size()) - 1);
    }
  }
  for (const auto& j : body.joints())
    if (j.at.norm() > 1e-9) {
      tinygltf::Node n;
      n.name = body.links()[std::size_t(j.link)].name + "_end";
      const Eigen::Vector3d t = C * j.at;
      n.translation = {t.x(), t.y(), t.z()};
      m.nodes.push_back(n);
      m.nodes[std::size_t(j.link)].children.push_back(int(m.nodes.size()) - 1);
    }
  // The animation: every link's local translation and rotation at every frame.
  std::vector<float> times;
  for (std::size_t f = 0; f < poses.size(); ++f) times.push_back(float(double(f) / fps));
  std::vector<std::vector<float>> tr(static_cast<std::size_t>(links)), rot(static_cast<std::size_t>(links));
  std::vector<LinkPose> lp(static_cast<std::size_t>(links));
  for (const auto& q : poses) {
    body.check_pose(q, file.string());
    body.forward(q.data(), lp.data());
    for (int l = 0; l < links; ++l) {
      const Link& link = body.links()[std::size_t(l)];
      const LinkPose& P = lp[std::size_t(l)];
      Eigen::Matrix3d R_local = P.R;
      Eigen::Vector3d t_local = P.p;
      if (link.parent >= 0) {
        const LinkPose& Q = lp[std::size_t(link.parent)];
        R_local = Q.R.transpose() * P.R;
        t_local = Q.R.transpose() * (P.p - Q.p);
      }
      const Eigen::Vector3d t = C * t_local;
      Eigen::Quaterniond r(C * R_local * C.transpose());
      r.normalize();
      // One hemisphere from frame to frame, so that interpolation takes the short way.
      auto& rv = rot[std::size_t(l)];
      if (!rv.empty()) {
        const Eigen::Quaterniond prev(rv[rv.size() - 1], rv[rv.size() - 4], rv[rv.size() - 3], rv[rv.size() - 2]);
        if (prev.dot(r) < 0) r.coeffs() = -r.coeffs();
      }
      tr[std::size_t(l)].insert(tr[std::size_t(l)].end(), {float(t.x()), float(t.y()), float(t.z())});
      rv.insert(rv.end(), {float(r.x()), float(r.y()), float(r.z()), float(r.w())});
    }
  }
  tinygltf::Animation anim;
  anim.name = "motion";
  const int input = accessor(m, blob, times, 1, TINYGLTF_TYPE_SCALAR, 0, true);
  for (int l = 0; l < links; ++l) {
    for (const bool is_rot : {false, true}) {
      tinygltf::AnimationSampler s;
      s.input = input;
      s.output = is_rot ? accessor(m, blob, rot[std::size_t(l)], 4, TINYGLTF_TYPE_VEC4, 0, false)
                        : accessor(m, blob, tr[std::size_t(l)], 3, TINYGLTF_TYPE_VEC3, 0, false);
      s.interpolation = "LINEAR";
      anim.samplers.push_back(s);
      tinygltf::AnimationChannel c;
      c.sampler = int(anim.samplers.size()) - 1;
      c.target_node = l;
      c.target_path = is_rot ? "rotation" : "translation";
      anim.channels.push_back(c);
    }
  }
  m.animations.push_back(anim);
  tinygltf::Buffer buffer;
  buffer.data = blob.bytes;
  m.buffers.push_back(buffer);
  tinygltf::Scene scene;
  scene.name = body.name();
  scene.nodes = {0};
  m.scenes.push_back(scene);
  m.defaultScene = 0;
  std::ostringstream out;
  tinygltf::TinyGLTF writer;
  if (!writer.WriteGltfSceneToStream(&m, out, false, true))
    throw Error(fmt::format("{}: the glTF writer failed", file.string()));
  write_text_atomically(file, out.str());
}

}  // namespace mocap::pipeline

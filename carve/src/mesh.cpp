#include "mocap/carve/mesh.h"

#include "mocap/error.h"

#include <fmt/format.h>
#include <tiny_obj_loader.h>

#include <map>

namespace mocap::carve {

void check_closed(const Mesh& m, const std::string& source) {
  if (m.vertices.empty() || m.triangles.empty()) throw Error(fmt::format("{}: the mesh is empty", source));
  for (const auto& v : m.vertices)
    if (!v.allFinite()) throw Error(fmt::format("{}: a vertex is not finite", source));
  std::map<std::pair<int, int>, int> edges;  // directed edge -> count
  for (std::size_t t = 0; t < m.triangles.size(); ++t) {
    const auto& tri = m.triangles[t];
    for (int k = 0; k < 3; ++k) {
      if (tri[std::size_t(k)] < 0 || tri[std::size_t(k)] >= int(m.vertices.size()))
        throw Error(fmt::format("{}: triangle {} refers to vertex {} of {}", source, t, tri[std::size_t(k)],
                                m.vertices.size()));
      ++edges[{tri[std::size_t(k)], tri[std::size_t((k + 1) % 3)]}];
    }
  }
  for (const auto& [e, n] : edges) {
    const auto back = edges.find({e.second, e.first});
    if (n != 1 || back == edges.end() || back->second != 1)
      throw Error(
          fmt::format("{}: the mesh is not a closed, consistently oriented surface (edge {}-{}); "
                      "occluders must be solids",
                      source, e.first + 1, e.second + 1));
  }
}

Mesh read_obj(const std::filesystem::path& file, double unit_scale) {
  if (!std::filesystem::exists(file)) throw Error(fmt::format("{}: occluder mesh not found", file.string()));
  tinyobj::ObjReaderConfig config;
  config.triangulate = true;
  config.vertex_color = false;
  tinyobj::ObjReader reader;
  if (!reader.ParseFromFile(file.string(), config)) {
    std::string e = reader.Error();
    while (!e.empty() && (e.back() == '\n' || e.back() == '\r')) e.pop_back();
    throw Error(fmt::format("{}: cannot read the OBJ mesh: {}", file.string(), e.empty() ? "unknown error" : e));
  }
  Mesh m;
  m.name = file.stem().string();
  const auto& v = reader.GetAttrib().vertices;
  for (std::size_t i = 0; i + 2 < v.size(); i += 3)
    m.vertices.emplace_back(double(v[i]) * unit_scale, double(v[i + 1]) * unit_scale, double(v[i + 2]) * unit_scale);
  for (const auto& shape : reader.GetShapes()) {
    const auto& idx = shape.mesh.indices;
    std::size_t offset = 0;
    for (const auto fv : shape.mesh.num_face_vertices) {
      if (fv != 3)
        throw Error(
            fmt::format("{}: a face of '{}' has {} vertices after triangulation", file.string(), shape.name, int(fv)));
      m.triangles.push_back({idx[offset].vertex_index, idx[offset + 1].vertex_index, idx[offset + 2].vertex_index});
      offset += fv;
    }
  }
  check_closed(m, file.string());
  return m;
}

Mesh box_mesh(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, std::string name) {
  Mesh m;
  m.name = std::move(name);
  for (int i = 0; i < 8; ++i)
    m.vertices.emplace_back(i & 1 ? hi.x() : lo.x(), i & 2 ? hi.y() : lo.y(), i & 4 ? hi.z() : lo.z());
  // Outward counter-clockwise faces of the unit cube with vertex bits (x, y, z).
  const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : quads) {
    m.triangles.push_back({q[0], q[1], q[2]});
    m.triangles.push_back({q[0], q[2], q[3]});
  }
  return m;
}

}  // namespace mocap::carve

// Static occluder meshes (OBJ), closed and triangulated, in metres.
#pragma once

#include <Eigen/Core>

#include <array>
#include <filesystem>
#include <string>
#include <vector>

namespace mocap::carve {

struct Mesh {
  std::string name;
  std::vector<Eigen::Vector3d> vertices;
  std::vector<std::array<int, 3>> triangles;  // counter-clockwise seen from outside
};

/// Reads an OBJ file (polygons are fan-triangulated), scaling coordinates by `unit_scale`.
/// Throws mocap::Error naming the file for an unreadable or malformed file, an empty mesh,
/// an index out of range, or a mesh that is not closed (every edge shared by exactly two
/// triangles): occlusion needs a solid.
Mesh read_obj(const std::filesystem::path& file, double unit_scale = 1.0);

/// An axis-aligned box as a closed mesh (tests, demos).
Mesh box_mesh(const Eigen::Vector3d& min, const Eigen::Vector3d& max, std::string name = "box");

/// Throws mocap::Error naming `source` unless the mesh is closed and non-degenerate.
void check_closed(const Mesh& mesh, const std::string& source);

}  // namespace mocap::carve

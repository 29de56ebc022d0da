// motion.glb: the tracked body as glTF 2.0 (binary), written with tinygltf: one node per link
// in the body's hierarchy, animated by its translation and rotation, each carrying its
// super-ellipsoid as a mesh, and one node per tip joint (head top, wrists, ankles) named
// "<link>_end". y up and metres, as glTF requires (mocap's (x, y, z) become (x, z, -y)).
// Blender's glTF importer, three.js and any web glTF viewer open it (docs/outputs.md).
#pragma once

#include "mocap/body_model.h"

#include <Eigen/Core>

#include <filesystem>
#include <vector>

namespace mocap::pipeline {

void write_body_gltf(const std::filesystem::path& file, const BodyModel& body,
                     const std::vector<Eigen::VectorXd>& poses, double fps);

}  // namespace mocap::pipeline

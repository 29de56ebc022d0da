// The brute-force reference carver: every voxel centre is projected into every mask.
// A camera sees a voxel when the centre is in front of it, projects inside the image (to the
// nearest pixel) and the segment to the camera centre meets no occluder; the same voting rule
// as SilhouetteCarver decides. The truth for tests and the baseline for mocap-bench.
#pragma once

#include "mocap/carve/carver.h"

namespace mocap::carve {

/// `options.threads` (0: all cores) run z-slices in parallel; each voxel is decided alone.
void reference_carve(const std::vector<Camera>& cameras, const std::vector<cv::Mat>& masks,
                     const std::vector<Mesh>& occluders, const CarveOptions& options, VoxelGrid& out);

/// Voxels whose centre projects within `pixels` of a mask or image boundary in some camera
/// that sees it: where a polygonal silhouette and a pixel lookup may legitimately differ.
VoxelGrid boundary_voxels(const std::vector<Camera>& cameras, const std::vector<cv::Mat>& masks,
                          const VoxelGrid& volume, double pixels);

}  // namespace mocap::carve

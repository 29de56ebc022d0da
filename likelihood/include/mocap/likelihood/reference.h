// The plain reference: every voxel centre of each shape's bounding box is tested one by one
// with the shape's inside-outside function; a voxel inside several shapes counts once.
// The truth for tests and the baseline for mocap-bench. Keep it simple.
#pragma once

#include "mocap/likelihood/posed_shape.h"
#include "mocap/voxel_grid.h"

#include <span>

namespace mocap::likelihood {

OverlapCounts reference_counts(const VoxelGrid& grid, std::span<const PosedShape> shapes);

/// The set D itself, as a grid shaped like `grid` (for rendering test scenes and pictures).
VoxelGrid reference_rasterize(const VoxelGrid& grid, std::span<const PosedShape> shapes);

}  // namespace mocap::likelihood

// Connected components of an occupancy grid (6-neighbourhood).
#pragma once

#include "mocap/voxel_grid.h"

#include <cstdint>

namespace mocap::carve {

/// The largest 6-connected set of occupied voxels (the person, without spurious blobs that
/// noisy masks leave); an empty grid stays empty.
VoxelGrid largest_component(const VoxelGrid& grid);

}  // namespace mocap::carve

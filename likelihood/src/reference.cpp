#include "mocap/likelihood/reference.h"

#include <algorithm>
#include <cmath>

namespace mocap::likelihood {

namespace {

struct Box {
  Eigen::Vector3i lo, hi;  // inclusive voxel index range; empty if any lo > hi
};

Box voxel_box(const VoxelGrid& g, const PosedShape& s) {
  const Eigen::Vector3d e = s.half_extent();
  Box b;
  for (int a = 0; a < 3; ++a) {
    const double lo = (s.c[a] - e[a] - g.origin()[a]) / g.voxel_size() - 0.5;
    const double hi = (s.c[a] + e[a] - g.origin()[a]) / g.voxel_size() - 0.5;
    b.lo[a] = std::max(0, int(std::floor(lo)));
    b.hi[a] = std::min(g.dims()[a] - 1, int(std::ceil(hi)));
  }
  return b;
}

}  // namespace

VoxelGrid reference_rasterize(const VoxelGrid& grid, std::span<const PosedShape> shapes) {
  VoxelGrid d(grid.origin(), grid.voxel_size(), grid.dims());
  for (const PosedShape& s : shapes) {
    const Box b = voxel_box(grid, s);
    for (int x = b.lo.x(); x <= b.hi.x(); ++x)
      for (int y = b.lo.y(); y <= b.hi.y(); ++y)
        for (int z = b.lo.z(); z <= b.hi.z(); ++z)
          if (s.contains(grid.centre(x, y, z))) d.set(x, y, z);
  }
  return d;
}

OverlapCounts reference_counts(const VoxelGrid& grid, std::span<const PosedShape> shapes) {
  const VoxelGrid d = reference_rasterize(grid, shapes);
  OverlapCounts c;
  for (std::size_t i = 0; i < d.words().size(); ++i) {
    c.body += std::popcount(d.words()[i]);
    c.overlap += std::popcount(d.words()[i] & grid.words()[i]);
  }
  return c;
}

}  // namespace mocap::likelihood

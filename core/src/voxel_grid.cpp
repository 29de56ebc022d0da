#include "mocap/voxel_grid.h"

#include "mocap/error.h"

#include <fmt/format.h>

#include <cmath>

namespace mocap {

VoxelGrid::VoxelGrid(const Eigen::Vector3d& origin, double voxel_size, const Eigen::Vector3i& dims)
    : origin_(origin), voxel_size_(voxel_size), dims_(dims) {
  if (!(voxel_size > 0) || !std::isfinite(voxel_size))
    throw Error(fmt::format("voxel grid: voxel size must be a positive number, got {}", voxel_size));
  if (!origin.allFinite()) throw Error("voxel grid: origin is not finite");
  if (dims.minCoeff() <= 0)
    throw Error(fmt::format("voxel grid: size {}x{}x{} voxels is empty", dims.x(), dims.y(), dims.z()));
  const double total = double(dims.x()) * dims.y() * dims.z();
  if (total > 4e9)
    throw Error(fmt::format("voxel grid: {}x{}x{} voxels is too large (over 4e9)", dims.x(), dims.y(), dims.z()));
  words_per_row_ = (dims.z() + 63) / 64;
  bits_.assign(std::size_t(dims.x()) * std::size_t(dims.y()) * std::size_t(words_per_row_), 0);
}

VoxelGrid VoxelGrid::covering(const Eigen::Vector3d& min, const Eigen::Vector3d& max, double voxel_size) {
  if (!(voxel_size > 0)) throw Error(fmt::format("voxel grid: voxel size must be positive, got {}", voxel_size));
  const Eigen::Vector3d extent = max - min;
  if (!extent.allFinite() || extent.minCoeff() <= 0)
    throw Error(fmt::format("voxel grid: volume [{}, {}, {}]..[{}, {}, {}] has zero or negative size", min.x(), min.y(),
                            min.z(), max.x(), max.y(), max.z()));
  Eigen::Vector3i dims;
  for (int a = 0; a < 3; ++a) dims[a] = std::max(1, int(std::ceil(extent[a] / voxel_size - 1e-9)));
  return VoxelGrid(min, voxel_size, dims);
}

std::optional<Eigen::Vector3i> VoxelGrid::index_of(const Eigen::Vector3d& world) const {
  const Eigen::Vector3d f = (world - origin_) / voxel_size_;
  Eigen::Vector3i i;
  for (int a = 0; a < 3; ++a) {
    const double v = std::floor(f[a]);
    if (!(v >= 0 && v < dims_[a])) return std::nullopt;
    i[a] = int(v);
  }
  return i;
}

void VoxelGrid::set_span(int ix, int iy, int z0, int z1) {
  std::uint64_t* r = row(ix, iy);
  for (int w = z0 >> 6; w <= (z1 >> 6); ++w) {
    const int lo = w == (z0 >> 6) ? (z0 & 63) : 0;
    const int hi = w == (z1 >> 6) ? (z1 & 63) : 63;
    r[w] |= bit_range(lo, hi);
  }
}

int VoxelGrid::count_span(int ix, int iy, int z0, int z1) const {
  const std::uint64_t* r = row(ix, iy);
  int n = 0;
  for (int w = z0 >> 6; w <= (z1 >> 6); ++w) {
    const int lo = w == (z0 >> 6) ? (z0 & 63) : 0;
    const int hi = w == (z1 >> 6) ? (z1 & 63) : 63;
    n += std::popcount(r[w] & bit_range(lo, hi));
  }
  return n;
}

std::int64_t VoxelGrid::count() const {
  std::int64_t n = 0;
  for (std::uint64_t w : bits_) n += std::popcount(w);
  return n;
}

void VoxelGrid::clear() { std::fill(bits_.begin(), bits_.end(), 0); }

}  // namespace mocap

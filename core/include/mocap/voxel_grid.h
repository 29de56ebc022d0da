// Axis-aligned voxel occupancy grid, bit-packed along z.
//
// The volume [origin, origin + dims * voxel_size) is cut into cubic voxels; voxel (ix, iy, iz)
// has its centre at origin + (i + 0.5) * voxel_size. Occupancy is stored one bit per voxel in
// rows that run along z (the vertical axis: an upright person crosses few, long rows), each row
// padded to whole 64-bit words, row (ix, iy) at words [(iy * nx + ix) * words_per_row, ...).
// Carving writes spans of rows and the likelihood counts spans of rows with popcount.
#pragma once

#include <Eigen/Core>

#include <bit>
#include <cstdint>
#include <optional>
#include <vector>

namespace mocap {

class VoxelGrid {
 public:
  VoxelGrid() = default;
  /// Throws mocap::Error for a non-positive voxel size or a grid of zero size.
  VoxelGrid(const Eigen::Vector3d& origin, double voxel_size, const Eigen::Vector3i& dims);
  /// The smallest grid of `voxel_size` voxels covering the box [min, max].
  static VoxelGrid covering(const Eigen::Vector3d& min, const Eigen::Vector3d& max, double voxel_size);

  const Eigen::Vector3d& origin() const { return origin_; }
  double voxel_size() const { return voxel_size_; }
  const Eigen::Vector3i& dims() const { return dims_; }
  int nx() const { return dims_.x(); }
  int ny() const { return dims_.y(); }
  int nz() const { return dims_.z(); }
  int words_per_row() const { return words_per_row_; }
  std::int64_t voxel_count() const { return std::int64_t(nx()) * ny() * nz(); }
  Eigen::Vector3d max_corner() const { return origin_ + dims_.cast<double>() * voxel_size_; }

  Eigen::Vector3d centre(int ix, int iy, int iz) const {
    return origin_ + (Eigen::Vector3d(ix, iy, iz) + Eigen::Vector3d::Constant(0.5)) * voxel_size_;
  }
  /// Index of the voxel containing `world`, or nothing outside the volume.
  std::optional<Eigen::Vector3i> index_of(const Eigen::Vector3d& world) const;

  const std::uint64_t* row(int ix, int iy) const { return bits_.data() + row_offset(ix, iy); }
  std::uint64_t* row(int ix, int iy) { return bits_.data() + row_offset(ix, iy); }
  std::size_t row_offset(int ix, int iy) const {
    return (std::size_t(iy) * std::size_t(nx()) + std::size_t(ix)) * std::size_t(words_per_row_);
  }
  const std::vector<std::uint64_t>& words() const { return bits_; }
  std::vector<std::uint64_t>& words() { return bits_; }

  bool get(int ix, int iy, int iz) const { return (row(ix, iy)[iz >> 6] >> (iz & 63)) & 1u; }
  void set(int ix, int iy, int iz, bool on = true) {
    std::uint64_t& w = row(ix, iy)[iz >> 6];
    const std::uint64_t m = std::uint64_t(1) << (iz & 63);
    w = on ? (w | m) : (w & ~m);
  }
  /// Sets voxels z0..z1 (inclusive) of row (ix, iy).
  void set_span(int ix, int iy, int z0, int z1);
  /// Number of occupied voxels among z0..z1 (inclusive) of row (ix, iy).
  int count_span(int ix, int iy, int z0, int z1) const;
  std::int64_t count() const;
  void clear();
  /// The same volume at twice the voxel size (coarse-to-fine scoring): voxel (I, J, K) covers
  /// the 2 x 2 x 2 voxels (2I..2I+1, 2J..2J+1, 2K..2K+1) and is set when at least `min_set` of
  /// them are (voxels past the grid's edge count as empty). Same origin; dims rounded up.
  VoxelGrid coarsened(int min_set = 4) const;
  /// Writes coarsened(min_set) into `out`, reusing its memory when it already has that shape.
  void coarsen_into(VoxelGrid& out, int min_set = 4) const;

  bool same_shape(const VoxelGrid& o) const {
    return dims_ == o.dims_ && origin_ == o.origin_ && voxel_size_ == o.voxel_size_;
  }

 private:
  Eigen::Vector3d origin_ = Eigen::Vector3d::Zero();
  double voxel_size_ = 0;
  Eigen::Vector3i dims_ = Eigen::Vector3i::Zero();
  int words_per_row_ = 0;
  std::vector<std::uint64_t> bits_;
};

/// Mask of bits lo..hi (inclusive) within one 64-bit word, 0 <= lo <= hi <= 63.
inline std::uint64_t bit_range(int lo, int hi) {
  const std::uint64_t upper = hi == 63 ? ~std::uint64_t(0) : ((std::uint64_t(1) << (hi + 1)) - 1);
  return upper & (~std::uint64_t(0) << lo);
}

}  // namespace mocap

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

namespace {

// One fine word's 32 bit pairs (z = 2k, 2k + 1) as counts in nibbles: the even pairs' in `even`
// (nibble m: pair 2m), the odd pairs' in `odd` (nibble m: pair 2m + 1), each 0..2.
inline void pair_counts(std::uint64_t w, std::uint64_t& even, std::uint64_t& odd) {
  constexpr std::uint64_t k55 = 0x5555555555555555ull, k33 = 0x3333333333333333ull;
  const std::uint64_t pairs = (w & k55) + ((w >> 1) & k55);  // 2-bit fields: 0..2
  even = pairs & k33;
  odd = (pairs >> 2) & k33;
}

// Nibble sums (0..8) to one bit per nibble, set when the sum is at least `min_set`, then the 32
// flags of (even, odd) interleaved into the low 32 bits: bit k for pair k.
inline std::uint64_t pack_flags(std::uint64_t even, std::uint64_t odd, int min_set) {
  constexpr std::uint64_t k11 = 0x1111111111111111ull;
  // sum >= t  <=>  sum + (8 - t) has bit 3 set (sums and t within 0..8, so no carry out of a nibble
  // except for sum + 8 - t = 16, which needs sum = 8 and t = 0: t is at least 1).
  const std::uint64_t add = k11 * std::uint64_t(8 - min_set);
  const std::uint64_t fe = ((even + add) >> 3) & k11, fo = ((odd + add) >> 3) & k11;
  std::uint64_t f = fe | (fo << 1);  // bits 4m (pair 2m) and 4m + 1 (pair 2m + 1)
  f = (f | (f >> 2)) & 0x0F0F0F0F0F0F0F0Full;
  f = (f | (f >> 4)) & 0x00FF00FF00FF00FFull;
  f = (f | (f >> 8)) & 0x0000FFFF0000FFFFull;
  f = (f | (f >> 16)) & 0x00000000FFFFFFFFull;
  return f;
}

}  // namespace

VoxelGrid VoxelGrid::coarsened(int min_set) const {
  VoxelGrid out;
  coarsen_into(out, min_set);
  return out;
}

void VoxelGrid::coarsen_into(VoxelGrid& out, int min_set) const {
  if (min_set < 1 || min_set > 8)
    throw Error(fmt::format("voxel grid: coarsening needs 1 to 8 of the 8 voxels set, got {}", min_set));
  if (bits_.empty()) throw Error("voxel grid: coarsening an empty grid");
  const Eigen::Vector3i cd((nx() + 1) / 2, (ny() + 1) / 2, (nz() + 1) / 2);
  if (!(out.dims_ == cd && out.origin_ == origin_ && out.voxel_size_ == 2 * voxel_size_))
    out = VoxelGrid(origin_, 2 * voxel_size_, cd);
  const int fw = words_per_row_, cw = out.words_per_row_;
  for (int J = 0; J < cd.y(); ++J)
    for (int I = 0; I < cd.x(); ++I) {
      // The (up to) four fine rows under coarse row (I, J).
      const std::uint64_t* rows[4];
      int nr = 0;
      for (int dj = 0; dj < 2; ++dj)
        for (int di = 0; di < 2; ++di)
          if (2 * I + di < nx() && 2 * J + dj < ny()) rows[nr++] = row(2 * I + di, 2 * J + dj);
      std::uint64_t* dst = out.row(I, J);
      for (int W = 0; W < cw; ++W) {
        std::uint64_t word = 0;
        for (int half = 0; half < 2; ++half) {
          const int w = 2 * W + half;
          if (w >= fw) break;
          std::uint64_t even = 0, odd = 0;
          for (int r = 0; r < nr; ++r) {
            std::uint64_t e, o;
            pair_counts(rows[r][w], e, o);
            even += e;
            odd += o;
          }
          word |= pack_flags(even, odd, min_set) << (32 * half);
        }
        dst[W] = word;
      }
    }
}

}  // namespace mocap

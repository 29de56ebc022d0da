// The fast rasterizer: D_x as spans of the grid's z-rows, counted with word-wide popcount.
//
// For each shape, every z-row (ix, iy) that crosses it gets the interval of voxel centres
// inside (convex shapes meet a line in one interval). For ellipsoids (exponents 1, 1) it is
// found in closed form: a quadratic per row, the footprint of rows from the projected ellipse.
// For other super-ellipsoids the rows are those of the shadow of the outer cylinder or box, and
// each row's interval is bracketed in closed form between chords of shapes known to lie inside
// it (an inscribed ball, and boxes or cylinders at five heights, with corners on the surface)
// and outside it (a circumscribed ball cut by the bounding box or cylinder and by
// support-function slabs); each end is then found from its inner bracket outwards, screening
// centres with exact monotone bounds from tabulated profile functions (or, for round parts
// whose 2/e1 is an integer from 3 to 8, with F itself, made of products and roots, and a margin
// far above rounding), and the rare centres the screen cannot settle go to the inside-outside
// function (docs/likelihood.md). Intervals are
// OR-ed into a per-thread bit grid shaped like Z, so a voxel inside two shapes counts once,
// and only the bits new to D are counted against Z (a row's first span in a call simply
// overwrites its words, so the bit grid is never cleared). Voxel centres within 1e-6 voxel of an
// analytic boundary are decided by the inside-outside function itself, so the counts equal
// the reference's (reference.h) exactly, ties included.
#pragma once

#include "mocap/likelihood/posed_shape.h"
#include "mocap/voxel_grid.h"

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

namespace mocap::likelihood {

struct RowBatch;
struct SuperTables;

class SpanRasterizer {
 public:
  /// Scratch for grids shaped like `like`.
  explicit SpanRasterizer(const VoxelGrid& like);
  ~SpanRasterizer();
  SpanRasterizer(SpanRasterizer&&) noexcept;
  /// |D| and |D ∩ Z| for the union of `shapes`. Z must have the shape the rasterizer was made for.
  OverlapCounts count(const VoxelGrid& Z, std::span<const PosedShape> shapes);
  /// The number of z-row spans the last count() visited (for profiling).
  std::int64_t last_spans() const { return spans_; }

 private:
  std::vector<std::uint64_t> d_;          // D as bits; a row's words are valid when its epoch is this call's
  std::vector<std::uint32_t> row_epoch_;  // per z-row: the call that last wrote it
  std::uint32_t epoch_ = 0;
  std::vector<std::int32_t> line_i0_, line_i1_;  // each line's first and last row
  std::unique_ptr<RowBatch> batch_;
  std::vector<std::unique_ptr<SuperTables>> tables_;  // super-ellipsoid profiles, per exponent pair
  std::int64_t spans_ = 0;
};

}  // namespace mocap::likelihood

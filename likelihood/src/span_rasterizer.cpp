#include "mocap/likelihood/span_rasterizer.h"

#include "mocap/error.h"

#include <fmt/format.h>

#include <algorithm>
#include <bit>
#include <cmath>

namespace mocap::likelihood {

// Rows of one shape gathered for the two passes.
struct RowBatch {
  static constexpr int kSize = 2048;  // at least a grid's nx (checked by the rasterizer)
  int n = 0;
  alignas(64) double dx[kSize], dy[kSize];
  alignas(64) std::int32_t k0[kSize], k1[kSize], flag[kSize];
  std::size_t row[kSize];
};

namespace {

constexpr double kGuard = 1e-6;  // voxel units: closer than this to a boundary, ask the predicate


struct Target {
  const VoxelGrid& Z;
  std::int32_t* line_i0;  // per-line scratch, ny entries each
  std::int32_t* line_i1;
  RowBatch* batch;
  const std::uint64_t* z;
  std::uint64_t* d;
  std::uint32_t* row_epoch;  // per z-row: the call that last wrote its words of d
  std::uint32_t epoch;       // this call
  std::size_t wpr;
  OverlapCounts counts;
  std::int64_t spans;
};

// Counters kept in registers while one shape is rasterized (locals whose address never
// escapes), added to the target at the end.
struct Tally {
  std::int64_t body = 0, overlap = 0, spans = 0;
};

[[gnu::always_inline]] inline void add_word(const Target& t, Tally& c, std::size_t i, std::uint64_t m) {
  const std::uint64_t old = t.d[i];
  const std::uint64_t fresh = m & ~old;
  t.d[i] = old | m;
  c.body += std::popcount(fresh);
  c.overlap += std::popcount(fresh & t.z[i]);
}

// Adds the span k0..k1 of z-row `row` (its index: iy * nx + ix) to D. The first span a row
// gets in a call overwrites the row's words of d, so d never needs clearing between calls.
[[gnu::always_inline]] inline void add_span(const Target& t, Tally& c, std::size_t row, int k0, int k1) {
  ++c.spans;
  const int w0 = k0 >> 6, w1 = k1 >> 6;
  const std::uint64_t lo_mask = ~std::uint64_t(0) << (k0 & 63);
  const std::uint64_t hi_mask = ~std::uint64_t(0) >> (63 - (k1 & 63));
  const std::size_t off = row * t.wpr;
  if (t.row_epoch[row] != t.epoch) [[likely]] {
    t.row_epoch[row] = t.epoch;
    for (std::size_t w = 0; w < t.wpr; ++w) {
      const int wi = int(w);
      const std::uint64_t m = wi < w0 || wi > w1 ? 0 : (wi == w0 ? lo_mask : ~std::uint64_t(0)) & (wi == w1 ? hi_mask : ~std::uint64_t(0));
      t.d[off + w] = m;
      c.overlap += std::popcount(m & t.z[off + w]);
    }
    c.body += k1 - k0 + 1;
    return;
  }
  if (w0 == w1) {  // the common case; which case a row is runs in long streaks
    add_word(t, c, off + std::size_t(w0), lo_mask & hi_mask);
    return;
  }
  add_word(t, c, off + std::size_t(w0), lo_mask);
  for (int w = w0 + 1; w < w1; ++w) add_word(t, c, off + std::size_t(w), ~std::uint64_t(0));
  add_word(t, c, off + std::size_t(w1), hi_mask);
}

[[gnu::always_inline]] inline void commit(Target& t, const Tally& c) {
  t.counts.body += c.body;
  t.counts.overlap += c.overlap;
  t.spans += c.spans;
}

[[gnu::always_inline]] inline bool inside(const Target& t, const PosedShape& s, int i, int j, int k) {
  return s.contains(t.Z.centre(i, j, k));
}

// The coefficients of one ellipsoid in voxel units (see rasterize_ellipsoid).
struct Quadric {
  double m00, m01, m02, m11, m12, m22, inv_m22, gz;
};

// A row's interval of centre indices [lo, hi] (reals) and the discriminant: one expression,
// shared by the vectorised pass and the guard, so that both compute the same bits.
[[gnu::always_inline]] inline void row_ends(const Quadric& q, double dx, double dy, double& disc, double& lo,
                                            double& hi) {
  const double B = q.m02 * dx + q.m12 * dy;
  const double C = ((q.m00 * dx + 2 * q.m01 * dy) * dx + q.m11 * dy * dy) - 1.0;
  disc = B * B - q.m22 * C;
  const double half = std::sqrt(disc > 0.0 ? disc : 0.0) * q.inv_m22;
  const double mid = q.gz - B * q.inv_m22;
  lo = mid - half;
  hi = mid + half;
}

// Pass 1, branch-free so that it vectorises: each row's interval of centres [k0, k1], and a
// flag: 2 for rows that miss the shape or the volume, 1 for rows with an end within kGuard of
// a centre (settled by the predicate in pass 2), else 0.
[[gnu::always_inline]] inline void row_intervals(const Quadric q, const int n, const double top, const double disc_eps,
                                                 const double* __restrict dx, const double* __restrict dy,
                                                 std::int32_t* __restrict k0_out, std::int32_t* __restrict k1_out,
                                                 std::int32_t* __restrict flag_out) {
  for (int r = 0; r < n; ++r) {
    double disc, lo, hi;
    row_ends(q, dx[r], dy[r], disc, lo, hi);
    const double k0 = std::ceil(lo), k1 = std::floor(hi);
    const double margin = std::min(std::min(k0 - lo, lo - (k0 - 1)), std::min(hi - k1, (k1 + 1) - hi));
    const bool miss = (disc < -disc_eps) | (k1 < -1.0) | (k0 > top);
    k0_out[r] = std::int32_t(std::max(k0, -2.0));
    k1_out[r] = std::int32_t(std::min(k1, top + 1));
    flag_out[r] = miss ? 2 : (margin < kGuard ? 1 : 0);
  }
}

// Closed form for an ellipsoid, in voxel units: u = (p - c) / vs, F = u^T M u with
// M = vs^2 Rt^T diag(1/a^2) Rt. Along row (i, j): u = (dx, dy, k - gz).
[[gnu::always_inline]] inline void rasterize_ellipsoid(Target& t, const PosedShape& s) {
  const VoxelGrid& g = t.Z;
  const double vs = g.voxel_size();
  const Eigen::Vector3d inv_a2 = s.shape->semi_axes.cwiseInverse().cwiseAbs2() * (vs * vs);
  const Eigen::Matrix3d M = s.Rt.transpose() * inv_a2.asDiagonal() * s.Rt;
  const Eigen::Vector3d gc = (s.c - g.origin()) / vs - Eigen::Vector3d::Constant(0.5);  // centre, in index units
  const Eigen::Vector3d ext = s.half_extent() / vs;  // exact AABB of an ellipsoid, index units
  const int nx = g.nx(), ny = g.ny(), nz = g.nz();
  const int j0 = std::max(0, int(std::ceil(gc.y() - ext.y())) - 1);
  const int j1 = std::min(ny - 1, int(std::floor(gc.y() + ext.y())) + 1);
  const double m00 = M(0, 0), m01 = M(0, 1), m02 = M(0, 2), m11 = M(1, 1), m12 = M(1, 2), m22 = M(2, 2);
  const double inv_m22 = 1.0 / m22;
  // Footprint: disc(dx, dy) >= 0  <=>  A2 dx^2 + 2 A1 dy dx + A0(dy) <= 0.
  const double A2 = m22 * m00 - m02 * m02, A1 = m22 * m01 - m02 * m12, Ayy = m22 * m11 - m12 * m12;
  const double inv_A2 = 1.0 / A2;
  const double disc_eps = 1e-12 * m22;
  Tally c;
  // Each line's footprint first, for all lines at once (vectorised, off the rows' critical
  // path): rows whose centre lies in the footprint, widened by a hair so that rows exactly on
  // its edge are not lost to rounding (they are then settled by the guard below).
  {
    std::int32_t* __restrict a_out = t.line_i0;
    std::int32_t* __restrict b_out = t.line_i1;
    const int lines = j1 - j0 + 1;
    for (int l = 0; l < lines; ++l) {
      const double dy = (j0 + l) - gc.y();
      const double E = A1 * A1 * dy * dy - A2 * (Ayy * dy * dy - m22);
      const double w = std::sqrt(E > 0.0 ? E : 0.0) * inv_A2;
      const double xc = gc.x() - A1 * dy * inv_A2;
      a_out[l] = std::int32_t(std::max(std::ceil(xc - w - 1e-7), 0.0));
      b_out[l] = std::int32_t(std::min(std::floor(xc + w + 1e-7), double(nx - 1)));
    }
  }
  const double top = double(nz);
  const Quadric q{m00, m01, m02, m11, m12, m22, inv_m22, gc.z()};
  RowBatch& b = *t.batch;
  auto flush = [&]() __attribute__((always_inline)) {
    const int n = b.n;
    row_intervals(q, n, top, disc_eps, b.dx, b.dy, b.k0, b.k1, b.flag);
    // Pass 2: spans; the rare rows near a boundary are settled by the inside-outside function.
    for (int r = 0; r < n; ++r) {
      const int flag = b.flag[r];
      if (flag == 2) continue;
      int k0 = b.k0[r], k1 = b.k1[r];
      if (flag == 1) {
        double disc, lo, hi;
        row_ends(q, b.dx[r], b.dy[r], disc, lo, hi);
        const std::size_t row_index = b.row[r];
        const int i = int(row_index % std::size_t(nx)), j = int(row_index / std::size_t(nx));
        if (k0 - lo < kGuard && k0 >= 0 && k0 < nz && !inside(t, s, i, j, k0)) ++k0;
        if (lo - (k0 - 1) < kGuard && k0 - 1 >= 0 && k0 - 1 < nz && inside(t, s, i, j, k0 - 1)) --k0;
        if (hi - k1 < kGuard && k1 >= 0 && k1 < nz && !inside(t, s, i, j, k1)) --k1;
        if ((k1 + 1) - hi < kGuard && k1 + 1 >= 0 && k1 + 1 < nz && inside(t, s, i, j, k1 + 1)) ++k1;
      }
      k0 = std::max(k0, 0);
      k1 = std::min(k1, nz - 1);
      if (k0 <= k1) add_span(t, c, b.row[r], k0, k1);
    }
    b.n = 0;
  };
  // Gather the footprint's rows into batches, so the passes run over many rows at a time.
  b.n = 0;
  for (int j = j0; j <= j1; ++j) {
    const int i0 = t.line_i0[j - j0], n = t.line_i1[j - j0] - i0 + 1;
    if (n <= 0) continue;
    if (b.n + n > RowBatch::kSize) flush();
    const double dy = j - gc.y();
    const std::size_t row0 = std::size_t(j) * std::size_t(nx) + std::size_t(i0);
    double* __restrict dx_out = b.dx + b.n;
    double* __restrict dy_out = b.dy + b.n;
    std::size_t* __restrict row_out = b.row + b.n;
    for (int r = 0; r < n; ++r) {
      dx_out[r] = (i0 + r) - gc.x();
      dy_out[r] = dy;
      row_out[r] = row0 + std::size_t(r);
    }
    b.n += n;
  }
  flush();
  commit(t, c);
}

// Any exponents in (0, 2]: the row's candidates from the shape's local box, then an inside
// point and the interval's two ends by search with the inside-outside function.
[[gnu::always_inline]] inline void rasterize_general(Target& t, const PosedShape& s) {
  const VoxelGrid& g = t.Z;
  const double vs = g.voxel_size();
  const Eigen::Vector3d a = s.shape->semi_axes;
  const Eigen::Vector3d gc = (s.c - g.origin()) / vs - Eigen::Vector3d::Constant(0.5);
  const Eigen::Vector3d ext = s.half_extent() / vs;
  const int nx = g.nx(), ny = g.ny(), nz = g.nz();
  const int i0 = std::max(0, int(std::floor(gc.x() - ext.x()))), i1 = std::min(nx - 1, int(std::ceil(gc.x() + ext.x())));
  const int j0 = std::max(0, int(std::floor(gc.y() - ext.y()))), j1 = std::min(ny - 1, int(std::ceil(gc.y() + ext.y())));
  const Eigen::Vector3d dl = s.Rt.col(2) * vs;  // local step per voxel along z
  auto F = [&](int i, int j, int k) { return s.shape->inside_outside(s.to_local(g.centre(i, j, k))); };
  Tally c;
  for (int j = j0; j <= j1; ++j) {
    for (int i = i0; i <= i1; ++i) {
      const Eigen::Vector3d l0 = s.to_local(g.centre(i, j, 0));
      double lo = -0.5, hi = nz - 0.5;
      bool empty = false;
      for (int ax = 0; ax < 3 && !empty; ++ax) {
        if (std::abs(dl[ax]) < 1e-12) {
          empty = std::abs(l0[ax]) > a[ax] * (1 + 1e-9);
          continue;
        }
        double ta = (-a[ax] - l0[ax]) / dl[ax], tb = (a[ax] - l0[ax]) / dl[ax];
        if (ta > tb) std::swap(ta, tb);
        lo = std::max(lo, ta);
        hi = std::min(hi, tb);
        empty = lo > hi;
      }
      if (empty) continue;
      int kmin = std::max(0, int(std::floor(lo)) - 1), kmax = std::min(nz - 1, int(std::ceil(hi)) + 1);
      if (kmin > kmax) continue;
      // Start from the ellipsoidal closest point; fall back to a ternary search on the convex gauge.
      const Eigen::Vector3d w = a.cwiseInverse().cwiseAbs2();
      const double kstar = -(l0.cwiseProduct(dl).dot(w)) / dl.cwiseAbs2().dot(w);
      int k = std::clamp(int(std::lround(std::clamp(kstar, -1e9, 1e9))), kmin, kmax);
      if (F(i, j, k) > 1.0) {
        int l = kmin, h = kmax;
        while (h - l > 2) {
          const int m1 = l + (h - l) / 3, m2 = h - (h - l) / 3;
          const double f1 = F(i, j, m1), f2 = F(i, j, m2);
          if (f1 < f2) h = m2 - 1;
          else if (f1 > f2) l = m1 + 1;
          else { l = m1; h = m2; }
        }
        int best = l;
        double fb = F(i, j, l);
        for (int kk = l + 1; kk <= h; ++kk)
          if (const double fk = F(i, j, kk); fk < fb) { fb = fk; best = kk; }
        if (fb > 1.0) continue;
        k = best;
      }
      int l = kmin, h = k;  // first inside in [kmin, k]
      while (l < h) {
        const int m = l + (h - l) / 2;
        if (F(i, j, m) <= 1.0) h = m; else l = m + 1;
      }
      const int first = l;
      l = k;
      h = kmax;  // last inside in [k, kmax]
      while (l < h) {
        const int m = l + (h - l + 1) / 2;
        if (F(i, j, m) <= 1.0) l = m; else h = m - 1;
      }
      add_span(t, c, std::size_t(j) * std::size_t(nx) + std::size_t(i), first, l);
    }
  }
  commit(t, c);
}

// One body of code, compiled for baseline x86-64 and for x86-64-v3 (popcnt, AVX2), chosen at
// load time; both give the same numbers (no FMA contraction: -ffp-contract=off).
__attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
void rasterize_all(Target& t, std::span<const PosedShape> shapes) {
  for (const PosedShape& s : shapes) {
    if (s.shape->is_ellipsoid()) rasterize_ellipsoid(t, s);
    else rasterize_general(t, s);
  }
}

}  // namespace

SpanRasterizer::SpanRasterizer(const VoxelGrid& like)
    : d_(like.words().size(), 0), line_i0_(std::size_t(like.ny())), line_i1_(std::size_t(like.ny())),
      batch_(std::make_unique<RowBatch>()) {
  row_epoch_.assign(std::size_t(like.nx()) * std::size_t(like.ny()), 0);
}

SpanRasterizer::~SpanRasterizer() = default;
SpanRasterizer::SpanRasterizer(SpanRasterizer&&) noexcept = default;

OverlapCounts SpanRasterizer::count(const VoxelGrid& Z, std::span<const PosedShape> shapes) {
  if (Z.nx() > RowBatch::kSize)
    throw Error(fmt::format("span rasterizer: grids wider than {} voxels are not supported", RowBatch::kSize));
  if (Z.words().size() != d_.size())
    throw Error(fmt::format("span rasterizer: grid of {} words, scratch made for {}", Z.words().size(), d_.size()));

  if (int(line_i0_.size()) < Z.ny()) {
    line_i0_.resize(std::size_t(Z.ny()));
    line_i1_.resize(std::size_t(Z.ny()));
  }
  if (++epoch_ == 0) {  // wrapped: every row's words are stale
    std::fill(row_epoch_.begin(), row_epoch_.end(), 0);
    epoch_ = 1;
  }
  Target t{Z, line_i0_.data(), line_i1_.data(), batch_.get(), Z.words().data(), d_.data(), row_epoch_.data(), epoch_,
           std::size_t(Z.words_per_row()), {}, 0};
  rasterize_all(t, shapes);
  spans_ = t.spans;
  return t.counts;
}

}  // namespace mocap::likelihood

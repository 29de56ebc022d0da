#include "mocap/likelihood/span_rasterizer.h"

#include "mocap/error.h"

#include <fmt/format.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>

namespace mocap::likelihood {

// Rows of one shape gathered for the two passes.
struct RowBatch {
  static constexpr int kSize = 2048;  // at least a grid's nx (checked by the rasterizer)
  int n = 0;
  alignas(64) double dx[kSize], dy[kSize];
  alignas(64) std::int32_t k0[kSize], k1[kSize], flag[kSize];
  std::size_t row[kSize];
  // Super-ellipsoids: each row's q at k = gz, its inner range, and the centres to screen.
  static constexpr int kCandidates = 16384;  // at least a grid's nz (checked by the rasterizer)
  alignas(64) double q0x[kSize], q0y[kSize], q0z[kSize];
  alignas(64) std::int32_t i0[kSize], i1[kSize];
  alignas(64) double cx[kCandidates], cy[kCandidates], cz[kCandidates];
  alignas(64) std::int32_t ck[kCandidates], crow[kCandidates], cflag[kCandidates];
};

// A super-ellipsoid's profile functions at kTable + 1 points (see screen()): they depend on
// the exponents only, so one set serves every link that shares them.
struct SuperTables {
  static constexpr int kTable = 2048;
  double e1, e2;
  std::vector<double> W, H;  // W(a) = (1 - a^s)^(1/s), H(u) = (1 + u^p)^(1/p) at i / kTable
  SuperTables(double e1_, double e2_) : e1(e1_), e2(e2_), W(kTable + 1), H(kTable + 1) {
    const double s = 2.0 / e1, p = 2.0 / e2;
    for (int i = 0; i <= kTable; ++i) {
      const double a = double(i) / kTable;
      W[std::size_t(i)] = i == kTable ? 0.0 : std::pow(1.0 - std::pow(a, s), 1.0 / s);
      H[std::size_t(i)] = std::pow(1.0 + std::pow(a, p), 1.0 / p);
    }
  }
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
  std::vector<std::unique_ptr<SuperTables>>* tables;  // made on first use, kept across calls

  const SuperTables& tables_for(const SuperEllipsoid& e) const {
    for (const auto& tb : *tables)
      if (tb->e1 == e.e1 && tb->e2 == e.e2) return *tb;
    tables->push_back(std::make_unique<SuperTables>(e.e1, e.e2));
    return *tables->back();
  }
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
      const std::uint64_t m =
          wi < w0 || wi > w1 ? 0 : (wi == w0 ? lo_mask : ~std::uint64_t(0)) & (wi == w1 ? hi_mask : ~std::uint64_t(0));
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

// Each line's rows whose centre lies in the footprint of the ellipsoid u^T M u <= 1 (index
// units, centre gc), for all lines j0..j1 at once (vectorised, off the rows' critical path),
// widened by `widen` so that rows exactly on its edge are not lost to rounding, and clamped to
// [lo, hi]. disc(dx, dy) >= 0  <=>  A2 dx^2 + 2 A1 dy dx + A0(dy) <= 0.
[[gnu::always_inline]] inline void line_footprints(Target& t, const Eigen::Matrix3d& M, const Eigen::Vector3d& gc,
                                                   int j0, int j1, double lo, double hi, double widen) {
  const double m00 = M(0, 0), m01 = M(0, 1), m02 = M(0, 2), m11 = M(1, 1), m12 = M(1, 2), m22 = M(2, 2);
  const double A2 = m22 * m00 - m02 * m02, A1 = m22 * m01 - m02 * m12, Ayy = m22 * m11 - m12 * m12;
  const double inv_A2 = 1.0 / A2;
  std::int32_t* __restrict a_out = t.line_i0;
  std::int32_t* __restrict b_out = t.line_i1;
  const int lines = j1 - j0 + 1;
  for (int l = 0; l < lines; ++l) {
    const double dy = (j0 + l) - gc.y();
    const double E = A1 * A1 * dy * dy - A2 * (Ayy * dy * dy - m22);
    const double w = std::sqrt(E > 0.0 ? E : 0.0) * inv_A2;
    const double xc = gc.x() - A1 * dy * inv_A2;
    a_out[l] = std::int32_t(std::max(std::ceil(xc - w - widen), lo));
    b_out[l] = std::int32_t(std::min(std::floor(xc + w + widen), hi));
  }
}

// Gathers the rows of lines j0..j1 (as line_footprints left them) into the batch, calling
// flush() whenever it is full, so the passes run over many rows at a time.
template <class Flush>
[[gnu::always_inline]] inline void gather_rows(Target& t, const Eigen::Vector3d& gc, int j0, int j1, Flush&& flush) {
  RowBatch& b = *t.batch;
  const std::size_t nx = std::size_t(t.Z.nx());
  b.n = 0;
  for (int j = j0; j <= j1; ++j) {
    const int i0 = t.line_i0[j - j0], n = t.line_i1[j - j0] - i0 + 1;
    if (n <= 0) continue;
    if (b.n + n > RowBatch::kSize) flush();
    const double dy = j - gc.y();
    const std::size_t row0 = std::size_t(j) * nx + std::size_t(i0);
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
  const double disc_eps = 1e-12 * m22;
  Tally c;
  line_footprints(t, M, gc, j0, j1, 0.0, double(nx - 1), 1e-7);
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
  gather_rows(t, gc, j0, j1, flush);
  commit(t, c);
}

// Super-ellipsoids (any exponents in (0, 2], not both 1). With q = diag(1/a) Rt (p - c) the
// shape's normalised local coordinates, F(q) = rho_p(|qx|, |qy|)^s + |qz|^s, p = 2/e2, s = 2/e1,
// where rho_p is the p-norm: F^(1/s) is a norm of (rho_p, |qz|), so the solid is convex and
// meets every row in one interval. Each row's interval is bracketed in closed form:
//   outside  = the row's chord of the outer ball |q| <= c_out, cut by the box |q_m| <= 1 (for
//              e2 = 1, by the cylinder rho <= 1 and the slab |qz| <= 1);
//   inside   = the hull of its chords of the inner ball |q| <= c_in and the inner box
//              |q_m| <= b_in (for e2 = 1, the inner cylinder): both lie in the solid, so by
//              convexity does their hull;
// and only the voxel centres between the two are screened, many rows at a time, by screen()'s
// exact table bounds. Centres the bounds cannot settle are decided by the inside-outside
// function itself, so counts equal the reference's exactly.
struct SuperBounds {
  double c_in, c_out, b_in;
};

// Norm comparisons in n = 2 dimensions: ||v||_p <= k_hi ||v||_2 and ||v||_p >= k_lo ||v||_2.
inline double norm_hi(double p) { return p >= 2.0 ? 1.0 : std::pow(2.0, 1.0 / p - 0.5); }
inline double norm_lo(double p) { return p <= 2.0 ? 1.0 : std::pow(2.0, 1.0 / p - 0.5); }

inline SuperBounds super_bounds(const SuperEllipsoid& e) {
  const double p = 2.0 / e.e2, s = 2.0 / e.e1, r = e.e2 / e.e1;
  // F^(1/s) = ||(rho_p(x, y), z)||_s: bound rho_p by ||(x, y)||_2, then the outer s-norm.
  const double hi = std::max(norm_hi(p), 1.0) * norm_hi(s), lo = std::min(norm_lo(p), 1.0) * norm_lo(s);
  // The box corner (b, b, b) is on the surface when (2^r + 1) b^s = 1.
  const double b = std::pow(std::pow(2.0, r) + 1.0, -1.0 / s);
  return {(1.0 / hi) * (1 - 1e-6), (1.0 / lo) * (1 + 1e-6), b * (1 - 1e-6)};
}

// Per-shape constants of the super-ellipsoid pass 1: along a row, q = q0 + t n (t = k - gz).
struct SuperRows {
  double N00, N01, N10, N11, N20, N21;  // q0 = N (dx, dy, 0)
  double n0, n1, n2, inv_n0, inv_n1, inv_n2, inv_nn;
  bool flat0, flat1, flat2;  // n_m == 0: the row's q_m never changes
  double c_in2, c_out2, b_in, gz, top;
  // Round cross-sections (e2 = 1): the cylinders rho <= 1 (outer) and rho <= rho_in, |z| <= rho_in
  // (inner, its rim on the surface) replace the boxes.
  double inv_nxy, rho_in2, rho_in;
  bool axial;
};

// One row's chord of the ball |q| <= c in t: |q0 + t n|^2 = c^2.
[[gnu::always_inline]] inline void ball_chord(const SuperRows& k, double x, double y, double z, double c2, double& lo,
                                              double& hi, bool& hit) {
  const double B = (x * k.n0 + y * k.n1 + z * k.n2) * k.inv_nn;
  const double C = (x * x + y * y + z * z - c2) * k.inv_nn;
  const double disc = B * B - C;
  const double h = std::sqrt(disc > 0.0 ? disc : 0.0);
  lo = -B - h;
  hi = -B + h;
  hit = disc >= 0.0;
}

// One slab |q0_m + t n_m| <= b narrowing [lo, hi].
[[gnu::always_inline]] inline void slab(double q, double n, double inv_n, bool flat, double b, double& lo, double& hi,
                                        bool& ok) {
  const double a = (-b - q) * inv_n, c = (b - q) * inv_n;
  lo = flat ? lo : std::max(lo, n > 0.0 ? a : c);
  hi = flat ? hi : std::min(hi, n > 0.0 ? c : a);
  ok = ok & (!flat | (std::abs(q) <= b));
}

// The row's chord of the box |q_m| <= b.
[[gnu::always_inline]] inline void box_chord(const SuperRows& k, double x, double y, double z, double b, double& lo,
                                             double& hi, bool& hit) {
  lo = -1e300;
  hi = 1e300;
  bool ok = true;
  slab(x, k.n0, k.inv_n0, k.flat0, b, lo, hi, ok);
  slab(y, k.n1, k.inv_n1, k.flat1, b, lo, hi, ok);
  slab(z, k.n2, k.inv_n2, k.flat2, b, lo, hi, ok);
  hit = ok & (lo <= hi);
}

// The row's chord of the round cylinder x^2 + y^2 <= R^2 (|z| unbounded); rows along its axis
// (n_x = n_y = 0) keep the whole row or nothing.
[[gnu::always_inline]] inline void cylinder_chord(const SuperRows& k, double x, double y, double R2, double& lo,
                                                  double& hi, bool& hit) {
  const double B = (x * k.n0 + y * k.n1) * k.inv_nxy, C = (x * x + y * y - R2) * k.inv_nxy;
  const double disc = B * B - C;
  const double h = std::sqrt(disc > 0.0 ? disc : 0.0);
  lo = k.axial ? -1e300 : -B - h;
  hi = k.axial ? 1e300 : -B + h;
  hit = k.axial ? x * x + y * y <= R2 : disc >= 0.0;
}

// Pass 1 of a super-ellipsoid, branch-free so that it vectorises: each row's q0, its outer
// range [k0, k1] of centres (empty: k0 > k1) and its inner range [i0, i1] (empty: i0 > i1).
template <bool Round>
[[gnu::always_inline]] inline void super_rows(const SuperRows k, const int n, const double* __restrict dx_in,
                                              const double* __restrict dy_in, double* __restrict qx,
                                              double* __restrict qy, double* __restrict qz,
                                              std::int32_t* __restrict k0_out, std::int32_t* __restrict k1_out,
                                              std::int32_t* __restrict i0_out, std::int32_t* __restrict i1_out) {
  constexpr double kG = 1e-6;  // voxel units: slack on the closed-form ends
  for (int r = 0; r < n; ++r) {
    const double dx = dx_in[r], dy = dy_in[r];
    const double x = k.N00 * dx + k.N01 * dy, y = k.N10 * dx + k.N11 * dy, z = k.N20 * dx + k.N21 * dy;
    qx[r] = x;
    qy[r] = y;
    qz[r] = z;
    double olo, ohi, blo, bhi, ilo, ihi, jlo, jhi;
    bool ohit, bhit, ihit, jhit;
    ball_chord(k, x, y, z, k.c_out2, olo, ohi, ohit);
    if constexpr (Round) {
      double clo, chi, zlo = -1e300, zhi = 1e300;
      bool chit, zok = true;
      cylinder_chord(k, x, y, 1.0 + 2e-6, clo, chi, chit);
      slab(z, k.n2, k.inv_n2, k.flat2, 1.0 + 1e-6, zlo, zhi, zok);
      blo = std::max(clo, zlo);
      bhi = std::min(chi, zhi);
      bhit = chit & zok & (blo <= bhi);
    } else {
      box_chord(k, x, y, z, 1.0 + 1e-6, blo, bhi, bhit);
    }
    ball_chord(k, x, y, z, k.c_in2, ilo, ihi, ihit);
    if constexpr (Round) {
      double clo, chi, zlo = -1e300, zhi = 1e300;
      bool chit, zok = true;
      cylinder_chord(k, x, y, k.rho_in2, clo, chi, chit);
      slab(z, k.n2, k.inv_n2, k.flat2, k.rho_in, zlo, zhi, zok);
      jlo = std::max(clo, zlo);
      jhi = std::min(chi, zhi);
      jhit = chit & zok & (jlo <= jhi);
    } else {
      box_chord(k, x, y, z, k.b_in, jlo, jhi, jhit);
    }
    // Outer: the intersection, as centre indices k = t + gz.
    const double k0o = std::max(std::ceil(std::max(olo, blo) + k.gz - kG), 0.0);
    const double k1o = std::min(std::floor(std::min(ohi, bhi) + k.gz + kG), k.top);
    const bool out_hit = ohit & bhit & (k0o <= k1o);
    // Inner: the hull of the chords that exist.
    const double lo_i = ((ihit && jhit) ? std::min(ilo, jlo) : (ihit ? ilo : jlo)) + k.gz;
    const double hi_i = ((ihit && jhit) ? std::max(ihi, jhi) : (ihit ? ihi : jhi)) + k.gz;
    const double k0i = std::max(std::ceil(lo_i + kG), k0o), k1i = std::min(std::floor(hi_i - kG), k1o);
    const bool in_hit = out_hit & (ihit | jhit) & (k0i <= k1i);
    k0_out[r] = out_hit ? std::int32_t(k0o) : 0;
    k1_out[r] = out_hit ? std::int32_t(k1o) : -1;
    i0_out[r] = in_hit ? std::int32_t(k0i) : 1;
    i1_out[r] = in_hit ? std::int32_t(k1i) : 0;
  }
}

// Screens n centres given by their normalised local coordinates: flag 1 inside, 0 outside, 2
// too close to the boundary to tell (decided by the inside-outside function). With
// rho = ||(x, y)||_p and w = |z|, F = rho^s + w^s <= 1  <=>  max(rho, w) <= W(min(rho, w)),
// W(a) = (1 - a^s)^(1/s), decreasing; rho = M h(m / M) with M, m the larger and smaller of
// |x|, |y| and h(u) = (1 + u^p)^(1/p), increasing. Both are tabulated at kTable + 1 points, so
// each cell of a table bounds the function above and below (monotonicity), and a centre is
// decided only when both bounds agree, with a relative margin far above rounding.
template <bool P2>
[[gnu::always_inline]] inline void screen(int n, const double* __restrict cx, const double* __restrict cy,
                                          const double* __restrict cz, const double* __restrict W,
                                          const double* __restrict H, std::int32_t* __restrict flag) {
  constexpr double T = double(SuperTables::kTable);
  for (int i = 0; i < n; ++i) {
    const double x = std::abs(cx[i]), y = std::abs(cy[i]), w = std::abs(cz[i]);
    double rl, rh;
    if constexpr (P2) {
      rl = std::sqrt(x * x + y * y) * (1 - 1e-13);
      rh = std::sqrt(x * x + y * y) * (1 + 1e-13);
    } else {
      const double M = std::max(x, y), m = std::min(x, y);
      const double u = M > 0.0 ? m / M : 0.0;
      const int iu = std::min(int(u * T), SuperTables::kTable - 1);
      rl = M * H[iu] * (1 - 1e-13);
      rh = M * H[iu + 1] * (1 + 1e-13);
    }
    // Inside for sure if even rho_hi is inside: b < W(a) with W(a) >= W[ia + 1].
    const double ah = std::min(rh, w), bh = std::max(rh, w);
    const int ih = std::min(int(ah * T), SuperTables::kTable - 1);
    const bool in = (ah < 1.0) & (bh < W[ih + 1] * (1 - 1e-12));
    // Outside for sure if even rho_lo is outside: b > W(a) with W(a) <= W[ia].
    const double al = std::min(rl, w), bl = std::max(rl, w);
    const int il = std::min(int(std::min(al, 1.0) * T), SuperTables::kTable);
    const bool out = (al >= 1.0) | (bl > W[il] * (1 + 1e-12));
    flag[i] = in ? 1 : (out ? 0 : 2);
  }
}

[[gnu::always_inline]] inline void rasterize_super(Target& t, const PosedShape& s) {
  const VoxelGrid& g = t.Z;
  const SuperEllipsoid& e = *s.shape;
  const SuperBounds sb = super_bounds(e);
  const double vs = g.voxel_size();
  // q = N (idx - gc), N = diag(vs / a) Rt; along a row, q = q0(i, j) + (k - gz) N.col(2), where
  // q0 is q at k = gz.
  const Eigen::Matrix3d N = (vs * e.semi_axes.cwiseInverse()).asDiagonal() * s.Rt;
  const Eigen::Vector3d gc = (s.c - g.origin()) / vs - Eigen::Vector3d::Constant(0.5);
  const Eigen::Vector3d ext = s.half_extent() / vs;  // the local box's world AABB, index units
  const int nx = g.nx(), ny = g.ny(), nz = g.nz();
  const int ib0 = std::max(0, int(std::floor(gc.x() - ext.x())) - 1);
  const int ib1 = std::min(nx - 1, int(std::ceil(gc.x() + ext.x())) + 1);
  const int j0 = std::max(0, int(std::floor(gc.y() - ext.y())) - 1);
  const int j1 = std::min(ny - 1, int(std::ceil(gc.y() + ext.y())) + 1);
  if (ib0 > ib1 || j0 > j1) return;
  const double n2[3] = {N(0, 2), N(1, 2), N(2, 2)};
  const double gz = gc.z();
  const bool p_is_2 = e.e2 == 1.0;
  const SuperTables& tab = t.tables_for(e);
  // The inner cylinder's rim (rho, |z|) = (r, r) lies on the surface where 2 r^s = 1.
  const double rho_in = std::pow(0.5, e.e1 / 2.0) * (1 - 1e-6);
  const SuperRows rows{N(0, 0),
                       N(0, 1),
                       N(1, 0),
                       N(1, 1),
                       N(2, 0),
                       N(2, 1),
                       n2[0],
                       n2[1],
                       n2[2],
                       n2[0] != 0.0 ? 1.0 / n2[0] : 0.0,
                       n2[1] != 0.0 ? 1.0 / n2[1] : 0.0,
                       n2[2] != 0.0 ? 1.0 / n2[2] : 0.0,
                       1.0 / (n2[0] * n2[0] + n2[1] * n2[1] + n2[2] * n2[2]),
                       n2[0] == 0.0,
                       n2[1] == 0.0,
                       n2[2] == 0.0,
                       sb.c_in * sb.c_in,
                       sb.c_out * sb.c_out,
                       sb.b_in,
                       gz,
                       double(nz - 1),
                       n2[0] * n2[0] + n2[1] * n2[1] > 0.0 ? 1.0 / (n2[0] * n2[0] + n2[1] * n2[1]) : 0.0,
                       rho_in * rho_in,
                       rho_in,
                       !(n2[0] * n2[0] + n2[1] * n2[1] > 0.0)};
  Tally c;
  RowBatch& b = *t.batch;
  auto flush = [&]() __attribute__((always_inline)) {
    const int n = b.n;
    if (p_is_2) super_rows<true>(rows, n, b.dx, b.dy, b.q0x, b.q0y, b.q0z, b.k0, b.k1, b.i0, b.i1);
    else super_rows<false>(rows, n, b.dx, b.dy, b.q0x, b.q0y, b.q0z, b.k0, b.k1, b.i0, b.i1);
    // Pass 2: the centres between the brackets, gathered; pass 3 screens them (vectorised);
    // pass 4 turns each row's screened centres and inner range into its span.
    int first_row = 0;
    int nc = 0;
    auto resolve = [&](int row_end) __attribute__((always_inline)) {
      {
        if (p_is_2) screen<true>(nc, b.cx, b.cy, b.cz, tab.W.data(), tab.H.data(), b.cflag);
        else screen<false>(nc, b.cx, b.cy, b.cz, tab.W.data(), tab.H.data(), b.cflag);
      }
      int ci = 0;
      for (int rr = first_row; rr < row_end; ++rr) {
        int lo = b.i0[rr], hi = b.i1[rr];
        if (lo > hi) {
          lo = std::numeric_limits<int>::max();
          hi = std::numeric_limits<int>::min();
        }
        const std::size_t row_index = b.row[rr];
        for (; ci < nc && b.crow[ci] == rr; ++ci) {
          const int k = b.ck[ci];
          bool in = b.cflag[ci] == 1;
          if (b.cflag[ci] == 2) {
            const int i = int(row_index % std::size_t(nx)), j = int(row_index / std::size_t(nx));
            in = inside(t, s, i, j, k);
          }
          if (in) {
            lo = std::min(lo, k);
            hi = std::max(hi, k);
          }
        }
        if (lo <= hi) add_span(t, c, row_index, lo, hi);
      }
      first_row = row_end;
      nc = 0;
    };
    for (int rr = 0; rr < n; ++rr) {
      const int k0 = b.k0[rr], k1 = b.k1[rr];
      if (k0 > k1) continue;
      const int i0 = b.i0[rr], i1 = b.i1[rr];
      const int need = i0 <= i1 ? (i0 - k0) + (k1 - i1) : (k1 - k0 + 1);
      if (nc + need > RowBatch::kCandidates) resolve(rr);
      const double q0x = b.q0x[rr], q0y = b.q0y[rr], q0z = b.q0z[rr];
      auto push = [&](int k) {
        const double tt = double(k) - gz;
        b.cx[nc] = q0x + tt * n2[0];
        b.cy[nc] = q0y + tt * n2[1];
        b.cz[nc] = q0z + tt * n2[2];
        b.ck[nc] = k;
        b.crow[nc] = rr;
        ++nc;
      };
      if (i0 <= i1) {
        for (int k = k0; k < i0; ++k) push(k);
        for (int k = i1 + 1; k <= k1; ++k) push(k);
      } else {
        for (int k = k0; k <= k1; ++k) push(k);
      }
    }
    resolve(n);
    b.n = 0;
  };
  // Rows of the footprint of the outer ball (closed form per line, as for an ellipsoid: the
  // ball is the ellipsoid u^T M u <= 1 with M = N^T N / c_out^2 in index units), cut to the
  // box's AABB.
  line_footprints(t, N.transpose() * N / (sb.c_out * sb.c_out), gc, j0, j1, double(ib0), double(ib1), 1e-6);
  gather_rows(t, gc, j0, j1, flush);
  commit(t, c);
}

// One body of code, compiled for baseline x86-64 and for x86-64-v3 (popcnt, AVX2), chosen at
// load time; both give the same numbers (no FMA contraction: -ffp-contract=off).
__attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default"))) void rasterize_all(
    Target& t, std::span<const PosedShape> shapes) {
  for (const PosedShape& s : shapes) {
    if (s.shape->is_ellipsoid()) rasterize_ellipsoid(t, s);
    else rasterize_super(t, s);
  }
}

}  // namespace

SpanRasterizer::SpanRasterizer(const VoxelGrid& like)
    : d_(like.words().size(), 0),
      line_i0_(std::size_t(like.ny())),
      line_i1_(std::size_t(like.ny())),
      batch_(std::make_unique<RowBatch>()) {
  row_epoch_.assign(std::size_t(like.nx()) * std::size_t(like.ny()), 0);
}

SpanRasterizer::~SpanRasterizer() = default;
SpanRasterizer::SpanRasterizer(SpanRasterizer&&) noexcept = default;

OverlapCounts SpanRasterizer::count(const VoxelGrid& Z, std::span<const PosedShape> shapes) {
  if (Z.nx() > RowBatch::kSize)
    throw Error(fmt::format("span rasterizer: grids wider than {} voxels are not supported", RowBatch::kSize));
  if (Z.nz() > RowBatch::kCandidates)
    throw Error(fmt::format("span rasterizer: grids taller than {} voxels are not supported", RowBatch::kCandidates));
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
  Target t{Z,
           line_i0_.data(),
           line_i1_.data(),
           batch_.get(),
           Z.words().data(),
           d_.data(),
           row_epoch_.data(),
           epoch_,
           std::size_t(Z.words_per_row()),
           {},
           0,
           &tables_};
  rasterize_all(t, shapes);
  spans_ = t.spans;
  return t.counts;
}

}  // namespace mocap::likelihood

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
  static constexpr int kLanes = 8;    // a batch is padded to a multiple of this (see pad())
  static constexpr int kCap = kSize + kLanes;
  int n = 0;
  alignas(64) double dx[kCap], dy[kCap];
  alignas(64) std::int32_t k0[kCap], k1[kCap], flag[kCap];
  std::size_t row[kCap];
  // Super-ellipsoids: each row's q at k = gz, its inner range, probe centre, and whether it is
  // left to a scan.
  alignas(64) double q0x[kCap], q0y[kCap], q0z[kCap];
  alignas(64) std::int32_t i0[kCap], i1[kCap], mid[kCap], scan[kCap];
  // Super-ellipsoids: each row's outer and inner chord (t units) while the brackets are built.
  alignas(64) double olo[kCap], ohi[kCap], ilo[kCap], ihi[kCap];
  // Super-ellipsoids: the row ends not settled by the brackets, two per row at most: the end's
  // id (2 r for a row's low end, 2 r + 1 for its high end), its centre known inside and its
  // centre known outside, and the screen of the last probe.
  alignas(64) std::int32_t end_id[2 * kCap], end_in[2 * kCap], end_out[2 * kCap], end_probe[2 * kCap],
      end_screen[2 * kCap];

  // A count rounded up to whole vectors of kLanes.
  static constexpr int whole(int count) { return (count + kLanes - 1) / kLanes * kLanes; }

  // The row count rounded up to whole vectors with rows that meet nothing (so far from the
  // shape that its every chord is empty), so that the passes' loops run in full vectors only,
  // without their narrower and scalar tails: a part at 4 cm has 20-odd rows.
  int pad() {
    const int m = whole(n);
    for (int r = n; r < m; ++r) {
      dx[r] = 1e9;
      dy[r] = 1e9;
      row[r] = 0;
    }
    return m;
  }
};

// The balls |q| <= c_in inside and |q| <= c_out outside a super-ellipsoid (see rasterize_super_as).
struct SuperBounds {
  double c_in, c_out;
};

// From the norm comparisons of SuperEllipsoid: the inscribed ball 1 / norm_bound() and the
// circumscribed ball radius_bound(), each with a margin far above rounding.
inline SuperBounds super_bounds(double e1, double e2) {
  SuperEllipsoid shape;
  shape.e1 = e1;
  shape.e2 = e2;
  return {(1.0 / shape.norm_bound()) * (1 - 1e-6), shape.radius_bound() * (1 + 1e-6)};
}

constexpr int kLevels = 5;       // heights of the inner boxes of a super-ellipsoid (not round)
constexpr int kRoundLevels = 5;  // heights of the inner cylinders (round cross-sections)
constexpr int kBoxes = 3;        // inner boxes per height (cross-sections that are not round)
constexpr int kFacets = 10;      // outer slabs |u . q| <= h(u) beyond the box (not round)

// For round cross-sections whose s = 2/e1 is an integer S in [3, 8] (SuperTables::direct),
// v^(S/2) for v >= 0 as v^m (m = S/2 in 1..4) times sqrt(v) for odd S, without branches: each
// of the factors after the first is v or 1, as k v + (1 - k) with k = 1 or 0 (exact, v finite),
// the same for every row.
struct HalfPower {
  double m2 = 0, m3 = 0, m4 = 0, odd = 0;  // 1 where m >= 2, 3, 4 and where S is odd
};

// What depends on a super-ellipsoid's exponents only, made once per exponent pair and thread
// and shared by every link that has them: its profile functions at kTable + 1 points (see
// screen()), its inner shapes and its outer slabs (see rasterize_super_as()), and whether it is
// screened with F itself (direct).
struct SuperTables {
  static constexpr int kTable = 2048;
  double e1, e2;
  std::vector<double> W, H, V;  // W(a) = (1 - a^s)^(1/s), H(u) = (1 + u^p)^(1/p), V(a^2) = W(a)^2 at i / kTable
  SuperTables(double e1_, double e2_) : e1(e1_), e2(e2_), W(kTable + 1), H(kTable + 1), V(kTable + 1) {
    const double s = 2.0 / e1, p = 2.0 / e2;
    for (int i = 0; i <= kTable; ++i) {
      const double a = double(i) / kTable;
      W[std::size_t(i)] = i == kTable ? 0.0 : std::pow(1.0 - std::pow(a, s), 1.0 / s);
      H[std::size_t(i)] = std::pow(1.0 + std::pow(a, p), 1.0 / p);
      V[std::size_t(i)] = i == kTable ? 0.0 : std::pow(1.0 - std::pow(std::sqrt(a), s), 2.0 / s);
    }
    // The solid is the unit ball of the norm ||(rho_p(x, y), |z|)||_s, so its support function
    // is the dual norm h(u) = ||(||(ux, uy)||_p*, |uz|)||_s*, 1/p + 1/p* = 1: |u . q| <= h(u)
    // inside. Directions: the xy diagonals and eight at 45 degrees to the xy plane (the rims).
    auto dual = [](double a, double b, double expo) {  // ||(a, b)||_expo* for a, b >= 0
      if (expo <= 1.0) return std::max(a, b);
      const double d = expo / (expo - 1.0);
      return std::pow(std::pow(a, d) + std::pow(b, d), 1.0 / d);
    };
    const double c = std::sqrt(0.5);
    const double dirs[kFacets][3] = {{c, c, 0},  {c, -c, 0},    {c, 0, c},      {c, 0, -c},     {0, c, c},
                                     {0, c, -c}, {0.5, 0.5, c}, {0.5, -0.5, c}, {0.5, 0.5, -c}, {0.5, -0.5, -c}};
    for (int f = 0; f < kFacets; ++f) {
      ux[f] = dirs[f][0];
      uy[f] = dirs[f][1];
      uz[f] = dirs[f][2];
      uh[f] = dual(dual(std::abs(ux[f]), std::abs(uy[f]), p), std::abs(uz[f]), s) * (1 + 1e-6);
    }
    // Inner shapes at heights w, each touching the surface. Not round: at five heights (where
    // the cross-section's p-radius R equals the height, the rim; half of it; halfway to the
    // tip; two near the tip, for rows along the axis, which leave by the end caps), the boxes
    // with their corner on the p-circle of radius R: the square and two oblongs. Round: the
    // cylinders rho <= R at five heights, from 0.6 of the rim's height to near the tip (nine,
    // five of them where the side wall turns into the end cap, left fewer ends open, but pass
    // 3a settles most open ends for less than the four heights cost; docs/likelihood.md).
    bounds = super_bounds(e1, e2);
    // Round with an integer s in [3, 8] (e1 = 2/3, 1/2, 2/5, the bodytrack body's, 1/3, 2/7,
    // 1/4): screened with F itself, not the tables (screen<true, true>).
    const double si = std::round(s);
    direct = e2 == 1.0 && std::abs(s - si) <= 1e-13 * si && si >= 3 && si <= 8;
    if (direct) {
      const int S = int(si);
      hp.m2 = S / 2 >= 2 ? 1 : 0;
      hp.m3 = S / 2 >= 3 ? 1 : 0;
      hp.m4 = S / 2 >= 4 ? 1 : 0;
      hp.odd = S % 2 == 1 ? 1 : 0;
    }
    const double rim = std::pow(0.5, 1.0 / s);
    const double ws[kLevels] = {0.5 * rim, rim, 0.5 * (1.0 + rim), 0.99, 0.999};
    for (int l = 0; l < kLevels; ++l) {
      const double R = std::pow(1.0 - std::pow(ws[l], s), 1.0 / s);
      w[l] = ws[l] * (1 - 1e-6);
      const double sq = R * std::pow(0.5, 1.0 / p), a = 0.97 * R, b = R * std::pow(1.0 - std::pow(0.97, p), 1.0 / p);
      const double bxs[kBoxes] = {sq, a, b}, bys[kBoxes] = {sq, b, a};
      for (int i = 0; i < kBoxes; ++i) {
        bx[l][i] = bxs[i] * (1 - 1e-6);
        by[l][i] = bys[i] * (1 - 1e-6);
      }
    }
    const double rws[kRoundLevels] = {0.6 * rim, 0.85 * rim, rim, 0.5 * (1.0 + rim), 0.99};
    for (int l = 0; l < kRoundLevels; ++l) {
      const double R = std::pow(1.0 - std::pow(rws[l], s), 1.0 / s);
      rw[l] = rws[l] * (1 - 1e-6);
      r2[l] = R * R * (1 - 2e-6);
    }
  }
  SuperBounds bounds;   // the inner and outer balls
  bool direct = false;  // screened with F itself: round, s an integer in [3, 8]
  HalfPower hp;         // its powers, when direct
  double ux[kFacets], uy[kFacets], uz[kFacets], uh[kFacets];
  double w[kLevels], bx[kLevels][kBoxes], by[kLevels][kBoxes];
  double rw[kRoundLevels], r2[kRoundLevels];
};

namespace {

constexpr double kGuard = 1e-6;  // voxel units: closer than this to a boundary, ask the predicate

struct Target {
  const VoxelGrid& Z;
  std::int32_t* line_i0;  // per-line scratch, RowBatch::whole(ny) entries each (loops run in whole vectors)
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

// The same for centre k of z-row `row` (its index: iy * nx + ix).
[[gnu::always_inline]] inline bool inside_row(const Target& t, const PosedShape& s, std::size_t row, int k) {
  const std::size_t nx = std::size_t(t.Z.nx());
  return inside(t, s, int(row % nx), int(row / nx), k);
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
  const int lines = RowBatch::whole(j1 - j0 + 1);
  for (int l = 0; l < lines; ++l) {
    const double dy = (j0 + l) - gc.y();
    const double E = A1 * A1 * dy * dy - A2 * (Ayy * dy * dy - m22);
    const double w = std::sqrt(E > 0.0 ? E : 0.0) * inv_A2;
    const double xc = gc.x() - A1 * dy * inv_A2;
    a_out[l] = std::int32_t(std::clamp(std::ceil(xc - w - widen), lo, hi + 1));  // an empty line stays empty
    b_out[l] = std::int32_t(std::clamp(std::floor(xc + w + widen), lo - 1, hi));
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
    // In whole vectors (a line has a few rows at 4 cm): the rows past n are overwritten by the
    // next line's or by pad(), and fit in the batch (b.n + n <= kSize, kCap = kSize + kLanes).
    for (int c = 0; c < n; c += RowBatch::kLanes)
      for (int l = 0; l < RowBatch::kLanes; ++l) {
        const int r = c + l;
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
    k0_out[r] = std::int32_t(std::clamp(k0, -2.0, top + 1));  // both sides: a padding row's are huge
    k1_out[r] = std::int32_t(std::clamp(k1, -2.0, top + 1));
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
    const int n = b.pad();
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
//   outside  = the row's chord of the outer ball |q| <= c_out, cut by the box |q_m| <= 1 and
//              ten slabs |u . q| <= h(u), h the solid's support function (for e2 = 1, by the
//              cylinder rho <= 1 and the slab |qz| <= 1);
//   inside   = the hull of its chords of shapes that lie in the solid: the inner ball
//              |q| <= c_in and, at five heights w, the boxes (e2 = 1: the cylinder) of that
//              height whose corners (rim) lie on the surface; by convexity the hull lies in
//              the solid too.
// Every end the brackets leave open (a centre known inside, one known outside, centres between)
// goes into one list per batch of rows, narrowed a probe per round for the whole list at once
// (vectorised): first the centre next to the inside one, where most ends are, then by halves
// (a row's inside centres are one interval). screen() settles a centre from exact table bounds,
// and the rare centre it cannot settle is decided by the inside-outside function itself, so
// counts equal the reference's exactly. A row with no inner chord first probes its centre
// nearest the shape's, else scans its outer range.
constexpr double kBig = 1e300;  // an empty chord is [kBig, -kBig]; a slab along a flat axis, 1/n = kBig

// Per-shape constants: along a row, q = q0 + t n (t = k - gz), q0 = N (dx, dy, 0). Plain
// doubles only, so that the row passes stay free of branches.
struct SuperRows {
  double N00, N01, N10, N11, N20, N21;
  double n0, n1, n2;
  double inv_n0, inv_n1, inv_n2;  // 1 / n_m, or kBig where n_m = 0 (the row's q_m never changes)
  double inv_nn;                  // 1 / |n|^2
  double inv_nxy;                 // 1 / (n0^2 + n1^2), or kBig for rows along the local z axis
  double c_in2, c_out2, gz, top;
  // Inner shapes, each with a corner or rim on the surface: round, the cylinders rho^2 <= r2[l],
  // |qz| <= rw[l] at kRoundLevels heights; otherwise the boxes |qx| <= bx[l][i],
  // |qy| <= by[l][i], |qz| <= w[l] at kLevels heights.
  double w[kLevels], bx[kLevels][kBoxes], by[kLevels][kBoxes];
  double rw[kRoundLevels], r2[kRoundLevels];
  // Outer slabs: directions u, the support function h(u) of the solid, 1 / (u . n) (or kBig).
  double ux[kFacets], uy[kFacets], uz[kFacets], uh[kFacets], inv_un[kFacets];
};

// One row's chord of the ball |q| <= c: |q0 + t n|^2 = c^2.
[[gnu::always_inline]] inline void ball_chord(const SuperRows& k, double x, double y, double z, double c2, double& lo,
                                              double& hi) {
  const double B = (x * k.n0 + y * k.n1 + z * k.n2) * k.inv_nn;
  const double C = (x * x + y * y + z * z - c2) * k.inv_nn;
  const double disc = B * B - C;
  const double h = std::sqrt(disc > 0.0 ? disc : 0.0);
  lo = disc >= 0.0 ? -B - h : kBig;
  hi = disc >= 0.0 ? -B + h : -kBig;
}

// The slab |q_m + t n_m| <= b, intersected into [lo, hi]. Where n_m = 0, 1/n_m = kBig makes it
// all of the row (|q_m| < b) or none of it.
[[gnu::always_inline]] inline void slab(double q, double inv_n, double b, double& lo, double& hi) {
  const double a = (-b - q) * inv_n, c = (b - q) * inv_n;
  lo = std::max(lo, std::min(a, c));
  hi = std::min(hi, std::max(a, c));
}

// The row's chord of the round cylinder x^2 + y^2 <= R^2 (|z| unbounded). For rows along the
// axis, 1/(n0^2 + n1^2) = kBig gives the whole row or nothing.
[[gnu::always_inline]] inline void cylinder_chord(const SuperRows& k, double x, double y, double R2, double& lo,
                                                  double& hi) {
  const double B = (x * k.n0 + y * k.n1) * k.inv_nxy, C = (x * x + y * y - R2) * k.inv_nxy;
  const double disc = B * B - C;
  const double h = std::sqrt(disc > 0.0 ? disc : 0.0);
  lo = disc >= 0.0 ? -B - h : kBig;
  hi = disc >= 0.0 ? -B + h : -kBig;
}

// A centre index from a real one, clamped to [lo, hi] first so that kBig never reaches the
// integer conversion.
[[gnu::always_inline]] inline std::int32_t clamp_index(double v, double lo, double hi) {
  return std::int32_t(std::min(std::max(v, lo), hi));
}

// Cuts each line's rows, as line_footprints left them, to the shadow along z of the solid's
// outer shape, so that rows the shape cannot reach are not bracketed at all. Ninv's columns
// are the local axes in index units. Round cross-sections (e2 = 1): the cylinder rho <= 1,
// |qz| <= 1, whose shadow is the ellipse E of its end disc swept along the projected axis a,
// E + [-a, a]; its boundary is the two end copies E +- a and the two segments between their
// tangent points +-p, so a line's chord is the least and greatest of its crossings with these
// four pieces (every crossing is a point of the shadow). Other cross-sections: the box
// |q_m| <= 1, whose shadow is the hull of its projected corners, bounded by projected edges:
// the least and greatest crossing of the twelve edges. Everything is widened a little
// (factor 1 + 1e-5, 1e-6 voxel), which an outer bound can afford.
template <bool Round>
[[gnu::always_inline]] inline void shadow_footprints(Target& t, const Eigen::Matrix3d& Ninv, const Eigen::Vector3d& gc,
                                                     int j0, int j1) {
  constexpr double g = 1 + 1e-5, widen = 1e-6;
  std::int32_t* __restrict a_out = t.line_i0;
  std::int32_t* __restrict b_out = t.line_i1;
  const int lines = RowBatch::whole(j1 - j0 + 1);
  const double top = double(t.Z.nx());
  auto cut = [&](int l, double xlo, double xhi) __attribute__((always_inline)) {
    const double lo = std::min(std::max(std::ceil(xlo + gc.x() - widen), -1.0), top);
    const double hi = std::min(std::max(std::floor(xhi + gc.x() + widen), -1.0), top);
    a_out[l] = std::max(a_out[l], std::int32_t(lo));
    b_out[l] = std::min(b_out[l], std::int32_t(hi));
  };
  if constexpr (Round) {
    // E = {v : v^T S^-1 v <= 1}, S = L L^T, L = the disc's axes (x, y parts). S + eps I
    // contains it and is never singular (a disc seen edge-on); an axis too short to take a
    // tangent of is folded into the ellipse instead: E + [-a, a] lies in E + disc(|a|), whose
    // support sqrt(u^T S u) + |a| is at most that of S + (2 |a| sqrt(tr S) + |a|^2) I.
    const double Px = Ninv(0, 0) * g, Py = Ninv(1, 0) * g, Qx = Ninv(0, 1) * g, Qy = Ninv(1, 1) * g;
    double ax = Ninv(0, 2) * g, ay = Ninv(1, 2) * g;
    double s00 = Px * Px + Qx * Qx, s01 = Px * Py + Qx * Qy, s11 = Py * Py + Qy * Qy;
    const double a2 = ax * ax + ay * ay;
    const bool sweep = a2 >= 1e-8;
    double eps = 1e-4;
    if (!sweep) {
      const double d = std::sqrt(a2);
      eps += 2 * d * std::sqrt(s00 + s11) + d * d;
      ax = ay = 0.0;
    }
    s00 += eps;
    s11 += eps;
    const double det = s00 * s11 - s01 * s01, inv_s11 = 1.0 / s11;
    // Tangent points of E for the direction a: the support point S n / sqrt(n^T S n), n ⊥ a.
    double px = 0.0, py = 0.0;
    if (sweep) {
      const double nx = -ay, ny = ax;
      const double sx = s00 * nx + s01 * ny, sy = s01 * nx + s11 * ny;
      const double inv = 1.0 / std::sqrt(nx * sx + ny * sy);
      px = sx * inv;
      py = sy * inv;
    }
    const double inv_ay = ay != 0.0 ? 1.0 / ay : kBig;
    for (int l = 0; l < lines; ++l) {
      const double dy = (j0 + l) - gc.y();
      double xlo = kBig, xhi = -kBig;
      for (const double sg : {-1.0, 1.0}) {
        const double y = dy - sg * ay, e = det * (s11 - y * y);
        const double h = std::sqrt(e > 0.0 ? e : 0.0) * inv_s11, c = s01 * y * inv_s11 + sg * ax;
        xlo = e >= 0.0 ? std::min(xlo, c - h) : xlo;
        xhi = e >= 0.0 ? std::max(xhi, c + h) : xhi;
        const double tau = (dy - sg * py) * inv_ay, x = sg * px + tau * ax;
        const bool on = sweep & (std::abs(tau) <= 1.0);
        xlo = on ? std::min(xlo, x) : xlo;
        xhi = on ? std::max(xhi, x) : xhi;
      }
      cut(l, xlo, xhi);
    }
  } else {
    // The twelve edges m + tau v, |tau| <= 1: v one axis, m = +-(one other) +-(the third).
    double mx[12], my[12], vx[12], inv_vy[12];
    int e = 0;
    for (int a = 0; a < 3; ++a) {
      const int b = (a + 1) % 3, c = (a + 2) % 3;
      for (const double sb : {-1.0, 1.0})
        for (const double sc : {-1.0, 1.0}) {
          mx[e] = (sb * Ninv(0, b) + sc * Ninv(0, c)) * g;
          my[e] = (sb * Ninv(1, b) + sc * Ninv(1, c)) * g;
          vx[e] = Ninv(0, a) * g;
          inv_vy[e] = Ninv(1, a) != 0.0 ? 1.0 / (Ninv(1, a) * g) : kBig;
          ++e;
        }
    }
    for (int l = 0; l < lines; ++l) {
      const double dy = (j0 + l) - gc.y();
      double xlo = kBig, xhi = -kBig;
#pragma GCC unroll 12
      for (int k = 0; k < 12; ++k) {
        const double tau = (dy - my[k]) * inv_vy[k], x = mx[k] + tau * vx[k];
        const bool on = std::abs(tau) <= 1.0;
        xlo = on ? std::min(xlo, x) : xlo;
        xhi = on ? std::max(xhi, x) : xhi;
      }
      cut(l, xlo, xhi);
    }
  }
}

// Pass 1, as loops over the rows, each branch-free so that it vectorises: one for the base
// chords, one per outer slab, one per height of inner shapes, one for the ranges. One loop that
// did all of it per row (its chords kept in registers) was 15 to 20% slower at 4 cm, where a
// batch holds a part's 20-odd rows, and no faster at 2 cm (docs/likelihood.md, session 17).
// 1a: each row's q0, its chord of the outer ball cut by the cylinder or box and the slab
// |qz| <= 1, and its chord of the inner ball.
template <bool Round>
[[gnu::always_inline]] inline void super_rows_base(const SuperRows& k, const int n, const double* __restrict dx_in,
                                                   const double* __restrict dy_in, double* __restrict qx,
                                                   double* __restrict qy, double* __restrict qz,
                                                   double* __restrict olo_out, double* __restrict ohi_out,
                                                   double* __restrict ilo_out, double* __restrict ihi_out) {
  for (int r = 0; r < n; ++r) {
    const double dx = dx_in[r], dy = dy_in[r];
    const double x = k.N00 * dx + k.N01 * dy, y = k.N10 * dx + k.N11 * dy, z = k.N20 * dx + k.N21 * dy;
    qx[r] = x;
    qy[r] = y;
    qz[r] = z;
    double olo, ohi;
    ball_chord(k, x, y, z, k.c_out2, olo, ohi);
    if constexpr (Round) {
      double clo, chi;
      cylinder_chord(k, x, y, 1.0 + 2e-6, clo, chi);
      olo = std::max(olo, clo);
      ohi = std::min(ohi, chi);
    } else {
      slab(x, k.inv_n0, 1.0 + 1e-6, olo, ohi);
      slab(y, k.inv_n1, 1.0 + 1e-6, olo, ohi);
    }
    slab(z, k.inv_n2, 1.0 + 1e-6, olo, ohi);
    olo_out[r] = olo;
    ohi_out[r] = ohi;
    double ilo, ihi;
    ball_chord(k, x, y, z, k.c_in2, ilo, ihi);
    ilo_out[r] = ilo;
    ihi_out[r] = ihi;
  }
}

// 1b (cross-sections that are not round): outer slab f, |u . q| <= h(u), cut into the outer chords.
[[gnu::always_inline]] inline void super_rows_facet(const SuperRows& k, const int f, const int n,
                                                    const double* __restrict qx, const double* __restrict qy,
                                                    const double* __restrict qz, double* __restrict olo,
                                                    double* __restrict ohi) {
  const double ux = k.ux[f], uy = k.uy[f], uz = k.uz[f], inv = k.inv_un[f], h = k.uh[f];
  for (int r = 0; r < n; ++r) {
    double lo = olo[r], hi = ohi[r];
    slab(ux * qx[r] + uy * qy[r] + uz * qz[r], inv, h, lo, hi);
    olo[r] = lo;
    ohi[r] = hi;
  }
}

// 1c: the inner shapes of height level l, whose chords join the inner chord's hull: round, the
// cylinder rho^2 <= r2[l], |qz| <= rw[l]; otherwise the three boxes of height w[l].
template <bool Round>
[[gnu::always_inline]] inline void super_rows_inner(const SuperRows& k, const int l, const int n,
                                                    const double* __restrict qx, const double* __restrict qy,
                                                    const double* __restrict qz, double* __restrict ilo_io,
                                                    double* __restrict ihi_io) {
  if constexpr (Round) {
    const double rw = k.rw[l], r2 = k.r2[l];
    for (int r = 0; r < n; ++r) {
      double jlo = -kBig, jhi = kBig;
      slab(qz[r], k.inv_n2, rw, jlo, jhi);
      double clo, chi;
      cylinder_chord(k, qx[r], qy[r], r2, clo, chi);
      jlo = std::max(jlo, clo);
      jhi = std::min(jhi, chi);
      const bool hit = jlo <= jhi;
      ilo_io[r] = hit ? std::min(ilo_io[r], jlo) : ilo_io[r];
      ihi_io[r] = hit ? std::max(ihi_io[r], jhi) : ihi_io[r];
    }
  } else {
    const double w = k.w[l];
    for (int r = 0; r < n; ++r) {
      double zlo = -kBig, zhi = kBig;
      slab(qz[r], k.inv_n2, w, zlo, zhi);
      double ilo = ilo_io[r], ihi = ihi_io[r];
#pragma GCC unroll 16
      for (int i = 0; i < kBoxes; ++i) {
        double jlo = zlo, jhi = zhi;
        slab(qx[r], k.inv_n0, k.bx[l][i], jlo, jhi);
        slab(qy[r], k.inv_n1, k.by[l][i], jlo, jhi);
        const bool hit = jlo <= jhi;
        ilo = hit ? std::min(ilo, jlo) : ilo;
        ihi = hit ? std::max(ihi, jhi) : ihi;
      }
      ilo_io[r] = ilo;
      ihi_io[r] = ihi;
    }
  }
}

// 1d: as centre indices, the outer range [k0, k1] (empty: k0 > k1; every centre outside it is
// outside), the inner range [i0, i1] (empty: i0 > i1; every centre in it is inside) and a probe
// centre `mid` (the row's point nearest the shape's centre) for rows with no inner range.
[[gnu::always_inline]] inline void super_rows_ranges(const SuperRows& k, const int n, const double* __restrict qx,
                                                     const double* __restrict qy, const double* __restrict qz,
                                                     const double* __restrict olo, const double* __restrict ohi,
                                                     const double* __restrict ilo, const double* __restrict ihi,
                                                     std::int32_t* __restrict k0_out, std::int32_t* __restrict k1_out,
                                                     std::int32_t* __restrict i0_out, std::int32_t* __restrict i1_out,
                                                     std::int32_t* __restrict mid_out) {
  constexpr double kG = 1e-6;  // voxel units: slack on the closed-form ends
  const double top = k.top;
  for (int r = 0; r < n; ++r) {
    const std::int32_t k0 = clamp_index(std::ceil(olo[r] + k.gz - kG), 0.0, top + 1);
    const std::int32_t k1 = clamp_index(std::floor(ohi[r] + k.gz + kG), -1.0, top);
    const std::int32_t i0 = std::max(clamp_index(std::ceil(ilo[r] + k.gz + kG), 0.0, top + 1), k0);
    const std::int32_t i1 = std::min(clamp_index(std::floor(ihi[r] + k.gz - kG), -1.0, top), k1);
    const double B = (qx[r] * k.n0 + qy[r] * k.n1 + qz[r] * k.n2) * k.inv_nn;
    k0_out[r] = k0;
    k1_out[r] = k1;
    i0_out[r] = i0;
    i1_out[r] = i1;
    mid_out[r] = std::min(std::max(clamp_index(std::round(k.gz - B), -1.0, top + 1), k0), k1);
  }
}

// Screens one centre from its normalised local coordinates: 1 inside, 0 outside, 2 too close
// to the boundary to tell (decided by the inside-outside function). With rho = ||(x, y)||_p and
// w = |z|, F = rho^s + w^s <= 1  <=>  max(rho, w) <= W(min(rho, w)), W(a) = (1 - a^s)^(1/s),
// decreasing; rho = M h(m / M) with M, m the larger and smaller of |x|, |y| and
// h(u) = (1 + u^p)^(1/p), increasing. Both are tabulated at kTable + 1 points, so each cell of a
// table bounds the function above and below (monotonicity), and a centre is decided only when
// both bounds agree, with a relative margin far above rounding.
// The table test shared by both kinds of cross-section: with the radial measure known to lie in
// [rl, rh] and the axial one w, the centre is inside if even rh passes against the table F
// (max < F(min), F decreasing) and outside if even rl fails; 2 when the cell cannot tell.
[[gnu::always_inline]] inline int decide(double rh, double rl, double w, const double* __restrict F) {
  constexpr double T = double(SuperTables::kTable);
  const double ah = std::min(rh, w), bh = std::max(rh, w);
  const int ih = std::min(int(std::min(ah, 1.0) * T), SuperTables::kTable - 1);
  const bool in = (ah < 1.0) & (bh < F[ih + 1] * (1 - 1e-12));
  const double al = std::min(rl, w), bl = std::max(rl, w);
  const int il = std::min(int(std::min(al, 1.0) * T), SuperTables::kTable);
  const bool out = (al >= 1.0) | (bl > F[il] * (1 + 1e-12));
  return in ? 1 : (out ? 0 : 2);
}

[[gnu::always_inline]] inline double half_power(const HalfPower h, double v) {
  const double f2 = h.m2 * v + (1 - h.m2), f3 = h.m3 * v + (1 - h.m3), f4 = h.m4 * v + (1 - h.m4);
  const double r = h.odd * std::sqrt(v) + (1 - h.odd);
  return ((v * f2) * (f3 * f4)) * r;
}

// Direct (round cross-sections with an integer s, HalfPower): F itself,
// (x^2 + y^2)^(s/2) + (z^2)^(s/2), without tables, decided where it is farther than 1e-11
// from 1; that is far above both its rounding and the difference between q along a row and q
// as the inside-outside function computes it (1e-14 or so; the table bounds allow 1e-13).
template <bool P2, bool Direct>
[[gnu::always_inline]] inline int screen(double qx, double qy, double qz, const double* __restrict W,
                                         const double* __restrict H, const HalfPower hp) {
  if constexpr (Direct) {
    static_assert(P2);
    const double F = half_power(hp, qx * qx + qy * qy) + half_power(hp, qz * qz);
    const bool in = F < 1 - 1e-11;  // both compared before the choice, so that it vectorises
    const bool out = F > 1 + 1e-11;
    return in ? 1 : (out ? 0 : 2);
  } else if constexpr (P2) {
    // Round (p = 2): the same test on squares, rho^2 = x^2 + y^2 against V(a^2) = W(a)^2 (passed
    // as H), no root.
    const double r2 = qx * qx + qy * qy;
    return decide(r2 * (1 + 1e-13), r2 * (1 - 1e-13), qz * qz, H);
  }
  constexpr double T = double(SuperTables::kTable);
  const double x = std::abs(qx), y = std::abs(qy);
  const double M = std::max(x, y), m = std::min(x, y);
  const double u = M > 0.0 ? m / M : 0.0;
  const int iu = std::min(int(u * T), SuperTables::kTable - 1);
  return decide(M * H[iu + 1] * (1 + 1e-13), M * H[iu] * (1 - 1e-13), std::abs(qz), W);
}

template <bool Round, bool Direct>
[[gnu::always_inline]] inline void rasterize_super_as(Target& t, const PosedShape& s, const SuperTables& tab) {
  constexpr bool P2 = Round;
  const VoxelGrid& g = t.Z;
  const SuperEllipsoid& e = *s.shape;
  const double vs = g.voxel_size();
  // q = N (idx - gc), N = diag(vs / a) Rt; along a row, q = q0(i, j) + (k - gz) N.col(2), where
  // q0 is q at k = gz.
  const SuperBounds sb = tab.bounds;
  const HalfPower hp = tab.hp;
  const Eigen::Matrix3d N = (vs * e.semi_axes.cwiseInverse()).asDiagonal() * s.Rt;
  const Eigen::Vector3d gc = (s.c - g.origin()) / vs - Eigen::Vector3d::Constant(0.5);
  const Eigen::Vector3d ext = s.half_extent() / vs;  // the local box's world AABB, index units
  const int nx = g.nx(), ny = g.ny(), nz = g.nz();
  const int ib0 = std::max(0, int(std::floor(gc.x() - ext.x())) - 1);
  const int ib1 = std::min(nx - 1, int(std::ceil(gc.x() + ext.x())) + 1);
  const int j0 = std::max(0, int(std::floor(gc.y() - ext.y())) - 1);
  const int j1 = std::min(ny - 1, int(std::ceil(gc.y() + ext.y())) + 1);
  if (ib0 > ib1 || j0 > j1) return;
  const double n0 = N(0, 2), n1 = N(1, 2), n2 = N(2, 2);
  const double gz = gc.z();
  const double* __restrict W = tab.W.data();
  const double* __restrict H = Round ? tab.V.data() : tab.H.data();  // screen<true> takes V here
  SuperRows rows{};
  rows.N00 = N(0, 0);
  rows.N01 = N(0, 1);
  rows.N10 = N(1, 0);
  rows.N11 = N(1, 1);
  rows.N20 = N(2, 0);
  rows.N21 = N(2, 1);
  rows.n0 = n0;
  rows.n1 = n1;
  rows.n2 = n2;
  rows.inv_n0 = n0 != 0.0 ? 1.0 / n0 : kBig;
  rows.inv_n1 = n1 != 0.0 ? 1.0 / n1 : kBig;
  rows.inv_n2 = n2 != 0.0 ? 1.0 / n2 : kBig;
  rows.inv_nn = 1.0 / (n0 * n0 + n1 * n1 + n2 * n2);
  rows.inv_nxy = n0 * n0 + n1 * n1 > 0.0 ? 1.0 / (n0 * n0 + n1 * n1) : kBig;
  rows.c_in2 = sb.c_in * sb.c_in;
  rows.c_out2 = sb.c_out * sb.c_out;
  rows.gz = gz;
  rows.top = double(nz - 1);
  if constexpr (Round) {  // only what the round passes read (the facets' divisions were 3% at 4 cm)
    std::copy_n(tab.rw, kRoundLevels, rows.rw);
    std::copy_n(tab.r2, kRoundLevels, rows.r2);
  } else {
    for (int f = 0; f < kFacets; ++f) {
      const double un = tab.ux[f] * n0 + tab.uy[f] * n1 + tab.uz[f] * n2;
      rows.ux[f] = tab.ux[f];
      rows.uy[f] = tab.uy[f];
      rows.uz[f] = tab.uz[f];
      rows.uh[f] = tab.uh[f];
      rows.inv_un[f] = un != 0.0 ? 1.0 / un : kBig;
    }
    std::copy_n(tab.w, kLevels, rows.w);
    std::copy_n(&tab.bx[0][0], kLevels * kBoxes, &rows.bx[0][0]);
    std::copy_n(&tab.by[0][0], kLevels * kBoxes, &rows.by[0][0]);
  }
  Tally c;
  RowBatch& b = *t.batch;
  auto flush = [&]() __attribute__((always_inline)) {
    const int n = b.pad();
    super_rows_base<Round>(rows, n, b.dx, b.dy, b.q0x, b.q0y, b.q0z, b.olo, b.ohi, b.ilo, b.ihi);
    if constexpr (!Round)
      for (int f = 0; f < kFacets; ++f) super_rows_facet(rows, f, n, b.q0x, b.q0y, b.q0z, b.olo, b.ohi);
    for (int l = 0; l < (Round ? kRoundLevels : kLevels); ++l)
      super_rows_inner<Round>(rows, l, n, b.q0x, b.q0y, b.q0z, b.ilo, b.ihi);
    super_rows_ranges(rows, n, b.q0x, b.q0y, b.q0z, b.olo, b.ohi, b.ilo, b.ihi, b.k0, b.k1, b.i0, b.i1, b.mid);
    const double* __restrict qx = b.q0x;
    const double* __restrict qy = b.q0y;
    const double* __restrict qz = b.q0z;
    std::int32_t* __restrict k0 = b.k0;
    std::int32_t* __restrict k1 = b.k1;
    std::int32_t* __restrict lo = b.i0;      // the lowest centre known inside
    std::int32_t* __restrict hi = b.i1;      // the highest
    std::int32_t* __restrict scan = b.scan;  // rows left to a scan of their outer range
    const std::int32_t* __restrict mid = b.mid;
    // Pass 2, for every row at once (vectorised): the centre next to each end's one known
    // inside is screened: inside, the end moves out to it; outside, the end is settled and the
    // outer range cut to it. For most open ends that centre is the only one undecided; what is
    // left open (wider gaps, centres the screen cannot tell) goes to the list of pass 3: on the
    // bodytrack body, 1% of the rows at 4 cm and 7% at 2 cm (docs/likelihood.md, session 19).
    // A row with no inner range (4 to 8% of them) screens its middle centre instead: inside, it
    // is the row's inner range, and the row's ends go to pass 3; else the row is left to a scan.
    // A row with a centre inside and an end still open (not next to a centre known outside).
    auto unsettled = [&](int r) __attribute__((always_inline)) {
      return (k0[r] <= k1[r]) & (lo[r] <= hi[r]) & ((lo[r] > k0[r]) | (hi[r] < k1[r]));
    };
    int rest = 0;
    {
      std::int32_t* __restrict fl = b.end_probe;  // the screens of lo - 1 (or the middle) and hi + 1
      std::int32_t* __restrict fh = b.end_screen;
      for (int r = 0; r < n; ++r) {
        const std::int32_t pl = lo[r] <= hi[r] ? lo[r] - 1 : std::max(mid[r], 0);
        const double tl = double(pl) - gz, th = double(hi[r] + 1) - gz;
        fl[r] = screen<P2, Direct>(qx[r] + tl * n0, qy[r] + tl * n1, qz[r] + tl * n2, W, H, hp);
        fh[r] = screen<P2, Direct>(qx[r] + th * n0, qy[r] + th * n1, qz[r] + th * n2, W, H, hp);
      }
      for (int r = 0; r < n; ++r) {
        const bool outer = k0[r] <= k1[r], inner = lo[r] <= hi[r];
        const bool live = outer & inner;
        const bool open_l = live & (lo[r] > k0[r]), open_h = live & (hi[r] < k1[r]);
        const bool probed = outer & !inner & (fl[r] == 1);
        const std::int32_t m = std::max(mid[r], 0);
        const std::int32_t l = probed ? m : (open_l & (fl[r] == 1)) ? lo[r] - 1 : lo[r];
        const std::int32_t h = probed ? m : (open_h & (fh[r] == 1)) ? hi[r] + 1 : hi[r];
        k0[r] = (open_l & (fl[r] == 0)) ? l : k0[r];
        k1[r] = (open_h & (fh[r] == 0)) ? h : k1[r];
        lo[r] = l;
        hi[r] = h;
        scan[r] = outer & !inner & !probed;
      }
      for (int r = 0; r < n; ++r) rest += unsettled(r);
    }
    // Pass 3: the ends pass 2 leaves open, each between a centre inside and one outside,
    // gathered into one list and narrowed a probe per round for the whole list at once
    // (vectorised): first the centre next to the inside one (most ends are there), then halves.
    std::int32_t* __restrict id = b.end_id;
    std::int32_t* __restrict in_k = b.end_in;
    std::int32_t* __restrict out_k = b.end_out;
    std::int32_t* __restrict probe = b.end_probe;
    std::int32_t* __restrict scr = b.end_screen;
    int open = 0;
    for (int r = 0; r < n && rest > 0; ++r) {
      if (!unsettled(r)) continue;
      for (int side = 0; side < 2; ++side) {
        id[open] = 2 * r + side;
        in_k[open] = side ? hi[r] : lo[r];
        out_k[open] = side ? k1[r] + 1 : k0[r] - 1;
        open += side ? hi[r] < k1[r] : lo[r] > k0[r];
      }
    }
    // An end is settled when its two centres are neighbours; settled ends stay in the list
    // (their probes change nothing) until the list is compacted, when three quarters of it are
    // settled (compacting sooner cost more than the probes it saved).
    for (int round = 0; open > 0; ++round) {
      if (round == 0)
        for (int v = 0; v < open; ++v) probe[v] = in_k[v] + (out_k[v] > in_k[v] ? 1 : -1);
      else
        for (int v = 0; v < open; ++v) probe[v] = in_k[v] + (out_k[v] - in_k[v]) / 2;  // strictly between
      for (int v = 0; v < open; ++v) {
        const double tt = double(probe[v]) - gz;
        const int r = id[v] >> 1;
        scr[v] = screen<P2, Direct>(qx[r] + tt * n0, qy[r] + tt * n1, qz[r] + tt * n2, W, H, hp);
      }
      int undecided = 0, live = 0;
      for (int v = 0; v < open; ++v) {
        const int f = scr[v], k = probe[v];
        in_k[v] = f == 1 ? k : in_k[v];
        out_k[v] = f == 0 ? k : out_k[v];
        undecided += f == 2;
      }
      if (undecided > 0) [[unlikely]]  // too close to the surface for the tables: the function itself
        for (int v = 0; v < open; ++v)
          if (scr[v] == 2) {
            (inside_row(t, s, b.row[id[v] >> 1], probe[v]) ? in_k : out_k)[v] = probe[v];
          }
      for (int v = 0; v < open; ++v) live += std::abs(out_k[v] - in_k[v]) > 1;
      if (4 * live > open) continue;
      int kept = 0;
      for (int v = 0; v < open; ++v) {
        const int e_id = id[v], r = e_id >> 1;
        const bool done = std::abs(out_k[v] - in_k[v]) == 1;
        if (done) (e_id & 1 ? hi : lo)[r] = in_k[v];
        id[kept] = e_id;
        in_k[kept] = in_k[v];
        out_k[kept] = out_k[v];
        kept += !done;
      }
      open = kept;
    }
    // Pass 4: spans; rows with no centre known inside scan their outer range.
    for (int r = 0; r < n; ++r) {
      if (k0[r] > k1[r]) continue;
      int l = lo[r], h = hi[r];
      if (scan[r]) [[unlikely]] {
        auto in = [&](int k) {
          const double tt = double(k) - gz;
          const int f = screen<P2, Direct>(qx[r] + tt * n0, qy[r] + tt * n1, qz[r] + tt * n2, W, H, hp);
          return f == 2 ? inside_row(t, s, b.row[r], k) : f == 1;
        };
        l = k0[r];
        while (l <= k1[r] && !in(l)) ++l;
        if (l > k1[r]) continue;
        h = k1[r];
        while (h > l && !in(h)) --h;
      }
      add_span(t, c, b.row[r], l, h);
    }
    b.n = 0;
  };
  // Rows of the footprint of the outer ball (closed form per line, as for an ellipsoid: the
  // ball is the ellipsoid u^T M u <= 1 with M = N^T N / c_out^2 in index units), cut to the
  // box's AABB and to the shadow of the outer cylinder or box (N^-1 = Rt^T diag(a / vs)).
  line_footprints(t, N.transpose() * N / (sb.c_out * sb.c_out), gc, j0, j1, double(ib0), double(ib1), 1e-6);
  shadow_footprints<Round>(t, s.Rt.transpose() * (e.semi_axes / vs).asDiagonal(), gc, j0, j1);
  gather_rows(t, gc, j0, j1, flush);
  commit(t, c);
}

[[gnu::always_inline]] inline void rasterize_super(Target& t, const PosedShape& s) {
  const SuperTables& tab = t.tables_for(*s.shape);
  if (s.shape->e2 != 1.0) rasterize_super_as<false, false>(t, s, tab);
  else if (tab.direct) rasterize_super_as<true, true>(t, s, tab);
  else rasterize_super_as<true, false>(t, s, tab);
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
      line_i0_(std::size_t(RowBatch::whole(like.ny()))),
      line_i1_(std::size_t(RowBatch::whole(like.ny()))),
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

  if (int(line_i0_.size()) < RowBatch::whole(Z.ny())) {
    line_i0_.resize(std::size_t(RowBatch::whole(Z.ny())));
    line_i1_.resize(std::size_t(RowBatch::whole(Z.ny())));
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

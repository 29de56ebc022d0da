// The likelihood engine against independent references: the plain voxel-by-voxel rasterizer,
// the super-ellipsoid's closed-form volume, and analytic values of eq. 8.
#include "mocap/body_model.h"
#include "mocap/config.h"
#include "mocap/error.h"
#include "mocap/evaluator.h"
#include "mocap/likelihood/overlap_likelihood.h"
#include "mocap/likelihood/reference.h"
#include "mocap/likelihood/shape_fit.h"
#include "mocap/likelihood/span_rasterizer.h"
#include "mocap/rng.h"
#include "support/shape_subjects.h"
#include "support/test_paths.h"

#include <doctest/doctest.h>
#include <Eigen/Geometry>

#include <fstream>
#include <functional>
#include <numbers>
#include <sstream>
#include <tuple>
#include <utility>

using namespace mocap;
using namespace mocap::likelihood;

namespace {

std::string default_body_text() {
  std::ifstream in(test::config_dir() / "body" / "default.toml");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

const BodyModel& default_body() {
  static const BodyModel b = BodyModel::load(test::config_dir() / "body" / "default.toml");
  return b;
}

/// The default body with every link's exponents drawn from [0.1, 2].
BodyModel body_with_random_exponents(std::uint64_t seed) {
  std::string text = default_body_text();
  Rng rng(seed, 0, 0, 0);
  std::string out;
  const std::string key = "exponents = [1.0, 1.0]";
  std::size_t last = 0;
  for (std::size_t at = text.find(key); at != std::string::npos; at = text.find(key, last)) {
    out += text.substr(last, at - last);
    const double e1 = 0.1 + 1.9 * rng.uniform(), e2 = 0.1 + 1.9 * rng.uniform();
    out += "exponents = [" + std::to_string(e1) + ", " + std::to_string(e2) + "]";
    last = at + key.size();
  }
  out += text.substr(last);
  return BodyModel::from_config(Config::parse(out, "random-exponents.toml"));
}

/// A pose anywhere in (and partly out of) the volume, every joint anywhere within its limits.
Eigen::VectorXd random_pose(const BodyModel& body, Rng& rng, const VoxelGrid& g) {
  Eigen::VectorXd q(body.dof_count());
  for (int i = 0; i < body.dof_count(); ++i) {
    const Dof& d = body.dofs()[std::size_t(i)];
    q[i] = d.min + (d.max - d.min) * rng.uniform();
  }
  const Eigen::Vector3d lo = g.origin() - Eigen::Vector3d::Constant(0.3),
                        hi = g.max_corner() + Eigen::Vector3d::Constant(0.3);
  const char* t[3] = {"root_tx", "root_ty", "root_tz"};
  for (int a = 0; a < 3; ++a) q[body.dof_index(t[a])] = lo[a] + (hi[a] - lo[a]) * rng.uniform();
  return q;
}

/// Z: random foreground (about 30%) so that every count exercises the overlap.
VoxelGrid noise_grid(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, double vs, std::uint64_t seed) {
  VoxelGrid g = VoxelGrid::covering(lo, hi, vs);
  Rng rng(seed, 1, 1, 1);
  for (auto& w : g.words()) w = rng.next_u64() & rng.next_u64();  // ~25% of bits
  // Keep the padding bits of each row clear, as carving does.
  for (int y = 0; y < g.ny(); ++y)
    for (int x = 0; x < g.nx(); ++x)
      for (int z = g.nz(); z < g.words_per_row() * 64; ++z) g.row(x, y)[z >> 6] &= ~(std::uint64_t(1) << (z & 63));
  return g;
}

void check_against_reference(const BodyModel& body, const VoxelGrid& Z, int poses, std::uint64_t seed) {
  OverlapLikelihood lik(body, body.shbm());
  lik.set_grid(&Z);
  auto scratch = lik.make_scratch();
  Rng rng(seed, 0, 0, 0);
  int mismatches = 0, nonempty = 0;
  for (int p = 0; p < poses; ++p) {
    const Eigen::VectorXd q = random_pose(body, rng, Z);
    for (int level = -1; level < body.shbm().size(); level += (p % 4 == 0 ? 1 : 10)) {
      const OverlapCounts fast = lik.counts(q.data(), level, *scratch);
      const OverlapCounts ref = lik.reference_counts(q.data(), level);
      if (!(fast == ref)) {
        ++mismatches;
        if (mismatches < 5)
          MESSAGE("pose " << p << " level " << level << ": fast " << fast.body << "/" << fast.overlap << " reference "
                          << ref.body << "/" << ref.overlap);
      }
      nonempty += ref.body > 0;
    }
  }
  CHECK(mismatches == 0);
  CHECK(nonempty > poses / 2);
}

}  // namespace

TEST_CASE("ellipsoid body: counts equal the reference for 3000 random poses, in and out of the volume") {
  const VoxelGrid Z = noise_grid({-1.0, -1.0, 0.0}, {1.0, 1.0, 2.0}, 0.02, 11);
  check_against_reference(default_body(), Z, test::kSanitized ? 300 : 3000, 1);
}

TEST_CASE("exponents from 0.1 to 2: counts equal the reference for 1500 random poses") {
  const VoxelGrid Z = noise_grid({-1.0, -1.0, 0.0}, {1.0, 1.0, 2.0}, 0.02, 12);
  for (std::uint64_t seed = 1; seed <= 3; ++seed)
    check_against_reference(body_with_random_exponents(seed), Z, test::kSanitized ? 50 : 500, seed + 10);
}

namespace {

// Shapes straight into the rasterizer and the plain reference: random orientation, size and
// place; every fourth shape axis-aligned on the voxel lattice (surfaces through centres, parts
// tangent to rows), a third of those tilted by a hair; very thin parts; parts partly or wholly
// outside the grid; pairs that overlap. `exponents` draws each shape's [e1, e2].
void shape_fuzz(int total, std::uint64_t seed, const std::function<std::pair<double, double>(Rng&)>& exponents) {
  const VoxelGrid Z = noise_grid({-0.6, -0.5, -0.4}, {0.6, 0.7, 0.8}, 0.02, 21);
  SpanRasterizer raster(Z);
  Rng rng(seed, 0, 0, 0);
  std::vector<SuperEllipsoid> shapes(2);
  int mismatches = 0, nonempty = 0, cases = 0;
  for (int n = 0; n < total; ++n) {
    std::vector<PosedShape> posed;
    const int parts = n % 5 == 0 ? 2 : 1;
    for (int k = 0; k < parts; ++k) {
      SuperEllipsoid& e = shapes[std::size_t(k)];
      std::tie(e.e1, e.e2) = exponents(rng);
      for (int a = 0; a < 3; ++a) {
        const double u = rng.uniform();
        e.semi_axes[a] = n % 7 == 3 && a == 0 ? 0.001 + 0.01 * u : 0.005 + 0.3 * u * u;  // thin ones too
      }
      PosedShape ps;
      ps.shape = &e;
      const bool lattice = n % 4 == 1;
      if (lattice) {
        // Axis-aligned (possibly a quarter turn), centre on a voxel centre or face, semi-axes
        // whole or half voxels: many centres lie exactly on the surface.
        for (int a = 0; a < 3; ++a) e.semi_axes[a] = 0.01 * double(1 + int(rng.uniform() * 12));
        const int turn = int(rng.uniform() * 3);
        ps.Rt = turn == 0 ? Eigen::Matrix3d::Identity()
                          : Eigen::Matrix3d(Eigen::AngleAxisd(std::numbers::pi / 2, Eigen::Vector3d::Unit(turn)));
        if (n % 3 == 0) {
          // Nearly aligned: tilted by 1e-9 to 1e-3 rad, so that the axis's shadow is a very short
          // sweep or the shape is seen nearly edge-on.
          const Eigen::Vector3d axis(rng.normal(), rng.normal(), rng.normal());
          ps.Rt =
              Eigen::Matrix3d(Eigen::AngleAxisd(std::pow(10.0, -9.0 + 6.0 * rng.uniform()), axis.normalized())) * ps.Rt;
        }
        for (int a = 0; a < 3; ++a)
          ps.c[a] = Z.origin()[a] + 0.01 * double(int(rng.uniform() * double(Z.dims()[a]) * 2));
      } else {
        const Eigen::Quaterniond qr(
            Eigen::Vector4d(rng.normal(), rng.normal(), rng.normal(), rng.normal()).normalized());
        ps.Rt = qr.toRotationMatrix();
        for (int a = 0; a < 3; ++a)  // up to 0.3 m beyond the grid on each side
          ps.c[a] = Z.origin()[a] - 0.3 + (Z.max_corner()[a] - Z.origin()[a] + 0.6) * rng.uniform();
      }
      posed.push_back(ps);
    }
    const OverlapCounts fast = raster.count(Z, posed);
    const OverlapCounts ref = reference_counts(Z, posed);
    ++cases;
    nonempty += ref.body > 0;
    if (!(fast == ref)) {
      ++mismatches;
      if (mismatches < 5)
        MESSAGE("case " << n << ": e = [" << shapes[0].e1 << ", " << shapes[0].e2
                        << "] a = " << shapes[0].semi_axes.transpose() << " fast " << fast.body << "/" << fast.overlap
                        << " reference " << ref.body << "/" << ref.overlap);
    }
  }
  CHECK(cases == total);
  CHECK(mismatches == 0);
  CHECK(nonempty > total / 2);  // most cases put some body in the grid
}

}  // namespace

TEST_CASE("super-ellipsoid fuzz: 5000 random shapes, exponents in [0.1, 2], degenerate cases included") {
  // Exponents at the ends of the range and in between.
  const double special[] = {0.1, 0.1, 0.25, 0.5, 1.0, 1.0, 1.5, 2.0};
  shape_fuzz(test::kSanitized ? 500 : 5000, 99, [&](Rng& rng) {
    auto one = [&] { return rng.uniform() < 0.4 ? special[int(rng.uniform() * 8) % 8] : 0.1 + 1.9 * rng.uniform(); };
    const double e1 = one();
    return std::pair{e1, one()};
  });
}

TEST_CASE("round super-ellipsoids with an integer 2/e1 (screened without tables): 600 random shapes each") {
  // e2 = 1 and s = 2/e1 = 3..8 (e1 = 2/3, 1/2, 2/5, 1/3, 2/7, 1/4), the exponents the rasterizer
  // screens with F itself; the same kinds of case as the fuzz above.
  for (int s = 3; s <= 8; ++s) {
    CAPTURE(s);
    shape_fuzz(test::kSanitized ? 60 : 600, 100 + std::uint64_t(s), [&](Rng&) { return std::pair{2.0 / s, 1.0}; });
  }
}

TEST_CASE("odd voxel sizes and grid offsets, 1 cm and 3.3 cm") {
  check_against_reference(default_body(), noise_grid({-0.71, -0.93, -0.05}, {0.8, 0.77, 1.9}, 0.01, 13), 200, 4);
  check_against_reference(default_body(), noise_grid({-1.3, -1.1, 0.1}, {1.2, 1.3, 2.2}, 0.033, 14), 1000, 5);
}

TEST_CASE("structured poses on the voxel lattice: boundary ties decided like the reference") {
  // Zero pose at voxel-aligned positions: many voxel centres fall exactly on surfaces.
  const VoxelGrid Z = noise_grid({-1.0, -1.0, -1.0}, {1.0, 1.0, 1.0}, 0.01, 15);
  OverlapLikelihood lik(default_body(), default_body().shbm());
  lik.set_grid(&Z);
  auto s = lik.make_scratch();
  for (double off : {0.0, 0.005, 0.01, 0.015}) {
    Eigen::VectorXd q = default_body().zero_pose();
    q[0] = off;
    q[1] = -off;
    q[2] = 2 * off;
    CHECK(lik.counts(q.data(), -1, *s) == lik.reference_counts(q.data(), -1));
  }
}

TEST_CASE("a super-ellipsoid's voxel count is within 2% of its closed-form volume at 1 cm") {
  const VoxelGrid Z({-0.5, -0.5, -0.5}, 0.01, {100, 100, 100});
  SpanRasterizer r(Z);
  Rng rng(99, 0, 0, 0);
  for (double e1 : {0.1, 0.5, 1.0, 1.5, 2.0})
    for (double e2 : {0.1, 0.6, 1.0, 2.0}) {
      SuperEllipsoid se;
      se.semi_axes = {0.12, 0.09, 0.25};
      se.e1 = e1;
      se.e2 = e2;
      PosedShape ps;
      ps.shape = &se;
      ps.c = Eigen::Vector3d(0.0123, -0.0047, 0.0031);
      ps.Rt = Eigen::AngleAxisd(2 * std::numbers::pi * rng.uniform(),
                                Eigen::Vector3d(rng.normal(), rng.normal(), rng.normal()).normalized())
                  .toRotationMatrix();
      const double voxels = double(r.count(Z, std::span(&ps, 1)).body);
      const double expected = se.volume() / (0.01 * 0.01 * 0.01);
      CAPTURE(e1);
      CAPTURE(e2);
      CHECK(std::abs(voxels - expected) / expected < 0.02);
    }
}

TEST_CASE("eq. 8 on analytic cases") {
  const BodyModel& body = default_body();
  VoxelGrid Z = VoxelGrid::covering({-1.5, -1.5, 0}, {1.5, 1.5, 2}, 0.02);
  OverlapLikelihood lik(body, body.shbm());
  const Eigen::VectorXd q = body.standing_pose();
  std::vector<LinkPose> lp(std::size_t(body.link_count()));
  std::vector<PosedShape> shapes;
  pose_shapes(body, q.data(), lik.links(-1), lp, shapes);

  lik.set_grid(&Z);  // empty Z: no overlap
  auto s = lik.make_scratch();
  CHECK(lik.log_weight(q.data(), -1, *s) == -1.0);
  Z = reference_rasterize(Z, shapes);  // Z = D: full overlap
  lik.set_grid(&Z);
  CHECK(lik.log_weight(q.data(), -1, *s) == 0.0);
  CHECK(annealed(lik.log_weight(q.data(), -1, *s), 0.3) == 1.0);
  // Remove every other occupied voxel: ratio 1/2 up to rounding of the count.
  const OverlapCounts full = lik.counts(q.data(), -1, *s);
  std::int64_t kept = 0, seen = 0;
  for (int y = 0; y < Z.ny(); ++y)
    for (int x = 0; x < Z.nx(); ++x)
      for (int z = 0; z < Z.nz(); ++z)
        if (Z.get(x, y, z) && (seen++ % 2)) Z.set(x, y, z, false);
        else kept += Z.get(x, y, z);
  lik.set_grid(&Z);
  CHECK(lik.log_weight(q.data(), -1, *s) == doctest::Approx(-(1.0 - double(kept) / double(full.body))));
  CHECK(annealed(lik.log_weight(q.data(), -1, *s), 2.0) ==
        doctest::Approx(std::exp(-2.0 * (1.0 - double(kept) / double(full.body)))));
}

TEST_CASE("a body wholly outside the volume: empty D, log w = -1, no division by zero") {
  const VoxelGrid Z = noise_grid({-1, -1, 0}, {1, 1, 2}, 0.02, 3);
  OverlapLikelihood lik(default_body(), default_body().shbm());
  lik.set_grid(&Z);
  auto s = lik.make_scratch();
  const Eigen::VectorXd q = default_body().standing_pose(8.0, 8.0);
  CHECK(lik.counts(q.data(), -1, *s).body == 0);
  CHECK(lik.log_weight(q.data(), -1, *s) == -1.0);
}

TEST_CASE("SHBM levels score only their links") {
  const BodyModel& body = default_body();
  const VoxelGrid Z = noise_grid({-1, -1, 0}, {1, 1, 2}, 0.02, 4);
  OverlapLikelihood lik(body, body.shbm());
  lik.set_grid(&Z);
  auto s = lik.make_scratch();
  CHECK(lik.links(0).size() == 3);
  CHECK(lik.links(1).size() == 7);
  CHECK(lik.links(2).size() == 11);
  const Eigen::VectorXd q = body.standing_pose();
  const auto c0 = lik.counts(q.data(), 0, *s), c2 = lik.counts(q.data(), 2, *s);
  CHECK(c0.body < c2.body);
  // Level 0 equals the reference over exactly pelvis, torso and head.
  std::vector<LinkPose> lp(std::size_t(body.link_count()));
  std::vector<PosedShape> shapes;
  const int h0[] = {body.link_index("pelvis"), body.link_index("torso"), body.link_index("head")};
  pose_shapes(body, q.data(), h0, lp, shapes);
  CHECK(c0 == reference_counts(Z, shapes));
  CHECK_THROWS_AS(lik.links(3), Error);
}

TEST_CASE("batch weights are bit-identical on 1 and 2 threads") {
  const BodyModel& body = default_body();
  const VoxelGrid Z = noise_grid({-1.5, -1.5, 0}, {1.5, 1.5, 2}, 0.02, 5);
  OverlapLikelihood lik(body, body.shbm());
  lik.set_grid(&Z);
  Eigen::MatrixXd poses(body.dof_count(), 2000);
  Rng rng(5, 0, 0, 0);
  const Eigen::VectorXd base = body.standing_pose();
  for (int j = 0; j < poses.cols(); ++j)
    for (int i = 0; i < body.dof_count(); ++i)
      poses(i, j) = base[i] + body.dofs()[std::size_t(i)].motion * rng.normal();
  Eigen::VectorXd w1, w2;
  ParticleEvaluator one(1), two(2);
  one.set_likelihood(&lik);
  two.set_likelihood(&lik);
  one.evaluate(poses, 2, w1);
  two.evaluate(poses, 2, w2);
  CHECK(std::memcmp(w1.data(), w2.data(), sizeof(double) * std::size_t(w1.size())) == 0);
}

TEST_CASE("bidirectional mode penalises unexplained foreground near the body") {
  const BodyModel& body = default_body();
  VoxelGrid Z = VoxelGrid::covering({-1.5, -1.5, 0}, {1.5, 1.5, 2}, 0.02);
  const Eigen::VectorXd q = body.standing_pose();
  LikelihoodOptions bi;
  bi.mode = LikelihoodOptions::Mode::Bidirectional;
  OverlapLikelihood eq8(body, body.shbm()), two_way(body, body.shbm(), bi);
  std::vector<LinkPose> lp(std::size_t(body.link_count()));
  std::vector<PosedShape> shapes;
  pose_shapes(body, q.data(), eq8.links(-1), lp, shapes);
  Z = reference_rasterize(Z, shapes);
  // A blob of foreground beside the body (right of the hip) that no part explains.
  for (int x = 0; x < 8; ++x)
    for (int y = 0; y < 8; ++y)
      for (int z = 0; z < 20; ++z) Z.set(87 + x, 75 + y, 40 + z);
  eq8.set_grid(&Z);
  two_way.set_grid(&Z);
  auto s1 = eq8.make_scratch(), s2 = two_way.make_scratch();
  const double a = eq8.log_weight(q.data(), -1, *s1), b = two_way.log_weight(q.data(), -1, *s2);
  CHECK(a == 0.0);  // eq. 8 sees only the body's own voxels, all filled
  // Independent count: foreground voxels whose index lies within the margin box of D's
  // bounding box, [floor((lo - m - o) / vs), floor((hi + m - o) / vs)].
  const OverlapCounts c = eq8.counts(q.data(), -1, *s1);
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = -lo;
  for (const auto& p : shapes) {
    lo = lo.cwiseMin(p.c - p.half_extent());
    hi = hi.cwiseMax(p.c + p.half_extent());
  }
  const Eigen::Array3d flo = ((lo.array() - bi.margin - Z.origin().array()) / Z.voxel_size()).floor();
  const Eigen::Array3d fhi = ((hi.array() + bi.margin - Z.origin().array()) / Z.voxel_size()).floor();
  std::int64_t near = 0;
  for (int x = 0; x < Z.nx(); ++x)
    for (int y = 0; y < Z.ny(); ++y)
      for (int z = 0; z < Z.nz(); ++z) {
        const Eigen::Array3d f(x, y, z);
        if ((f >= flo).all() && (f <= fhi).all()) near += Z.get(x, y, z);
      }
  CHECK(near > c.overlap);
  CHECK(b == doctest::Approx(-(1.0 - double(c.overlap) / double(near))));
  CHECK(b < a);
}

TEST_CASE("bad input is refused with a clear message") {
  const VoxelGrid Z = noise_grid({-1, -1, 0}, {1, 1, 2}, 0.02, 6);
  OverlapLikelihood lik(default_body(), default_body().shbm());
  lik.set_grid(&Z);
  auto s = lik.make_scratch();
  Eigen::VectorXd q = default_body().standing_pose();
  q[default_body().dof_index("lknee_flex")] = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_WITH_AS(lik.log_weight(q.data(), -1, *s), doctest::Contains("(lknee_flex) is not finite"), Error);
  CHECK_THROWS_AS(VoxelGrid({0, 0, 0}, 0.02, {0, 0, 0}), Error);
  OverlapLikelihood nogrid(default_body(), default_body().shbm());
  CHECK_THROWS_WITH_AS(nogrid.make_scratch(), doctest::Contains("no voxel grid"), Error);
  std::string text = default_body_text();
  text.replace(text.find("semi_axes = [0.165"), 18, "semi_axes = [-0.16");
  CHECK_THROWS_WITH_AS(BodyModel::from_config(Config::parse(text, "neg.toml")), doctest::Contains("neg.toml:"), Error);
  CHECK_THROWS_WITH_AS(LikelihoodOptions::from_config(Config::parse("mode = \"both\"", "lik.toml")),
                       doctest::Contains("lik.toml:1:8: key 'mode': 'both' is not one of: eq8, bidirectional"), Error);
}

// ---- Subject calibration (shape_fit.h) against a known subject ----

namespace {

// Poses of a subject in the middle of the volume, every rotational DoF at its own fraction of
// its range (different per frame), so that the limbs take many orientations.
std::vector<Eigen::VectorXd> calibration_poses(const BodyModel& body, int n) {
  std::vector<Eigen::VectorXd> poses;
  for (int k = 0; k < n; ++k) {
    Eigen::VectorXd q = body.standing_pose(0.05 * k, -0.03 * k);
    for (int i = 0; i < body.dof_count(); ++i) {
      const Dof& d = body.dofs()[std::size_t(i)];
      if (!d.rotational() || d.link == 0) continue;
      const double mid = std::clamp(0.0, d.min, d.max);
      const double t = 0.35 * std::sin(1.7 * k + 2.3 * i);  // within ±35% of the way to a limit
      q[i] = t >= 0 ? mid + t * (d.max - mid) : mid + t * (mid - d.min);
    }
    q[body.dof_index("root_yaw")] = 0.6 * k;
    poses.push_back(body.clamp(q));
  }
  return poses;
}

}  // namespace

// The scene every calibration test shares (made once: the reference rasterizer at 1 cm is slow
// under the sanitizers): a subject of known shapes at 8 poses, and each frame's Z, the subject's
// voxels by the plain reference rasterizer (an exact hull).
struct CalibrationScene {
  BodyModel subject;
  std::vector<Eigen::VectorXd> poses;
  std::vector<VoxelGrid> grids;
  std::vector<int> links;
  std::vector<const VoxelGrid*> gp() const {
    std::vector<const VoxelGrid*> p;
    for (const auto& g : grids) p.push_back(&g);
    return p;
  }
};

const CalibrationScene& calibration_scene() {
  static const CalibrationScene scene = [] {
    const BodyModel& body = default_body();
    CalibrationScene c{test::varied_shapes(body, 5), calibration_poses(body, 8), {}, {}};
    for (int l = 0; l < body.link_count(); ++l)
      if (body.links()[std::size_t(l)].shape) c.links.push_back(l);
    std::vector<LinkPose> lp(std::size_t(body.link_count()));
    for (const auto& q : c.poses) {
      std::vector<PosedShape> shapes;
      pose_shapes(c.subject, q.data(), c.links, lp, shapes);
      c.grids.push_back(reference_rasterize(VoxelGrid::covering({-1.5, -1.5, -0.2}, {1.5, 1.5, 2.2}, 0.01), shapes));
    }
    return c;
  }();
  return scene;
}

TEST_CASE("subject calibration: shapes fitted to a known subject's voxels come back to the subject's") {
  const BodyModel& body = default_body();
  const CalibrationScene& c = calibration_scene();
  ShapeFitReport report;
  const BodyModel fitted = fit_shapes(body, c.poses, c.gp(), ShapeFitOptions{}, &report);
  double before = 0, after = 0;
  for (const int l : c.links) {
    const SuperEllipsoid &t = *c.subject.links()[std::size_t(l)].shape, &a = *fitted.links()[std::size_t(l)].shape;
    const double eb = test::shape_error(*body.links()[std::size_t(l)].shape, t), ea = test::shape_error(a, t);
    MESSAGE(body.links()[std::size_t(l)].name << ": error " << 100 * eb << "% -> " << 100 * ea << "%");
    CHECK(ea <= 0.04);
    CHECK(a.e1 == 1.0);  // exponents stay unless asked
    before += eb;
    after += ea;
  }
  MESSAGE("mean shape error " << 100 * before / double(c.links.size()) << "% -> "
                              << 100 * after / double(c.links.size()) << "%, voxel IoU " << report.iou_before << " -> "
                              << report.iou_after);
  CHECK(after < before / 4);
  CHECK(report.iou_after > report.iou_before);
  CHECK(report.iou_after == doctest::Approx(mean_voxel_iou(fitted, body, c.poses, c.gp(), 0.10)));
  CHECK(fitted.name() == body.name() + " (calibrated)");
  CHECK(report.parts.size() == c.links.size());
}

TEST_CASE("subject calibration: a part whose tracked pose is off keeps its shape; limits hold") {
  const BodyModel& body = default_body();
  const CalibrationScene& c = calibration_scene();
  // The right elbow's angle is wrong by 70 degrees in every frame: its forearm mostly lies
  // outside the subject, and a fit would only shrink it.
  auto wrong = c.poses;
  const int elbow = body.dof_index("relbow_flex");
  for (auto& q : wrong) q[elbow] = q[elbow] > 1.3 ? q[elbow] - 1.2 : q[elbow] + 1.2;
  ShapeFitOptions o;
  o.max_change = 0.05;
  const BodyModel f = fit_shapes(body, wrong, c.gp(), o);
  const int fore = body.link_index("r_forearm");
  CHECK(f.links()[std::size_t(fore)].shape->semi_axes == body.links()[std::size_t(fore)].shape->semi_axes);
  CHECK(f.links()[std::size_t(fore)].shape->centre == body.links()[std::size_t(fore)].shape->centre);
  for (const int l : c.links) {
    const SuperEllipsoid &a = *f.links()[std::size_t(l)].shape, &b0 = *body.links()[std::size_t(l)].shape;
    for (int k = 0; k < 3; ++k) {
      CHECK(a.semi_axes[k] >= b0.semi_axes[k] * 0.95 - 1e-12);
      CHECK(a.semi_axes[k] <= b0.semi_axes[k] * 1.05 + 1e-12);
    }
  }
}

TEST_CASE("subject calibration: exponents are fitted when asked, within (0, 2]") {
  const BodyModel& body = default_body();
  const CalibrationScene& c = calibration_scene();
  ShapeFitOptions o;
  o.exponents = true;
  const BodyModel f = fit_shapes(body, c.poses, c.gp(), o);
  for (const int l : c.links) {
    CHECK(f.links()[std::size_t(l)].shape->e1 > 0);
    CHECK(f.links()[std::size_t(l)].shape->e1 <= 2);
    CHECK(test::shape_error(*f.links()[std::size_t(l)].shape, *c.subject.links()[std::size_t(l)].shape) <= 0.08);
  }
}

TEST_CASE("subject calibration: bad input is refused") {
  const BodyModel& body = default_body();
  const CalibrationScene& c = calibration_scene();
  CHECK_THROWS_AS(fit_shapes(body, std::span(c.poses).first(3), c.gp(), ShapeFitOptions{}), Error);
  CHECK_THROWS_AS(fit_shapes(body, {}, {}, ShapeFitOptions{}), Error);
  ShapeFitOptions o;
  o.max_change = 2;
  CHECK_THROWS_AS(fit_shapes(body, c.poses, c.gp(), o), Error);
}

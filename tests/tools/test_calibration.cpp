// Subject calibration against masks (pipeline/silhouette_fit.h): a known subject rendered by the
// Embree renderer (an independent ray caster) into a rig; the silhouette fit, given the true
// poses, must bring the body's shapes back to the subject's.
#include "mocap/error.h"
#include "mocap/pipeline/render.h"
#include "mocap/pipeline/scene.h"
#include "mocap/pipeline/silhouette_fit.h"
#include "support/clean_masks.h"
#include "support/shape_subjects.h"
#include "support/test_paths.h"

#include <doctest/doctest.h>

#include <random>

using namespace mocap;

namespace {

constexpr int kWidth = 320;  // the width the calibration reduces masks to

// What the tests share (rendered once): the default body, the room rig, its renderer, and 8
// poses of a walk.
struct Scene {
  BodyModel body = BodyModel::load(test::config_dir() / "body" / "default.toml");
  std::vector<Camera> cams = pipeline::room_rig();
  pipeline::SubjectRenderer renderer{cams, test::clean_masks()};
  std::vector<Eigen::VectorXd> poses = [this] {
    std::vector<Eigen::VectorXd> p;
    for (int f = 0; f < 8; ++f) p.push_back(pipeline::walking_motion(body, 4 * f));
    return p;
  }();
  // `subject`'s masks at the poses, reduced as the calibration reduces them.
  std::vector<std::vector<cv::Mat>> masks_of(const BodyModel& subject) const {
    std::vector<std::vector<cv::Mat>> masks;
    for (std::size_t f = 0; f < poses.size(); ++f) {
      masks.emplace_back();
      for (const cv::Mat& m : renderer.render(subject, poses[f], 0, int(f)).masks)
        masks.back().push_back(pipeline::reduced_mask(m, kWidth));
    }
    return masks;
  }
};

const Scene& scene() {
  static const Scene s;
  return s;
}

}  // namespace

TEST_CASE("silhouette calibration: a known subject's rendered masks bring the shapes back to the subject's") {
  const Scene& sc = scene();
  const BodyModel& body = sc.body;
  const BodyModel subject = test::varied_shapes(body, 9);
  pipeline::SilhouetteScorer scorer(body, sc.cams, sc.poses, sc.masks_of(subject), kWidth);
  likelihood::ShapeFitReport report;
  const BodyModel fitted = likelihood::fit_shapes(body, scorer, likelihood::ShapeFitOptions{}, &report);
  double before = 0, after = 0;
  int parts = 0;
  for (int l = 0; l < body.link_count(); ++l) {
    if (!body.links()[std::size_t(l)].shape) continue;
    const SuperEllipsoid& t = *subject.links()[std::size_t(l)].shape;
    const double eb = test::shape_error(*body.links()[std::size_t(l)].shape, t),
                 ea = test::shape_error(*fitted.links()[std::size_t(l)].shape, t);
    MESSAGE(body.links()[std::size_t(l)].name << ": error " << 100 * eb << "% -> " << 100 * ea << "%");
    CHECK(ea <= 0.06);
    before += eb;
    after += ea;
    ++parts;
  }
  MESSAGE("mean shape error " << 100 * before / parts << "% -> " << 100 * after / parts << "%, silhouette IoU "
                              << report.iou_before << " -> " << report.iou_after << ", " << report.frames_used
                              << " frames used");
  CHECK(after < before / 3);
  CHECK(report.iou_after > report.iou_before);
  CHECK(report.frames_used == 8);
}

TEST_CASE("silhouette calibration: the scorer's ray casting agrees with the renderer's, super-ellipsoids included") {
  // A subject with flat-ended limbs and box-like parts (the golden-section path): its own
  // silhouettes, cast by the scorer, against the Embree renderer's masks of it.
  const Scene& sc = scene();
  BodyModel flat = test::varied_shapes(sc.body, 9);
  std::vector<SuperEllipsoid> shapes;
  for (int l = 0; l < flat.link_count(); ++l)
    if (flat.links()[std::size_t(l)].shape) {
      flat = flat.with_shape_exponents(l, 0.4, l % 2 ? 1.0 : 0.6);
      shapes.push_back(*flat.links()[std::size_t(l)].shape);
    }
  pipeline::SilhouetteScorer own(flat, sc.cams, sc.poses, sc.masks_of(flat), kWidth);
  std::vector<double> iou;
  own.frame_iou(shapes, iou);
  REQUIRE(iou.size() == sc.poses.size());
  for (const double v : iou) CHECK(v >= 0.995);  // only pixels whose centre grazes a surface may differ
}

TEST_CASE("silhouette calibration: incremental scores equal the whole body drawn again") {
  // A fit's calls, at random: one part stepped and then kept or put back, several parts changed at
  // once, subsets of frames, precision queries. After each, one scorer that has followed every
  // call must give exactly (the same counts) what a new scorer gives, which draws the body whole
  // (and which the test above checks against the renderer).
  const Scene& sc = scene();
  const BodyModel subject = test::varied_shapes(sc.body, 4);
  const auto masks = sc.masks_of(subject);
  std::vector<SuperEllipsoid> cur;
  for (int l = 0; l < sc.body.link_count(); ++l)
    if (sc.body.links()[std::size_t(l)].shape) cur.push_back(*sc.body.links()[std::size_t(l)].shape);
  pipeline::SilhouetteScorer inc(sc.body, sc.cams, sc.poses, masks, kWidth);
  std::mt19937 rng(11);
  auto uniform = [&](double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); };
  auto pick = [&](std::size_t n) { return std::size_t(std::uniform_int_distribution<std::size_t>(0, n - 1)(rng)); };
  int checked = 0;
  // 12 calls under the sanitizers (each draws the body whole again, 2 s there); they still take
  // every kind of call: several parts at once (ops 0, 7), new exponents (0, 11), a precision (5).
  const int ops = test::kSanitized ? 12 : 24;
  for (int op = 0; op < ops; ++op) {
    std::vector<SuperEllipsoid> cand = cur;
    const std::size_t changes = op % 7 == 0 ? 2 + pick(3) : 1;  // now and then several parts at once
    for (std::size_t k = 0; k < changes; ++k) {
      SuperEllipsoid& s = cand[pick(cand.size())];
      s.semi_axes =
          s.semi_axes.cwiseProduct(Eigen::Vector3d(uniform(0.85, 1.15), uniform(0.85, 1.15), uniform(0.85, 1.15)));
      s.centre.z() += uniform(-0.03, 0.03);
      if (op % 11 == 0) s.e1 = uniform(0.4, 1.0);  // the golden-section path too
    }
    std::vector<std::size_t> subset;
    if (op % 3 != 0)
      for (std::size_t f = 0; f < sc.poses.size(); ++f)
        if (rng() % 2) subset.push_back(f);
    std::vector<double> got, want;
    inc.per_frame(cand, subset, got);
    pipeline::SilhouetteScorer fresh(sc.body, sc.cams, sc.poses, masks, kWidth);
    fresh.per_frame(cand, subset, want);
    REQUIRE(got.size() == want.size());
    for (std::size_t k = 0; k < got.size(); ++k) CHECK(got[k] == want[k]);
    if (rng() % 2) cur = cand;  // kept, or put back
    if (op % 10 == 5) {
      const std::size_t part = pick(cur.size()), frame = pick(sc.poses.size());
      CHECK(inc.part_precision(part, frame, cand) == fresh.part_precision(part, frame, cand));
    }
    ++checked;
  }
  CHECK(checked == ops);
  std::vector<double> out;
  CHECK_THROWS_AS(inc.per_frame(std::vector<SuperEllipsoid>(cur.begin(), cur.end() - 1), {}, out), Error);
  CHECK_THROWS_AS(inc.per_frame(cur, {sc.poses.size()}, out), Error);
}

TEST_CASE("silhouette calibration: bad input is refused") {
  const Scene& sc = scene();
  const auto masks = sc.masks_of(sc.body);
  CHECK_THROWS_AS(pipeline::SilhouetteScorer(sc.body, sc.cams, std::span(sc.poses).first(2), masks, kWidth), Error);
  auto wrong = masks;
  wrong[0][0] = cv::Mat(10, 10, CV_8U, cv::Scalar(0));  // another size than the scorer's
  CHECK_THROWS_AS(pipeline::SilhouetteScorer(sc.body, sc.cams, sc.poses, wrong, kWidth), Error);
}

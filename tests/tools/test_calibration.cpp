// Subject calibration against masks (pipeline/silhouette_fit.h): a known subject rendered by the
// Embree renderer (an independent ray caster) into a rig; the silhouette fit, given the true
// poses, must bring the body's shapes back to the subject's.
#include "mocap/error.h"
#include "mocap/pipeline/render.h"
#include "mocap/pipeline/scene.h"
#include "mocap/pipeline/silhouette_fit.h"
#include "support/shape_subjects.h"
#include "support/test_paths.h"

#include <doctest/doctest.h>

using namespace mocap;

constexpr int kWidth = 320;  // the width the calibration reduces masks to
TEST_CASE("silhouette calibration: a known subject's rendered masks bring the shapes back to the subject's") {
  const BodyModel body = BodyModel::load(test::config_dir() / "body" / "default.toml");
  const BodyModel subject = test::varied_shapes(body, 9);
  const auto cams = pipeline::room_rig();
  pipeline::RenderOptions ro;
  ro.room = false;
  ro.noise_sigma = 0;
  const pipeline::SubjectRenderer renderer(cams, ro);
  std::vector<Eigen::VectorXd> poses;
  std::vector<std::vector<cv::Mat>> masks;
  for (int f = 0; f < 8; ++f) {
    poses.push_back(pipeline::walking_motion(body, 4 * f));
    masks.emplace_back();
    for (const cv::Mat& m : renderer.render(subject, poses.back(), 0, f).masks)
      masks.back().push_back(pipeline::reduced_mask(m, kWidth));
  }
  pipeline::SilhouetteScorer scorer(body, cams, poses, masks, kWidth);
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

  SUBCASE("the scorer's ray casting agrees with the renderer's, super-ellipsoids included") {
    // The subject with flat-ended limbs and a box-like torso (the golden-section path): its
    // own silhouettes, cast by the scorer, against the Embree renderer's masks of it.
    BodyModel flat = subject;
    for (int l = 0; l < flat.link_count(); ++l)
      if (flat.links()[std::size_t(l)].shape) flat = flat.with_shape_exponents(l, 0.4, l % 2 ? 1.0 : 0.6);
    std::vector<std::vector<cv::Mat>> flat_masks;
    std::vector<SuperEllipsoid> shapes;
    for (int l = 0; l < flat.link_count(); ++l)
      if (flat.links()[std::size_t(l)].shape) shapes.push_back(*flat.links()[std::size_t(l)].shape);
    for (std::size_t f = 0; f < poses.size(); ++f) {
      flat_masks.emplace_back();
      for (const cv::Mat& m : renderer.render(flat, poses[f], 0, int(f)).masks)
        flat_masks.back().push_back(pipeline::reduced_mask(m, kWidth));
    }
    pipeline::SilhouetteScorer own(flat, cams, poses, flat_masks, kWidth);
    std::vector<double> iou;
    own.frame_iou(shapes, iou);
    for (const double v : iou) CHECK(v >= 0.995);  // only pixels whose centre grazes a surface may differ
  }
  SUBCASE("bad input") {
    CHECK_THROWS_AS(pipeline::SilhouetteScorer(body, cams, std::span(poses).first(2), masks, 320), Error);
    auto wrong = masks;
    wrong[0][0] = pipeline::reduced_mask(masks[0][0], 100);  // another size than the scorer's
    CHECK_THROWS_AS(pipeline::SilhouetteScorer(body, cams, poses, wrong, 320), Error);
  }
}

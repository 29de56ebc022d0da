// Silhouette refinement of a pose ([refine], pipeline/silhouette_fit.h): a known pose rendered
// by the Embree renderer (an independent ray caster) into the room rig; the refiner, started from
// that pose perturbed, must come back towards it, and the IoU it reports must be the one the
// renderer's masks of its result give.
#include "mocap/config.h"
#include "mocap/error.h"
#include "mocap/pipeline/render.h"
#include "mocap/pipeline/run_config.h"
#include "mocap/pipeline/scene.h"
#include "mocap/pipeline/silhouette_fit.h"
#include "support/clean_masks.h"
#include "support/test_paths.h"

#include <doctest/doctest.h>

#include <fstream>
#include <random>

using namespace mocap;

namespace {

struct Scene {
  BodyModel body = BodyModel::load(test::config_dir() / "body" / "default.toml");
  std::vector<Camera> cams = pipeline::room_rig();
  pipeline::SubjectRenderer renderer{cams, test::clean_masks()};
};

const Scene& scene() {
  static const Scene s;
  return s;
}

// The IoU of two sets of masks, summed over the cameras, at the refiner's reduced size.
double reduced_iou(const std::vector<cv::Mat>& a, const std::vector<cv::Mat>& b, int width) {
  double inter = 0, uni = 0;
  for (std::size_t c = 0; c < a.size(); ++c) {
    const cv::Mat ra = pipeline::reduced_mask(a[c], width), rb = pipeline::reduced_mask(b[c], width);
    for (int y = 0; y < ra.rows; ++y)
      for (int x = 0; x < ra.cols; ++x) {
        const bool p = ra.at<std::uint8_t>(y, x) != 0, q = rb.at<std::uint8_t>(y, x) != 0;
        inter += p && q;
        uni += p || q;
      }
  }
  return uni > 0 ? inter / uni : 0.0;
}

double mean_joint_error(const BodyModel& body, const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  const JointPositions ja = body.joint_positions(a), jb = body.joint_positions(b);
  double sum = 0;
  for (std::size_t j = 0; j < ja.size(); ++j) sum += (ja[j] - jb[j]).norm();
  return sum / double(ja.size());
}

// The true pose with every rotational DoF moved by up to `deg` and the root by up to `m`.
Eigen::VectorXd perturbed(const BodyModel& body, const Eigen::VectorXd& q, double deg, double m, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::VectorXd p = q;
  for (int d = 0; d < body.dof_count(); ++d)
    p[d] += u(rng) * (body.dofs()[std::size_t(d)].rotational() ? deg * 3.14159265358979323846 / 180.0 : m);
  return body.clamp(p);
}

}  // namespace

TEST_CASE("silhouette refinement: a perturbed pose comes back towards the rendered one") {
  const Scene& sc = scene();
  pipeline::PoseRefineOptions o;
  o.enabled = true;
  const pipeline::PoseRefiner refiner(sc.body, sc.cams, o);
  double before = 0, after = 0;
  for (int f = 0; f < 4; ++f) {
    const Eigen::VectorXd truth = pipeline::walking_motion(sc.body, 6 * f);
    const std::vector<cv::Mat> masks = sc.renderer.render(sc.body, truth, 0, f).masks;
    const Eigen::VectorXd start = perturbed(sc.body, truth, 6.0, 0.03, unsigned(f + 1));
    const pipeline::PoseRefiner::Result r = refiner.refine(start, masks);
    CAPTURE(f);
    CHECK(sc.body.within_limits(r.pose));
    CHECK(r.iou_after > r.iou_before);
    CHECK(r.moves > 0);
    // The IoU it reports is the one the renderer's masks of the start and of its result give.
    CHECK(
        r.iou_before ==
        doctest::Approx(reduced_iou(sc.renderer.render(sc.body, start, 0, f).masks, masks, o.max_width)).epsilon(0.01));
    CHECK(r.iou_after ==
          doctest::Approx(reduced_iou(sc.renderer.render(sc.body, r.pose, 0, f).masks, masks, o.max_width))
              .epsilon(0.01));
    before += mean_joint_error(sc.body, start, truth);
    after += mean_joint_error(sc.body, r.pose, truth);
  }
  MESSAGE("mean joint error " << 1000 * before / 4 << " mm -> " << 1000 * after / 4 << " mm");
  CHECK(after < 0.6 * before);
}

TEST_CASE("silhouette refinement: the true pose stays where it is") {
  // At the pose the masks were rendered from, no step of the search can raise the IoU by much:
  // the refiner may move it by less than its smallest steps' worth.
  const Scene& sc = scene();
  pipeline::PoseRefineOptions o;
  const pipeline::PoseRefiner refiner(sc.body, sc.cams, o);
  const Eigen::VectorXd truth = pipeline::walking_motion(sc.body, 10);
  const pipeline::PoseRefiner::Result r = refiner.refine(truth, sc.renderer.render(sc.body, truth, 0, 0).masks);
  CHECK(r.iou_before > 0.97);
  CHECK(r.iou_after >= r.iou_before);
  CHECK(mean_joint_error(sc.body, r.pose, truth) < 0.01);
}

TEST_CASE("silhouette refinement: a camera without a mask sits out; bad masks are refused") {
  const Scene& sc = scene();
  const pipeline::PoseRefiner refiner(sc.body, sc.cams, {});
  const Eigen::VectorXd truth = pipeline::walking_motion(sc.body, 0);
  std::vector<cv::Mat> masks = sc.renderer.render(sc.body, truth, 0, 0).masks;
  masks[1] = cv::Mat();
  const pipeline::PoseRefiner::Result r = refiner.refine(truth, masks);
  CHECK(r.iou_before > 0.97);
  std::vector<cv::Mat> fewer(masks.begin(), masks.end() - 1);
  CHECK_THROWS_AS(refiner.refine(truth, fewer), Error);
  masks[0] = cv::Mat(10, 10, CV_8U, cv::Scalar(0));
  CHECK_THROWS_AS(refiner.refine(truth, masks), Error);
  CHECK_THROWS_AS(refiner.refine(Eigen::VectorXd::Zero(3), masks), Error);
  // No camera with a mask: nothing to refine against, the pose comes back clamped.
  const std::vector<cv::Mat> none(sc.cams.size());
  CHECK(refiner.refine(truth, none).pose.isApprox(sc.body.clamp(truth)));
}

TEST_CASE("silhouette refinement: [refine] keys are checked") {
  const auto dir = test::scratch_dir("pose_refine_config");
  auto config = [&](const std::string& refine) {
    const auto file = dir / "run.toml";
    std::ofstream(file) << "[filter]\ntype = \"apf\"\n[refine]\n" << refine << "\n";
    return file;
  };
  const pipeline::RunConfig rc = pipeline::read_run_config(config("pose = true\nrounds = 2\nstep_deg = 3.0"));
  CHECK(rc.refine.enabled);
  CHECK(rc.refine.rounds == 2);
  CHECK(rc.refine.step_deg == 3.0);
  CHECK(!pipeline::read_run_config(config("")).refine.enabled);
  CHECK_THROWS_AS(pipeline::read_run_config(config("pose = \"yes\"")), Error);
  CHECK_THROWS_AS(pipeline::read_run_config(config("rounds = 0")), Error);
  CHECK_THROWS_AS(pipeline::read_run_config(config("max_width = 100000")), Error);
}

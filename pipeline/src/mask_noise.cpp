#include "mocap/pipeline/mask_noise.h"

#include "mocap/config.h"
#include "mocap/error.h"
#include "mocap/rng.h"

#include <Eigen/Geometry>
#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <numbers>

namespace mocap::pipeline {

MaskNoise MaskNoise::from_config(const Config& t) {
  MaskNoise n;
  n.holes_per_mpx = t.get_in_range("holes_per_mpx", n.holes_per_mpx, 0.0, 1e6);
  n.hole_radius_px = t.get_in_range("hole_radius_px", n.hole_radius_px, 0.0, 100.0);
  n.blobs_per_frame = t.get_in_range("blobs_per_frame", n.blobs_per_frame, 0.0, 1000.0);
  n.blob_radius_px = t.get_in_range("blob_radius_px", n.blob_radius_px, 0.0, 200.0);
  n.jitter_px = t.get_in_range("jitter_px", n.jitter_px, 0.0, 20.0);
  n.drop = t.get_in_range("drop", n.drop, 0.0, 1.0);
  n.calib_rotation_deg = t.get_in_range("calib_rotation_deg", n.calib_rotation_deg, 0.0, 10.0);
  n.calib_translation_m = t.get_in_range("calib_translation_m", n.calib_translation_m, 0.0, 1.0);
  return n;
}

MaskNoise MaskNoise::none() {
  MaskNoise n;
  n.holes_per_mpx = n.blobs_per_frame = n.jitter_px = n.drop = n.calib_rotation_deg = n.calib_translation_m = 0;
  return n;
}

void MaskNoise::validate() const {
  const double v[] = {holes_per_mpx, hole_radius_px,     blobs_per_frame,    blob_radius_px,
                      jitter_px,     calib_rotation_deg, calib_translation_m};
  for (double x : v)
    if (!(x >= 0) || !std::isfinite(x)) throw Error("mask noise: every amount must be a finite number >= 0");
  if (!(drop >= 0 && drop <= 1)) throw Error(fmt::format("mask noise: drop {} must lie in [0, 1]", drop));
}

namespace {
// A Poisson count with mean `mean` (Knuth's method; means here are small).
int poisson(Rng& rng, double mean) {
  if (mean <= 0) return 0;
  const double l = std::exp(-std::min(mean, 500.0));
  int k = 0;
  double p = 1;
  do {
    ++k;
    p *= rng.uniform();
  } while (p > l && k < 100000);
  return k - 1;
}
}  // namespace

cv::Mat MaskNoise::apply(const cv::Mat& clean, std::uint64_t seed, int camera, int frame) const {
  validate();
  Rng rng(seed, std::uint64_t(frame), rng_stage(RngStep::User, 10), std::uint64_t(camera));
  if (drop > 0 && rng.uniform() < drop) return {};
  cv::Mat m = clean != 0;
  // Boundary jitter: grow or shrink the silhouette by a smoothly varying amount, chosen per
  // pixel from a coarse random field (so the boundary wanders rather than flickers).
  if (jitter_px > 0) {
    const int r = int(std::ceil(jitter_px));
    cv::Mat grown, shrunk;
    const cv::Mat k = cv::getStructuringElement(cv::MORPH_ELLIPSE, {2 * r + 1, 2 * r + 1});
    cv::dilate(m, grown, k);
    cv::erode(m, shrunk, k);
    cv::Mat field(std::max(2, m.rows / 16), std::max(2, m.cols / 16), CV_32F);
    for (int y = 0; y < field.rows; ++y)
      for (int x = 0; x < field.cols; ++x) field.at<float>(y, x) = float(rng.uniform());
    cv::resize(field, field, m.size(), 0, 0, cv::INTER_LINEAR);
    const cv::Mat out_side = field > 0.65f, in_side = field < 0.35f;
    grown.copyTo(m, out_side);
    shrunk.copyTo(m, in_side);
  }
  // Holes in the foreground.
  const double fg = double(cv::countNonZero(m));
  const int holes = poisson(rng, holes_per_mpx * fg / 1e6);
  std::vector<cv::Point> fg_points;
  if (holes > 0) cv::findNonZero(m, fg_points);
  for (int h = 0; h < holes && !fg_points.empty(); ++h) {
    const cv::Point c = fg_points[std::size_t(rng.below(fg_points.size()))];
    cv::circle(m, c, std::max(1, int(std::lround(hole_radius_px * (0.5 + rng.uniform())))), 0, cv::FILLED);
  }
  // Spurious blobs anywhere in the image.
  const int blobs = poisson(rng, blobs_per_frame);
  for (int b = 0; b < blobs; ++b) {
    const cv::Point c(int(rng.below(std::uint64_t(m.cols))), int(rng.below(std::uint64_t(m.rows))));
    const cv::Size axes(std::max(1, int(blob_radius_px * (0.5 + rng.uniform()))),
                        std::max(1, int(blob_radius_px * (0.5 + rng.uniform()))));
    cv::ellipse(m, c, axes, 180 * rng.uniform(), 0, 360, 255, cv::FILLED);
  }
  return m;
}

Camera MaskNoise::miscalibrate(const Camera& truth, std::uint64_t seed, int camera) const {
  validate();
  Rng rng(seed, 0, rng_stage(RngStep::User, 11), std::uint64_t(camera));
  Camera c = truth;
  const Eigen::Vector3d axis = Eigen::Vector3d(rng.normal(), rng.normal(), rng.normal()).normalized();
  const double angle = calib_rotation_deg * std::numbers::pi / 180 * (2 * rng.uniform() - 1);
  const Eigen::Vector3d dir = Eigen::Vector3d(rng.normal(), rng.normal(), rng.normal()).normalized();
  const double shift = calib_translation_m * rng.uniform();
  // Turn the camera about its own centre and move that centre.
  const Eigen::Vector3d C = truth.centre() + shift * dir;
  c.R = Eigen::AngleAxisd(angle, axis).toRotationMatrix() * truth.R;
  c.T = -c.R * C;
  return c;
}

}  // namespace mocap::pipeline

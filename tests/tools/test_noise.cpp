// The mask noise model: seeded, each kind doing what it says, and nothing when switched off.
#include "mocap/pipeline/mask_noise.h"
#include "mocap/config.h"
#include "mocap/error.h"

#include <doctest/doctest.h>
#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>

using namespace mocap;
using pipeline::MaskNoise;

namespace {
cv::Mat person() {
  cv::Mat m(480, 640, CV_8U, cv::Scalar(0));
  cv::rectangle(m, cv::Rect(280, 100, 80, 300), 255, cv::FILLED);
  cv::circle(m, {320, 80}, 25, 255, cv::FILLED);
  return m;
}
bool same(const cv::Mat& a, const cv::Mat& b) { return a.size() == b.size() && cv::countNonZero(a != b) == 0; }
}  // namespace

TEST_CASE("same seed, same bytes; another frame or camera, other noise; none() changes nothing") {
  const MaskNoise n;
  const cv::Mat p = person();
  CHECK(same(n.apply(p, 7, 1, 3), n.apply(p, 7, 1, 3)));
  CHECK_FALSE(same(n.apply(p, 7, 1, 3), n.apply(p, 7, 1, 4)));
  CHECK_FALSE(same(n.apply(p, 7, 1, 3), n.apply(p, 7, 2, 3)));
  CHECK(same(MaskNoise::none().apply(p, 7, 1, 3), p));
}

TEST_CASE("each kind of noise does what it says") {
  const cv::Mat p = person();
  MaskNoise holes = MaskNoise::none();
  holes.holes_per_mpx = 2e4;  // ~600 holes in ~30k foreground pixels
  const cv::Mat h = holes.apply(p, 1, 0, 0);
  CHECK(cv::countNonZero(h) < cv::countNonZero(p) * 0.9);
  CHECK(cv::countNonZero(h & ~p) == 0);  // holes only remove

  MaskNoise blobs = MaskNoise::none();
  blobs.blobs_per_frame = 20;
  const cv::Mat b = blobs.apply(p, 2, 0, 0);
  cv::Mat labels;
  const int parts = cv::connectedComponents(b, labels) - 1;
  CHECK(parts > 8);
  CHECK(cv::countNonZero(p & ~b) == 0);  // blobs only add

  MaskNoise jitter = MaskNoise::none();
  jitter.jitter_px = 2;
  const cv::Mat j = jitter.apply(p, 3, 0, 0);
  cv::Mat dist_in, dist_out;
  cv::distanceTransform(p, dist_in, cv::DIST_L2, 3);
  cv::distanceTransform(~p, dist_out, cv::DIST_L2, 3);
  int changed = 0, far = 0;
  for (int y = 0; y < p.rows; ++y)
    for (int x = 0; x < p.cols; ++x)
      if (j.at<std::uint8_t>(y, x) != p.at<std::uint8_t>(y, x)) {
        ++changed;
        far += std::max(dist_in.at<float>(y, x), dist_out.at<float>(y, x)) > 3.5f;
      }
  CHECK(changed > 100);
  CHECK(far == 0);  // only the boundary moves

  MaskNoise drop = MaskNoise::none();
  drop.drop = 0.3;
  int dropped = 0;
  for (int f = 0; f < 2000; ++f) dropped += drop.apply(p, 4, 0, f).empty();
  CHECK(dropped == doctest::Approx(600).epsilon(0.12));
}

TEST_CASE("calibration error within its bounds") {
  MaskNoise n = MaskNoise::none();
  n.calib_rotation_deg = 0.5;
  n.calib_translation_m = 0.01;
  Camera c = look_at("C", {2.5, 2.2, 2.5}, {0, 0, 0.9}, 584, 640, 480);
  for (int k = 0; k < 20; ++k) {
    const Camera e = n.miscalibrate(c, 9, k);
    const double angle = Eigen::AngleAxisd(e.R * c.R.transpose()).angle() * 180 / 3.141592653589793;
    CHECK(angle <= 0.5 + 1e-9);
    CHECK((e.centre() - c.centre()).norm() <= 0.01 + 1e-12);
    CHECK((e.R * e.R.transpose() - Eigen::Matrix3d::Identity()).norm() < 1e-12);
  }
  CHECK((n.miscalibrate(c, 9, 1).R - n.miscalibrate(c, 9, 1).R).norm() == 0);
}

TEST_CASE("bad noise settings name the key") {
  CHECK_THROWS_WITH_AS(MaskNoise::from_config(Config::parse("drop = 2.0", "noise.toml")),
                       doctest::Contains("noise.toml:1:8: key 'drop': value 2 is out of range [0, 1]"), Error);
  CHECK_THROWS_WITH_AS(MaskNoise::from_config(Config::parse("jitter_px = -1", "noise.toml")),
                       doctest::Contains("key 'jitter_px'"), Error);
}

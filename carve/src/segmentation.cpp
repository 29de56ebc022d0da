#include "mocap/carve/segmentation.h"

#include "mocap/config.h"
#include "mocap/error.h"

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

namespace mocap::carve {

SegmentationOptions SegmentationOptions::from_config(const Config& t) {
  SegmentationOptions o;
  o.history = int(t.get_in_range("history", std::int64_t(o.history), 1, 100000));
  o.var_threshold = t.get_in_range("var_threshold", o.var_threshold, 0.1, 1000.0);
  o.suppress_shadows = t.get<bool>("suppress_shadows", o.suppress_shadows);
  o.learning_rate = t.get_in_range("learning_rate", o.learning_rate, -1.0, 1.0);
  o.open_radius = int(t.get_in_range("open_radius", std::int64_t(o.open_radius), 0, 50));
  o.close_radius = int(t.get_in_range("close_radius", std::int64_t(o.close_radius), 0, 50));
  o.min_blob_area = int(t.get_in_range("min_blob_area", std::int64_t(o.min_blob_area), 0, 1000000));
  o.clip_samples = int(t.get_in_range("clip_samples", std::int64_t(o.clip_samples), 3, 1000));
  o.clip_threshold = t.get_in_range("clip_threshold", o.clip_threshold, 1.0, 254.0);
  return o;
}

void SegmentationOptions::validate() const {
  if (history < 1) throw Error("segmentation: history must be >= 1");
  if (!(var_threshold > 0)) throw Error("segmentation: var_threshold must be > 0");
  if (learning_rate != -1.0 && !(learning_rate >= 0 && learning_rate <= 1))
    throw Error("segmentation: learning_rate must be -1 (automatic) or lie in [0, 1]");
  if (open_radius < 0 || close_radius < 0 || min_blob_area < 0)
    throw Error("segmentation: radii and areas must be >= 0");
}

Segmenter::Segmenter(SegmentationOptions options) : options_(options) {
  options_.validate();
  model_ = cv::createBackgroundSubtractorMOG2(options_.history, options_.var_threshold, true);
}

void Segmenter::train(const std::vector<cv::Mat>& background) {
  for (const auto& b : background) {
    if (size_.area() == 0) size_ = b.size();
    if (b.size() != size_) throw Error("segmentation: background frames differ in size");
    cv::Mat ignored;
    model_->apply(b, ignored, -1.0);
  }
}

void Segmenter::train_from_clip(const std::vector<cv::Mat>& samples) {
  if (samples.empty()) throw Error("segmentation: no frames to learn the background from");
  median_ = median_image(samples);
  size_ = median_.size();
}

cv::Mat median_image(const std::vector<cv::Mat>& images) {
  const cv::Size size = images.front().size();
  for (const auto& m : images)
    if (m.size() != size || m.type() != CV_8UC1) throw Error("segmentation: clip frames differ in size or type");
  cv::Mat out(size, CV_8UC1);
  const std::size_t n = images.size();
  std::vector<const std::uint8_t*> rows(n);
  for (int y = 0; y < size.height; ++y) {
    for (std::size_t k = 0; k < n; ++k) rows[k] = images[k].ptr<std::uint8_t>(y);
    std::uint8_t* o = out.ptr<std::uint8_t>(y);
    for (int x = 0; x < size.width; ++x) {
      // A histogram of 256 bins is cheaper than sorting for the few dozen samples here.
      int hist[256] = {};
      for (std::size_t k = 0; k < n; ++k) ++hist[rows[k][x]];
      const int half = int((n - 1) / 2) + 1;
      int v = 0, seen = hist[0];
      while (seen < half) seen += hist[++v];
      o[x] = std::uint8_t(v);
    }
  }
  return out;
}

cv::Mat Segmenter::apply(const cv::Mat& image) {
  if (size_.area() == 0) size_ = image.size();
  if (image.size() != size_)
    throw Error(fmt::format("segmentation: image is {}x{}, the background model {}x{}", image.cols, image.rows,
                            size_.width, size_.height));
  if (!median_.empty()) {
    cv::Mat diff;
    cv::absdiff(image, median_, diff);
    return clean_mask(diff > options_.clip_threshold, options_);
  }
  cv::Mat raw;
  model_->apply(image, raw, options_.learning_rate);
  // MOG2 writes 255 for foreground and 127 for shadow.
  cv::Mat fg = options_.suppress_shadows ? (raw == 255) : (raw > 0);
  return clean_mask(fg, options_);
}

cv::Mat clean_mask(const cv::Mat& mask, const SegmentationOptions& o) {
  cv::Mat m = mask != 0;
  if (o.open_radius > 0)
    cv::morphologyEx(m, m, cv::MORPH_OPEN,
                     cv::getStructuringElement(cv::MORPH_ELLIPSE, {2 * o.open_radius + 1, 2 * o.open_radius + 1}));
  if (o.close_radius > 0)
    cv::morphologyEx(m, m, cv::MORPH_CLOSE,
                     cv::getStructuringElement(cv::MORPH_ELLIPSE, {2 * o.close_radius + 1, 2 * o.close_radius + 1}));
  if (o.min_blob_area > 0) {
    cv::Mat labels, stats, centroids;
    const int n = cv::connectedComponentsWithStats(m, labels, stats, centroids, 8, CV_32S);
    for (int l = 1; l < n; ++l)
      if (stats.at<int>(l, cv::CC_STAT_AREA) < o.min_blob_area) m.setTo(0, labels == l);
  }
  return m;
}

}  // namespace mocap::carve

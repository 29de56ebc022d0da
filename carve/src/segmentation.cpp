#include "mocap/carve/segmentation.h"

#include "mocap/config.h"
#include "mocap/error.h"

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>
#include <opencv2/photo.hpp>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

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
  o.clip_low_threshold = t.get_in_range("clip_low_threshold", o.clip_low_threshold, 1.0, 254.0);
  o.fill_holes = int(t.get_in_range("fill_holes", std::int64_t(o.fill_holes), 0, 100000000));
  o.refine = int(t.get_in_range("refine", std::int64_t(o.refine), 0, 10));
  o.refine_widen = t.get_in_range("refine_widen", o.refine_widen, 0.0, 0.5);
  o.refine_min_share = t.get_in_range("refine_min_share", o.refine_min_share, 0.0, 1.0);
  o.refine_agree = t.get_in_range("refine_agree", o.refine_agree, 0.0, 255.0);
  o.refine_fallback_share = t.get_in_range("refine_fallback_share", o.refine_fallback_share, 0.0, 1.0);
  return o;
}

void SegmentationOptions::validate() const {
  if (history < 1) throw Error("segmentation: history must be >= 1");
  if (!(var_threshold > 0)) throw Error("segmentation: var_threshold must be > 0");
  if (learning_rate != -1.0 && !(learning_rate >= 0 && learning_rate <= 1))
    throw Error("segmentation: learning_rate must be -1 (automatic) or lie in [0, 1]");
  if (open_radius < 0 || close_radius < 0 || min_blob_area < 0)
    throw Error("segmentation: radii and areas must be >= 0");
  if (!(clip_low_threshold <= clip_threshold))
    throw Error(fmt::format("segmentation: clip_low_threshold ({}) must not exceed clip_threshold ({})",
                            clip_low_threshold, clip_threshold));
  if (fill_holes < 0) throw Error("segmentation: fill_holes must be >= 0");
  if (refine < 0) throw Error("segmentation: refine must be >= 0");
  if (!(refine_widen >= 0 && refine_widen <= 0.5)) throw Error("segmentation: refine_widen must lie in [0, 0.5]");
  if (!(refine_min_share >= 0 && refine_min_share <= 1) || !(refine_fallback_share >= 0 && refine_fallback_share <= 1))
    throw Error("segmentation: refine_min_share and refine_fallback_share must lie in [0, 1]");
  if (!(refine_agree >= 0)) throw Error("segmentation: refine_agree must be >= 0");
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

void Segmenter::set_clip_background(const cv::Mat& background) {
  if (background.empty() || (background.type() != CV_8UC1 && background.type() != CV_8UC3))
    throw Error("segmentation: a clip background must be an 8-bit grey or colour image");
  median_ = background.clone();
  size_ = median_.size();
}

namespace {

// Sets m's pixels to `value` where pick[label] is set (labels from cv::connectedComponents).
void set_where(cv::Mat& m, const cv::Mat& labels, const std::vector<std::uint8_t>& pick, std::uint8_t value) {
  for (int y = 0; y < m.rows; ++y) {
    const int* lab = labels.ptr<int>(y);
    std::uint8_t* p = m.ptr<std::uint8_t>(y);
    for (int x = 0; x < m.cols; ++x)
      if (pick[std::size_t(lab[x])]) p[x] = value;
  }
}

cv::Mat median_grey(const std::vector<cv::Mat>& images) {
  const cv::Size size = images.front().size();
  cv::Mat out(size, CV_8UC1);
  const std::size_t n = images.size();
  const std::size_t lower_middle = (n - 1) / 2;
  tbb::parallel_for(tbb::blocked_range<int>(0, size.height), [&](const tbb::blocked_range<int>& r) {
    std::vector<const std::uint8_t*> rows(n);
    std::vector<std::uint8_t> v(n);
    for (int y = r.begin(); y < r.end(); ++y) {
      for (std::size_t k = 0; k < n; ++k) rows[k] = images[k].ptr<std::uint8_t>(y);
      std::uint8_t* o = out.ptr<std::uint8_t>(y);
      for (int x = 0; x < size.width; ++x) {
        for (std::size_t k = 0; k < n; ++k) v[k] = rows[k][x];
        std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(lower_middle), v.end());
        o[x] = v[lower_middle];
      }
    }
  });
  return out;
}

}  // namespace

cv::Mat median_image(const std::vector<cv::Mat>& images) {
  if (images.empty()) throw Error("segmentation: no frames to take the median of");
  const cv::Size size = images.front().size();
  const int type = images.front().type();
  if (type != CV_8UC1 && type != CV_8UC3) throw Error("segmentation: clip frames must be 8-bit grey or colour");
  for (const auto& m : images)
    if (m.size() != size || m.type() != type) throw Error("segmentation: clip frames differ in size or type");
  if (type == CV_8UC1) return median_grey(images);
  std::vector<cv::Mat> channel[3];
  for (const auto& m : images) {
    std::vector<cv::Mat> split;
    cv::split(m, split);
    for (int c = 0; c < 3; ++c) channel[c].push_back(std::move(split[std::size_t(c)]));
  }
  std::vector<cv::Mat> med;
  for (auto& c : channel) med.push_back(median_grey(c));
  cv::Mat out;
  cv::merge(med, out);
  return out;
}

cv::Mat refined_background(const std::vector<cv::Mat>& images, const std::vector<cv::Mat>& exclude, int min_samples,
                           cv::Mat* unknown, double agree, const std::vector<cv::Mat>* fallback,
                           int fallback_min_samples) {
  if (images.empty()) throw Error("segmentation: no frames to estimate the background from");
  if (exclude.size() != images.size())
    throw Error(fmt::format("segmentation: {} frames but {} exclusion masks", images.size(), exclude.size()));
  if (fallback && fallback->size() != images.size())
    throw Error(
        fmt::format("segmentation: {} frames but {} fallback exclusion masks", images.size(), fallback->size()));
  if (min_samples < 1 || fallback_min_samples < 1) throw Error("segmentation: min_samples must be at least 1");
  if (!(agree >= 0)) throw Error("segmentation: the agreement of a background's frames must be >= 0");
  const cv::Size size = images.front().size();
  const int type = images.front().type(), ch = images.front().channels();
  if (type != CV_8UC1 && type != CV_8UC3) throw Error("segmentation: clip frames must be 8-bit grey or colour");
  for (std::size_t k = 0; k < images.size(); ++k) {
    if (images[k].size() != size || images[k].type() != type)
      throw Error("segmentation: clip frames differ in size or type");
    if (exclude[k].size() != size || exclude[k].type() != CV_8UC1)
      throw Error(fmt::format("segmentation: exclusion mask {} is not an 8-bit mask of the frames' size", k));
    if (fallback && ((*fallback)[k].size() != size || (*fallback)[k].type() != CV_8UC1))
      throw Error(fmt::format("segmentation: fallback exclusion mask {} is not an 8-bit mask of the frames' size", k));
  }
  const std::size_t n = images.size();
  cv::Mat out(size, type), missing(size, CV_8UC1, cv::Scalar(0));
  const int span = int(std::floor(agree * ch));  // in sums of the channels
  tbb::parallel_for(tbb::blocked_range<int>(0, size.height), [&](const tbb::blocked_range<int>& r) {
    std::vector<std::uint8_t> v[3];
    for (auto& c : v) c.reserve(n);
    std::vector<std::pair<int, const std::uint8_t*>> free;  // (the channels' sum, the pixel)
    free.reserve(n);
    // Pixel (x, y)'s background from the frames `ex` leaves it free in (their largest group
    // within `agree`) into o; false when fewer than `least` count.
    auto estimate = [&](const std::vector<cv::Mat>& ex, int least, int x, int y, std::uint8_t* o) {
      free.clear();
      for (std::size_t k = 0; k < n; ++k) {
        if (ex[k].ptr<std::uint8_t>(y)[x]) continue;
        const std::uint8_t* p = images[k].ptr<std::uint8_t>(y) + x * ch;
        int sum = 0;
        for (int c = 0; c < ch; ++c) sum += p[c];
        free.emplace_back(sum, p);
      }
      std::size_t from = 0, to = free.size();
      if (span > 0 && free.size() > 1) {
        // The largest group within `agree` levels (the first of equal ones, in brightness).
        std::sort(free.begin(), free.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
        std::size_t best = 0;
        for (std::size_t i = 0, j = 0; j < free.size(); ++j) {
          while (free[j].first - free[i].first > span) ++i;
          if (j + 1 - i > best) best = j + 1 - i, from = i, to = j + 1;
        }
      }
      if (int(to - from) < least) return false;
      for (int c = 0; c < ch; ++c) {
        v[c].clear();
        for (std::size_t k = from; k < to; ++k) v[c].push_back(free[k].second[c]);
        const auto mid = v[c].begin() + std::ptrdiff_t((v[c].size() - 1) / 2);  // the lower middle
        std::nth_element(v[c].begin(), mid, v[c].end());
        o[c] = *mid;
      }
      return true;
    };
    for (int y = r.begin(); y < r.end(); ++y) {
      std::uint8_t* o = out.ptr<std::uint8_t>(y);
      for (int x = 0; x < size.width; ++x) {
        if (estimate(exclude, min_samples, x, y, o + x * ch) ||
            (fallback && estimate(*fallback, fallback_min_samples, x, y, o + x * ch)))
          continue;
        missing.ptr<std::uint8_t>(y)[x] = 255;
        for (int c = 0; c < ch; ++c) o[x * ch + c] = 0;
      }
    }
  });
  if (cv::countNonZero(missing) > 0) {
    if (cv::countNonZero(missing) == size.area())
      throw Error("segmentation: every pixel is excluded in too many frames to estimate the background");
    // Filled from the known background around it, radius 5 pixels (Telea's fast marching).
    cv::Mat filled;
    cv::inpaint(out, missing, filled, 5, cv::INPAINT_TELEA);
    filled.copyTo(out, missing);
  }
  if (unknown) *unknown = missing;
  return out;
}

cv::Mat clip_foreground(const cv::Mat& image, const cv::Mat& background, const SegmentationOptions& o) {
  if (image.size() != background.size() || image.type() != background.type())
    throw Error(fmt::format("segmentation: image is {}x{} with {} channel(s), the clip's background {}x{} with {}",
                            image.cols, image.rows, image.channels(), background.cols, background.rows,
                            background.channels()));
  const int ch = image.channels();
  // The largest channel difference, then 2: a seed (strong difference), 1: foreground if
  // connected to a seed, 0: background.
  cv::Mat diff, d;
  cv::absdiff(image, background, diff);
  if (ch == 1) d = diff;
  else {
    std::vector<cv::Mat> c;
    cv::split(diff, c);
    cv::max(c[0], c[1], d);
    cv::max(d, c[2], d);
  }
  cv::Mat level = (d > o.clip_low_threshold) / 255 + (d > o.clip_threshold) / 255;
  if (ch == 3 && o.suppress_shadows)
    for (int y = 0; y < image.rows; ++y) {
      const std::uint8_t* a = image.ptr<std::uint8_t>(y);
      const std::uint8_t* b = background.ptr<std::uint8_t>(y);
      std::uint8_t* l = level.ptr<std::uint8_t>(y);
      for (int x = 0; x < image.cols; ++x) {
        if (!l[x]) continue;
        // A shadow: the background darkened, its chromaticity kept.
        const std::uint8_t* p = a + 3 * x;
        const std::uint8_t* q = b + 3 * x;
        const double sa = double(p[0]) + p[1] + p[2] + 1.0, sb = double(q[0]) + q[1] + q[2] + 1.0;
        const double ratio = sa / sb;
        if (!(ratio > 0.45 && ratio < 0.95)) continue;
        double chroma = 0;
        for (int c = 0; c < 3; ++c) chroma = std::max(chroma, std::abs(p[c] / sa - q[c] / sb));
        if (chroma < 0.02) l[x] = 0;
      }
    }
  cv::Mat labels;
  const int n = cv::connectedComponents(level > 0, labels, 8, CV_32S);
  std::vector<std::uint8_t> seeded(std::size_t(n), 0);
  for (int y = 0; y < image.rows; ++y) {
    const std::uint8_t* l = level.ptr<std::uint8_t>(y);
    const int* lab = labels.ptr<int>(y);
    for (int x = 0; x < image.cols; ++x)
      if (l[x] == 2) seeded[std::size_t(lab[x])] = 1;
  }
  seeded[0] = 0;
  cv::Mat out(image.size(), CV_8UC1, cv::Scalar(0));
  set_where(out, labels, seeded, 255);
  return out;
}

cv::Mat fill_small_holes(const cv::Mat& mask, int max_area) {
  cv::Mat m = mask != 0;
  if (max_area <= 0) return m;
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(m == 0, labels, stats, centroids, 4, CV_32S);
  std::vector<std::uint8_t> fill(std::size_t(n), 0);
  for (int l = 1; l < n; ++l) {
    const int x = stats.at<int>(l, cv::CC_STAT_LEFT), y = stats.at<int>(l, cv::CC_STAT_TOP);
    const int w = stats.at<int>(l, cv::CC_STAT_WIDTH), h = stats.at<int>(l, cv::CC_STAT_HEIGHT);
    const bool border = x == 0 || y == 0 || x + w == m.cols || y + h == m.rows;
    fill[std::size_t(l)] = !border && stats.at<int>(l, cv::CC_STAT_AREA) < max_area;
  }
  set_where(m, labels, fill, 255);
  return m;
}

cv::Mat Segmenter::apply(const cv::Mat& image) {
  if (size_.area() == 0) size_ = image.size();
  if (image.size() != size_)
    throw Error(fmt::format("segmentation: image is {}x{}, the background model {}x{}", image.cols, image.rows,
                            size_.width, size_.height));
  if (!median_.empty())
    return fill_small_holes(clean_mask(clip_foreground(image, median_, options_), options_), options_.fill_holes);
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
    std::vector<std::uint8_t> drop(std::size_t(n), 0);
    bool any = false;
    for (int l = 1; l < n; ++l) any |= drop[std::size_t(l)] = stats.at<int>(l, cv::CC_STAT_AREA) < o.min_blob_area;
    if (any) set_where(m, labels, drop, 0);
  }
  return m;
}

}  // namespace mocap::carve

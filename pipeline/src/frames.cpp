#include "mocap/pipeline/frames.h"

#include "mocap/error.h"
#include "mocap/pipeline/video.h"

#include <tbb/parallel_for.h>

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

#include <chrono>

namespace mocap::pipeline {

namespace {
using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }
}  // namespace

cv::Mat read_image(const std::filesystem::path& file, int width, int height, bool colour) {
  if (!std::filesystem::exists(file)) throw Error(fmt::format("{}: image not found", file.string()));
  cv::Mat img;
  try {
    img = cv::imread(file.string(), colour ? cv::IMREAD_COLOR : cv::IMREAD_GRAYSCALE);
  } catch (const cv::Exception& e) {
    throw Error(fmt::format("{}: cannot decode the image: {}", file.string(), e.msg));
  }
  if (img.empty())
    throw Error(fmt::format("{}: cannot decode the image (unreadable, truncated or not an image)", file.string()));
  if ((width > 0 && img.cols != width) || (height > 0 && img.rows != height))
    throw Error(
        fmt::format("{}: image is {}x{} but its camera is {}x{}", file.string(), img.cols, img.rows, width, height));
  return img;
}

cv::Mat read_mask(const std::filesystem::path& file, int width, int height) {
  cv::Mat m = read_image(file, width, height, false);
  return m != 0;
}

DatasetFrames::DatasetFrames(const Dataset& dataset) : ds_(dataset) {
  for (const auto& dc : ds_.cameras)
    videos_.push_back(dc.video && !dc.masks ? std::make_unique<VideoReader>(*dc.video) : nullptr);
}

DatasetFrames::~DatasetFrames() = default;

void DatasetFrames::read(int f, FrameInput& in, Logger& log) {
  in.frame = f;
  const std::size_t n = ds_.cameras.size();
  in.images.assign(n, cv::Mat());
  in.masks.assign(n, cv::Mat());
  std::vector<std::string> warnings(n);
  const auto t = Clock::now();
  // One task per camera: each has its own files or decoder.
  tbb::parallel_for(std::size_t(0), n, [&](std::size_t c) {
    const auto& dc = ds_.cameras[c];
    try {
      // A camera segmented against its clip's median is read in colour (docs/carving.md).
      const bool colour = segmented_from_clip(dc);
      if (videos_[c]) {
        in.images[c] = videos_[c]->read(dc.frame_offset + f, colour);
        return;
      }
      const auto path = dc.masks ? ds_.mask_path(int(c), f) : ds_.image_path(int(c), f);
      if (!std::filesystem::exists(path)) {
        warnings[c] =
            fmt::format("frame {}: {} is missing; camera {} sits this frame out", f, path.string(), dc.camera.name);
        return;
      }
      if (dc.masks) in.masks[c] = read_mask(path, dc.camera.width, dc.camera.height);
      else in.images[c] = read_image(path, dc.camera.width, dc.camera.height, colour);
    } catch (const Error& e) {
      warnings[c] = fmt::format("frame {}: {}; camera {} sits this frame out", f, e.what(), dc.camera.name);
      in.masks[c].release();
      in.images[c].release();
    }
  });
  decode_ += since(t);
  for (const auto& w : warnings)
    if (!w.empty()) log.warn(w);
}

cv::Mat dataset_image(const Dataset& ds, int camera, int frame) {
  const auto& dc = ds.cameras[std::size_t(camera)];
  if (!dc.images || !std::filesystem::exists(ds.image_path(camera, frame))) return {};
  return read_image(ds.image_path(camera, frame), dc.camera.width, dc.camera.height);
}

namespace {

// Camera c's frame f from its video or image files (colour), for the background model of a
// clip without plates; empty when it has neither at f.
cv::Mat clip_image(const Dataset& ds, int camera, int frame, VideoReader* video) {
  const auto& dc = ds.cameras[std::size_t(camera)];
  if (video) return video->read(dc.frame_offset + frame, true);
  if (!dc.images || !std::filesystem::exists(ds.image_path(camera, frame))) return {};
  return read_image(ds.image_path(camera, frame), dc.camera.width, dc.camera.height, true);
}

// 255 where the capture volume's box projects in camera c (the convex hull of a lattice of
// points over it, so that lens distortion bends its edges in), 0 elsewhere. A camera that sees
// part of the box from behind or inside keeps its whole image.
cv::Mat volume_projection(const Dataset& ds, const Camera& cam) {
  constexpr int kSteps = 4;
  std::vector<cv::Point> pts;
  bool all_in_front = true;
  for (int i = 0; i <= kSteps; ++i)
    for (int j = 0; j <= kSteps; ++j)
      for (int k = 0; k <= kSteps; ++k) {
        const Eigen::Vector3d t(double(i) / kSteps, double(j) / kSteps, double(k) / kSteps);
        const Eigen::Vector3d p = ds.volume_min + (ds.volume_max - ds.volume_min).cwiseProduct(t);
        if (!(cam.to_camera(p).z() > 1e-6)) {
          all_in_front = false;
          continue;
        }
        const Eigen::Vector2d uv = cam.project(p);
        if (!uv.allFinite()) {
          all_in_front = false;
          continue;
        }
        pts.emplace_back(int(std::lround(std::clamp(uv.x(), -1e6, 1e6))),
                         int(std::lround(std::clamp(uv.y(), -1e6, 1e6))));
      }
  cv::Mat m(cam.height, cam.width, CV_8UC1, cv::Scalar(all_in_front ? 0 : 255));
  if (all_in_front) {
    std::vector<cv::Point> hull;
    cv::convexHull(pts, hull);
    cv::fillConvexPoly(m, hull, cv::Scalar(255));
  }
  return m;
}

}  // namespace

std::vector<int> clip_sample_frames(int frames, int samples) {
  std::vector<int> out;
  const int k = std::min(samples, frames);
  for (int s = 0; s < k; ++s) out.push_back(k == 1 ? 0 : int(std::lround(double(s) * (frames - 1) / (k - 1))));
  return out;
}

std::vector<cv::Mat> clip_frames(const Dataset& ds, int camera, const std::vector<int>& frames) {
  const auto& c = ds.cameras[std::size_t(camera)];
  std::unique_ptr<VideoReader> video = c.video ? std::make_unique<VideoReader>(*c.video) : nullptr;
  std::vector<cv::Mat> out;
  for (const int f : frames) out.push_back(clip_image(ds, camera, f, video.get()));
  return out;
}

Segmentation::Segmentation(const Dataset& ds, const carve::SegmentationOptions& options, Logger& log,
                           const std::vector<cv::Mat>* backgrounds) {
  for (std::size_t i = 0; i < ds.cameras.size(); ++i) {
    const auto& c = ds.cameras[i];
    segmenters_.emplace_back(options);
    in_volume_.push_back(volume_projection(ds, c.camera));
    if (c.masks) continue;
    if (!c.background.empty()) {
      std::vector<cv::Mat> bg;
      for (const auto& b : c.background) bg.push_back(read_image(b, c.camera.width, c.camera.height));
      segmenters_.back().train(bg);
      continue;
    }
    if (backgrounds && i < backgrounds->size() && !(*backgrounds)[i].empty()) {
      segmenters_.back().set_clip_background((*backgrounds)[i]);
      continue;
    }
    // No plates: the background from the clip itself, its frames sampled evenly.
    segmenters_.back().set_clip_background(clip_median(ds, int(i), options, log));
  }
}

cv::Mat clip_median(const Dataset& ds, int camera, const carve::SegmentationOptions& options, Logger& log) {
  const auto& c = ds.cameras[std::size_t(camera)];
  std::vector<cv::Mat> samples;
  for (cv::Mat& img : clip_frames(ds, camera, clip_sample_frames(ds.frames, options.clip_samples)))
    if (!img.empty()) samples.push_back(std::move(img));
  if (samples.size() < 3)
    throw Error(
        fmt::format("{}: camera {} has no background frames and too few images ({}) to learn the "
                    "background from the clip",
                    (ds.dir / "dataset.toml").string(), c.camera.name, samples.size()));
  cv::Mat median = carve::median_image(samples);
  log.info(fmt::format("camera {}: no background plates; background from the median of {} frames of the clip",
                       c.camera.name, samples.size()));
  return median;
}

void Segmentation::apply(FrameInput& in) {
  const auto t = Clock::now();
  tbb::parallel_for(std::size_t(0), std::min(in.masks.size(), segmenters_.size()), [&](std::size_t c) {
    if (in.masks[c].empty() && !in.images[c].empty()) {
      in.masks[c] = segmenters_[c].apply(in.images[c]);
      if (in.masks[c].size() == in_volume_[c].size()) in.masks[c] &= in_volume_[c];
    }
  });
  seconds_ += since(t);
}

}  // namespace mocap::pipeline

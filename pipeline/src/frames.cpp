#include "mocap/pipeline/frames.h"

#include "mocap/error.h"

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>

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

DatasetFrames::DatasetFrames(const Dataset& dataset) : ds_(dataset) {}

void DatasetFrames::read(int f, FrameInput& in, Logger& log) {
  in.frame = f;
  in.images.assign(ds_.cameras.size(), cv::Mat());
  in.masks.assign(ds_.cameras.size(), cv::Mat());
  for (std::size_t c = 0; c < ds_.cameras.size(); ++c) {
    const auto& dc = ds_.cameras[c];
    const auto path = dc.masks ? ds_.mask_path(int(c), f) : ds_.image_path(int(c), f);
    if (!std::filesystem::exists(path)) {
      log.warn(fmt::format("frame {}: {} is missing; camera {} sits this frame out", f, path.string(), dc.camera.name));
      continue;
    }
    const auto t = Clock::now();
    try {
      if (dc.masks) in.masks[c] = read_mask(path, dc.camera.width, dc.camera.height);
      else in.images[c] = read_image(path, dc.camera.width, dc.camera.height);
    } catch (const Error& e) {
      log.warn(fmt::format("frame {}: {}; camera {} sits this frame out", f, e.what(), dc.camera.name));
      in.masks[c].release();
      in.images[c].release();
    }
    decode_ += since(t);
  }
}

cv::Mat dataset_image(const Dataset& ds, int camera, int frame) {
  const auto& dc = ds.cameras[std::size_t(camera)];
  if (!dc.images || !std::filesystem::exists(ds.image_path(camera, frame))) return {};
  return read_image(ds.image_path(camera, frame), dc.camera.width, dc.camera.height);
}

Segmentation::Segmentation(const Dataset& ds, const carve::SegmentationOptions& options) {
  for (const auto& c : ds.cameras) {
    segmenters_.emplace_back(options);
    if (!c.masks) {
      std::vector<cv::Mat> bg;
      for (const auto& b : c.background) bg.push_back(read_image(b, c.camera.width, c.camera.height));
      segmenters_.back().train(bg);
    }
  }
}

void Segmentation::apply(FrameInput& in) {
  const auto t = Clock::now();
  for (std::size_t c = 0; c < in.masks.size() && c < segmenters_.size(); ++c)
    if (in.masks[c].empty() && !in.images[c].empty()) in.masks[c] = segmenters_[c].apply(in.images[c]);
  seconds_ += since(t);
}

}  // namespace mocap::pipeline

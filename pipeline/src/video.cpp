#include "mocap/pipeline/video.h"

#include "mocap/error.h"

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <cmath>

namespace mocap::pipeline {

VideoReader::VideoReader(const std::filesystem::path& file) : file_(file) {
  if (!std::filesystem::is_regular_file(file)) throw Error(fmt::format("{}: video not found", file.string()));
  reopen();
  width_ = int(cap_->get(cv::CAP_PROP_FRAME_WIDTH));
  height_ = int(cap_->get(cv::CAP_PROP_FRAME_HEIGHT));
  fps_ = cap_->get(cv::CAP_PROP_FPS);
  frames_ = int(cap_->get(cv::CAP_PROP_FRAME_COUNT));
  if (width_ <= 0 || height_ <= 0)
    throw Error(fmt::format("{}: cannot decode the video (no video stream OpenCV's FFmpeg reads)", file.string()));
  if (!(fps_ > 0) || !std::isfinite(fps_))
    throw Error(fmt::format("{}: the video does not say its frame rate", file.string()));
  if (frames_ <= 0) {  // the header does not say: count by decoding
    frames_ = 0;
    while (cap_->grab()) ++frames_;
    reopen();
  }
  // The first frame must decode: a file with a valid header and broken data fails here.
  read(0);
}

VideoReader::~VideoReader() = default;

void VideoReader::reopen() {
  cap_ = std::make_unique<cv::VideoCapture>();
  try {
    cap_->open(file_.string(), cv::CAP_FFMPEG);
  } catch (const cv::Exception& e) {
    throw Error(fmt::format("{}: cannot open the video: {}", file_.string(), e.msg));
  }
  if (!cap_->isOpened())
    throw Error(fmt::format("{}: cannot open the video (truncated, corrupt or not a video)", file_.string()));
  next_ = 0;
  last_.release();
}

cv::Mat VideoReader::read(int index, bool colour) {
  if (index < 0 || index >= frames_)
    throw Error(
        fmt::format("{}: frame {} asked for, the video has {} (0 to {})", file_.string(), index, frames_, frames_ - 1));
  if (index < next_ - 1 || (index == next_ - 1 && last_.empty())) reopen();
  try {
    while (next_ <= index) {
      const bool ok = next_ < index ? cap_->grab() : cap_->read(last_);
      if (!ok || (next_ == index && last_.empty())) {
        last_.release();
        throw Error(fmt::format("{}: cannot decode frame {} of its {}", file_.string(), next_, frames_));
      }
      ++next_;
    }
  } catch (const cv::Exception& e) {
    last_.release();
    throw Error(fmt::format("{}: cannot decode frame {}: {}", file_.string(), next_, e.msg));
  }
  cv::Mat out;
  if (last_.channels() == (colour ? 3 : 1)) out = last_.clone();
  else if (colour) cv::cvtColor(last_, out, last_.channels() == 4 ? cv::COLOR_BGRA2BGR : cv::COLOR_GRAY2BGR);
  else cv::cvtColor(last_, out, last_.channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
  return out;
}

std::string fit_camera_to_video(Camera& cam, int width, int height, const std::filesystem::path& video) {
  if (width == cam.width && height == cam.height) return {};
  if (std::abs(width - cam.width) > 16 || std::abs(height - cam.height) > 16)
    throw Error(fmt::format("{} is {}x{} but camera {}'s calibration is {}x{}", video.string(), width, height, cam.name,
                            cam.width, cam.height));
  const std::string warning =
      fmt::format("{} is {}x{}, its calibration {}x{}: taken as the calibrated image's top-left {}x{}", video.string(),
                  width, height, cam.width, cam.height, width, height);
  cam.width = width;
  cam.height = height;
  return warning;
}

void check_dataset_videos(Dataset& ds, Logger& log) {
  const auto toml = (ds.dir / "dataset.toml").string();
  for (auto& dc : ds.cameras) {
    if (!dc.video) continue;
    const VideoReader v(*dc.video);
    const int need = dc.frame_offset + ds.frames;
    if (v.frames() < need)
      throw Error(fmt::format("{}: camera {} needs frames {} to {} of {}, which has {}", toml, dc.camera.name,
                              dc.frame_offset, need - 1, dc.video->string(), v.frames()));
    if (std::abs(v.fps() - ds.fps) > 1e-3 * ds.fps)
      throw Error(
          fmt::format("{}: {} runs at {:g} fps but the dataset at {:g} fps (fps = ...); the cameras' "
                      "videos must share one rate",
                      toml, dc.video->string(), v.fps(), ds.fps));
    try {
      const std::string warning = fit_camera_to_video(dc.camera, v.width(), v.height(), *dc.video);
      if (!warning.empty()) log.warn(warning);
    } catch (const Error& e) {
      throw Error(fmt::format("{}: {}", toml, e.what()));
    }
  }
}

}  // namespace mocap::pipeline

// Video files as a camera's images: decoding with OpenCV's VideoCapture (FFmpeg: H.264, VP9 and
// the rest of what Debian's FFmpeg decodes), one frame after another, as grey images.
#pragma once

#include "mocap/dataset.h"
#include "mocap/log.h"

#include <opencv2/core.hpp>

#include <filesystem>
#include <memory>
#include <string>

namespace cv {
class VideoCapture;
}

namespace mocap::pipeline {

class VideoReader {
 public:
  /// Opens the video; an error names the file when it is missing or nothing decodes it.
  explicit VideoReader(const std::filesystem::path& file);
  ~VideoReader();
  VideoReader(const VideoReader&) = delete;
  VideoReader& operator=(const VideoReader&) = delete;

  const std::filesystem::path& file() const { return file_; }
  int width() const { return width_; }
  int height() const { return height_; }
  double fps() const { return fps_; }
  /// Frames in the container (counted by decoding when its header does not say).
  int frames() const { return frames_; }
  /// Frame `index` (0 = the container's first) as an 8-bit grey image, or in colour. Reading
  /// forward is sequential decoding; going back reopens the file. An error names the file and
  /// the frame when it cannot be decoded (past the end, a corrupt packet).
  cv::Mat read(int index, bool colour = false);

 private:
  void reopen();
  std::filesystem::path file_;
  std::unique_ptr<cv::VideoCapture> cap_;
  int width_ = 0, height_ = 0, frames_ = 0;
  double fps_ = 0;
  int next_ = 0;  // the index the next decoded frame has
  cv::Mat last_;  // the frame last decoded (index next_ - 1), as decoded (colour)
};

/// Fits `camera` to a video of width x height: a size within 16 pixels of its calibration
/// (codecs pad to their block size) is taken as the calibrated image's top-left window, the
/// camera resized to it, and the warning to give is returned; the same size returns "". A larger
/// difference throws mocap::Error naming the video.
std::string fit_camera_to_video(Camera& camera, int width, int height, const std::filesystem::path& video);

/// Checks the videos of a dataset's cameras against it, before a run: each must decode, hold
/// frame_offset + frames frames, run at the dataset's rate, and fit its camera
/// (fit_camera_to_video, the warning on `log`). Errors name the video and dataset.toml.
void check_dataset_videos(Dataset& dataset, Logger& log);

}  // namespace mocap::pipeline

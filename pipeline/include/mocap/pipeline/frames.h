// The first two stages of a run: a frame source (what each camera saw at a frame) and the
// segmentation that turns images into silhouette masks. Image and mask files are read here.
#pragma once

#include "mocap/carve/segmentation.h"
#include "mocap/dataset.h"
#include "mocap/log.h"

#include <opencv2/core.hpp>

#include <filesystem>
#include <memory>
#include <vector>

namespace mocap::pipeline {

/// Reads an image file as 8-bit grey (or colour if `colour`), checking it decodes and, when
/// width/height are given, has that size. Errors name the file.
cv::Mat read_image(const std::filesystem::path& file, int width = 0, int height = 0, bool colour = false);
/// A mask file: any non-zero pixel is foreground; returned as 0/255.
cv::Mat read_mask(const std::filesystem::path& file, int width = 0, int height = 0);

/// Whether a camera's masks come from its clip's median (it has neither masks nor background
/// plates); its images are then read in colour.
inline bool segmented_from_clip(const DatasetCamera& camera) { return !camera.masks && camera.background.empty(); }

/// Camera c's image at frame f (grey), or an empty Mat when the dataset has none there.
cv::Mat dataset_image(const Dataset& dataset, int camera, int frame);

/// The frames a camera's clip background is estimated from: `samples` spread evenly over the
/// clip's `frames`, first and last included.
std::vector<int> clip_sample_frames(int frames, int samples);

/// Camera c's images at `frames` (ascending) as the clip segmentation reads them (colour), from
/// its images or its video; an empty Mat where it has none.
std::vector<cv::Mat> clip_frames(const Dataset& dataset, int camera, const std::vector<int>& frames);

/// Camera c's background from its own clip (a camera without masks or plates): the per-pixel
/// median of options.clip_samples frames sampled across it (carve::median_image), logged. An
/// error names the dataset when fewer than 3 of those frames can be read.
cv::Mat clip_median(const Dataset& dataset, int camera, const carve::SegmentationOptions& options, Logger& log);

/// What every camera saw at one frame. A camera with neither image nor mask sits the frame out.
struct FrameInput {
  int frame = 0;
  std::vector<cv::Mat> images;  // per camera: CV_8U grey (colour where segmented_from_clip), or empty
  std::vector<cv::Mat> masks;   // per camera: CV_8U 0/255, or empty (the segmentation fills it)
};

/// Stage 1: the frames of a rig.
class FrameSource {
 public:
  virtual ~FrameSource() = default;
  virtual int cameras() const = 0;
  virtual int frames() const = 0;
  /// Fills `in` with frame `f`. A camera whose frame is missing or unreadable is left empty,
  /// with a warning on `log`; the run goes on with the others.
  virtual void read(int f, FrameInput& in, Logger& log) = 0;
  /// Seconds spent decoding so far.
  virtual double decode_seconds() const = 0;
};

class VideoReader;

/// A dataset's image, video and mask files (docs/dataset-format.md): a camera's masks where the
/// dataset has them, else its images or its video's frames (for the segmentation). The cameras
/// are decoded in parallel; decode_seconds() is the wall time spent doing it.
class DatasetFrames final : public FrameSource {
 public:
  explicit DatasetFrames(const Dataset& dataset);
  ~DatasetFrames() override;
  int cameras() const override { return int(ds_.cameras.size()); }
  int frames() const override { return ds_.frames; }
  void read(int f, FrameInput& in, Logger& log) override;
  double decode_seconds() const override { return decode_; }

 private:
  const Dataset& ds_;
  std::vector<std::unique_ptr<VideoReader>> videos_;  // per camera, where it has a video
  double decode_ = 0;
};

/// Stage 2: background subtraction for the cameras that give images and no masks, each with
/// its own model trained on the dataset's background plates. A camera without plates (real
/// footage) gets its background from the clip itself: the per-pixel median of frames sampled
/// across it (clip_median). Every mask is limited to the projection of the capture volume.
class Segmentation {
 public:
  /// `backgrounds`, when given, holds per camera a background for the clip segmentation (a
  /// refined one, carve::refined_background) that replaces the clip's median; an empty Mat
  /// keeps the median.
  Segmentation(const Dataset& dataset, const carve::SegmentationOptions& options, Logger& log,
               const std::vector<cv::Mat>* backgrounds = nullptr);
  /// Fills the masks that `in` lacks from its images.
  void apply(FrameInput& in);
  double seconds() const { return seconds_; }

 private:
  std::vector<carve::Segmenter> segmenters_;
  std::vector<cv::Mat> in_volume_;  // per camera: 255 where the capture volume projects
  double seconds_ = 0;
};

}  // namespace mocap::pipeline

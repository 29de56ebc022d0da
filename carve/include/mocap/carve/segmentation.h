// Foreground masks from camera images: OpenCV's Gaussian-mixture background subtractor
// (MOG2, of the Stauffer-Grimson family the paper uses), with shadow suppression and a
// morphological clean-up. Datasets that supply masks bypass it.
#pragma once

#include <opencv2/core.hpp>
#include <opencv2/video/background_segm.hpp>

#include <filesystem>
#include <string>
#include <vector>

namespace mocap {
class Config;
}

namespace mocap::carve {

struct SegmentationOptions {
  int history = 200;             // frames the mixture remembers
  double var_threshold = 16.0;   // squared Mahalanobis distance that counts as foreground
  bool suppress_shadows = true;  // MOG2 marks shadows; they are background here
  double learning_rate = -1.0;   // -1: automatic; 0: freeze the model after training
  int open_radius = 1;           // pixels: removes speckle
  int close_radius = 3;          // pixels: fills small holes
  int min_blob_area = 50;        // pixels: smaller foreground components are dropped
  // Footage without background plates: the background is the clip's per-pixel median.
  int clip_samples = 25;         // frames sampled evenly across the clip for the median
  double clip_threshold = 25.0;  // grey levels from the median that count as foreground
  /// From a [segmentation] table.
  static SegmentationOptions from_config(const Config& table);
  void validate() const;
};

class Segmenter {
 public:
  explicit Segmenter(SegmentationOptions options = {});
  /// Learns the background from frames without the person (the dataset's background frames).
  void train(const std::vector<cv::Mat>& background);
  /// For footage without background plates: the background is the per-pixel median of frames
  /// sampled across the clip (the person moves, the room does not), and a pixel is foreground
  /// where it differs from it by more than clip_threshold. Replaces the mixture model.
  void train_from_clip(const std::vector<cv::Mat>& samples);
  /// The median background of train_from_clip (empty before).
  const cv::Mat& clip_background() const { return median_; }
  /// The foreground mask (CV_8U, 0 or 255) of one image; adapts unless learning_rate is 0.
  cv::Mat apply(const cv::Mat& image);
  const SegmentationOptions& options() const { return options_; }

 private:
  SegmentationOptions options_;
  cv::Ptr<cv::BackgroundSubtractorMOG2> model_;
  cv::Mat median_;  // CV_8U: the clip's median background, when trained from the clip
  cv::Size size_;
};

/// The per-pixel median of equally sized 8-bit grey images (the lower middle for an even count).
cv::Mat median_image(const std::vector<cv::Mat>& images);

/// The morphological clean-up alone (open, close, drop small blobs) of a 0/255 mask.
cv::Mat clean_mask(const cv::Mat& mask, const SegmentationOptions& options);

}  // namespace mocap::carve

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
  int clip_samples = 50;             // frames sampled evenly across the clip for the median
  double clip_threshold = 25.0;      // levels from the median (the largest channel's) that seed foreground
  double clip_low_threshold = 12.0;  // levels that count as foreground where connected to a seed
  int fill_holes = 50000;            // pixels: background holes smaller than this inside the person are filled
  // Refining the clip's background (mocap-run, pipeline::Session): tracking passes before the
  // run, after each of which a camera's background is the median over the frames where the
  // tracked model's silhouette and the mask, widened by refine_widen of the image's larger side,
  // leave a pixel free, of the largest group of them within refine_agree levels
  // (carve::refined_background). A pixel with too few such frames is estimated from the frames
  // the unwidened silhouette and mask leave free, if enough agree, else filled from around it.
  int refine = 1;                      // passes; 0: the plain median
  double refine_widen = 0.02;          // the widening, a share of the image's larger side (38 px at 1920)
  double refine_min_share = 0.3;       // of the sample frames, those a pixel needs (free and agreeing)
  double refine_agree = 12;            // levels of brightness within which free frames agree (0: all do)
  double refine_fallback_share = 0.7;  // of the sample frames, those the fallback needs (free, agreeing)
  /// From a [segmentation] table.
  static SegmentationOptions from_config(const Config& table);
  void validate() const;
};

class Segmenter {
 public:
  explicit Segmenter(SegmentationOptions options = {});
  /// Learns the background from frames without the person (the dataset's background frames).
  void train(const std::vector<cv::Mat>& background);
  /// For footage without background plates: the background is the per-pixel (per-channel)
  /// median of frames sampled across the clip (the person moves, the room does not). Grey or
  /// colour frames; apply() then takes the same kind. A pixel is foreground where its largest
  /// channel difference from the median exceeds clip_threshold, or exceeds clip_low_threshold
  /// and is connected to such a pixel (hysteresis). With suppress_shadows, a colour pixel that
  /// is the median darkened (0.45 to 0.95 of its brightness, the same chromaticity) is
  /// background. Background holes under fill_holes pixels inside foreground are filled.
  /// Replaces the mixture model.
  void train_from_clip(const std::vector<cv::Mat>& samples);
  /// The median background of train_from_clip or set_clip_background (empty before).
  const cv::Mat& clip_background() const { return median_; }
  /// A background made elsewhere (refined_background) for the clip segmentation: apply() then
  /// compares images with it, as after train_from_clip. 8-bit grey or colour.
  void set_clip_background(const cv::Mat& background);
  /// The foreground mask (CV_8U, 0 or 255) of one image; adapts unless learning_rate is 0.
  cv::Mat apply(const cv::Mat& image);
  const SegmentationOptions& options() const { return options_; }

 private:
  SegmentationOptions options_;
  cv::Ptr<cv::BackgroundSubtractorMOG2> model_;
  cv::Mat median_;  // CV_8UC1 or CV_8UC3: the clip's median background, when trained from the clip
  cv::Size size_;
};

/// The per-pixel median of equally sized 8-bit images, grey or colour (each channel on its own;
/// the lower middle for an even count).
cv::Mat median_image(const std::vector<cv::Mat>& images);

/// The background of a clip where the person never leaves: the per-pixel (per-channel) median of
/// `images` over the frames where `exclude` (one 0/255 mask per image, 255 where the person may
/// be) leaves the pixel free. With `agree` > 0, only the largest group of those frames whose
/// brightness (the channels' mean) lies within `agree` levels counts: the room looks the same
/// in every frame that shows it, while a person the exclusion missed does not stay the same at
/// one pixel, so the room's group wins even when it is not the majority. A pixel with fewer
/// than `min_samples` frames (in its group) is estimated again from the frames `fallback` (if
/// given: narrower exclusions) leaves it free in, the same way, when at least
/// `fallback_min_samples` of them agree. A pixel still short is unknown:
/// it is filled from the known background around it (cv::inpaint, Telea), and `unknown` (if
/// given) returns where that was done. Errors name what does not match.
cv::Mat refined_background(const std::vector<cv::Mat>& images, const std::vector<cv::Mat>& exclude, int min_samples,
                           cv::Mat* unknown = nullptr, double agree = 0, const std::vector<cv::Mat>* fallback = nullptr,
                           int fallback_min_samples = 1);

/// The clip-median foreground of `image` against `background` (both CV_8UC1 or both CV_8UC3),
/// before clean-up: hysteresis on the largest channel difference, colour shadows removed.
cv::Mat clip_foreground(const cv::Mat& image, const cv::Mat& background, const SegmentationOptions& options);

/// Fills the holes (background components not touching the image border) smaller than
/// `max_area` pixels of a 0/255 mask.
cv::Mat fill_small_holes(const cv::Mat& mask, int max_area);

/// The morphological clean-up alone (open, close, drop small blobs) of a 0/255 mask.
cv::Mat clean_mask(const cv::Mat& mask, const SegmentationOptions& options);

}  // namespace mocap::carve

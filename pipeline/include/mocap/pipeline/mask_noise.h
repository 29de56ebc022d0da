// The noise a real segmentation has, for rendered datasets (mocap-synth): seeded and
// configurable. Applied to a clean silhouette mask of one camera and frame:
//   holes      round holes punched into the foreground (missed pixels)
//   blobs      spurious foreground blobs in the background (shadows, reflections)
//   jitter     the boundary moved in and out by up to `jitter_px` pixels, varying along it
//   drop       the probability that a camera's frame is lost altogether (an empty Mat)
// and, once per camera, a calibration error: the calibration written to the dataset is the
// true one turned by up to `calib_rotation_deg` and moved by up to `calib_translation_m`.
#pragma once

#include "mocap/camera.h"

#include <opencv2/core.hpp>

#include <cstdint>

namespace mocap {
class Config;
}

namespace mocap::pipeline {

struct MaskNoise {
  double holes_per_mpx = 40;  // holes per million foreground pixels
  double hole_radius_px = 3;
  double blobs_per_frame = 2;  // expected spurious blobs per image
  double blob_radius_px = 6;
  double jitter_px = 1.0;
  double drop = 0.0;  // probability a frame of a camera is missing
  double calib_rotation_deg = 0.1;
  double calib_translation_m = 0.003;

  /// From a [noise] table; every value checked (non-negative, drop in [0, 1]).
  static MaskNoise from_config(const Config& table);
  /// No noise at all.
  static MaskNoise none();
  void validate() const;

  /// The noisy mask of `camera` at `frame`, or an empty Mat when the frame is dropped. The same
  /// (seed, camera, frame) gives the same bytes.
  cv::Mat apply(const cv::Mat& clean, std::uint64_t seed, int camera, int frame) const;
  /// The calibration as a dataset would state it: the true camera with the calibration error.
  Camera miscalibrate(const Camera& truth, std::uint64_t seed, int camera) const;
};

}  // namespace mocap::pipeline

// The renderer of mocap-synth: a subject (super-ellipsoid links) ray-cast with Embree into
// every camera of a rig, inside a textured room.
//
// Each frame gives, per camera, the silhouette mask (0/255, a pixel is foreground when its
// centre's ray meets a shape) and a greyscale image: the static background (the room's floor
// tiles and wall patterns, rendered once per camera), the subject shaded (Lambert, one light
// from above plus ambient, a grey level per link), and Gaussian sensor noise seeded by
// (seed, frame, camera, row), so the bytes do not depend on the number of threads.
#pragma once

#include "mocap/body_model.h"
#include "mocap/camera.h"

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <cstdint>
#include <memory>
#include <vector>

namespace mocap::pipeline {

struct RenderOptions {
  double noise_sigma = 2.5;  // sensor noise, grey levels
  int threads = 0;           // 0 = all cores
  bool room = true;          // render the room (false: a black background, for silhouettes only)
};

struct RenderedFrame {
  std::vector<cv::Mat> masks;   // CV_8U, 0 or 255
  std::vector<cv::Mat> images;  // CV_8U grey
};

class SubjectRenderer {
 public:
  /// The room is the box around the cameras (0.4 m beyond them, ceiling 0.6 m above the highest).
  SubjectRenderer(std::vector<Camera> cameras, RenderOptions options = {});
  ~SubjectRenderer();
  SubjectRenderer(const SubjectRenderer&) = delete;
  SubjectRenderer& operator=(const SubjectRenderer&) = delete;

  const std::vector<Camera>& cameras() const;
  /// The noiseless background of camera c.
  const cv::Mat& background(int camera) const;
  /// The background as a camera records it with nobody in the room (noise of `frame`).
  cv::Mat empty_frame(int camera, std::uint64_t seed, int frame) const;
  /// The subject in pose q, every camera.
  RenderedFrame render(const BodyModel& subject, const Eigen::VectorXd& q, std::uint64_t seed, int frame) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mocap::pipeline

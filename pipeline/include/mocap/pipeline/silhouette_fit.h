// Subject calibration against the cameras' masks: a likelihood::ShapeScorer whose frame score is
// the IoU of the body's silhouettes with the masks,
//
//   IoU_f = Σ_c |S_c ∩ M_c| / Σ_c |S_c ∪ M_c|,   within each camera's view of the box B_f,
//
// S_c the body ray-cast into camera c (every pixel's ray through the lens model against each
// part: closed form for an ellipsoid, a search of the convex inside-outside function along the
// ray otherwise), M_c the mask, B_f the starting body's box in frame f widened by `margin` (what
// lies farther away, a second person say, does not count). Unlike the carved hull, a mask has
// no excess: a silhouette too wide is too wide in some camera. The masks are reduced to at most
// `max_width` pixels across by point samples (every k-th pixel, the one whose ray is cast),
// which is what makes a score of a few frames cheap enough for a pattern search. Scores are
// incremental: each frame keeps how many parts cover each pixel for a base set of shapes, and a
// candidate that changes a part is counted over that part's old and new pixels only (the counts,
// so the IoU, are exactly those of drawing the whole body again). Frames are scored in parallel.
#pragma once

#include "mocap/body_model.h"
#include "mocap/camera.h"
#include "mocap/config.h"
#include "mocap/likelihood/shape_fit.h"

#include <opencv2/core.hpp>
#include <tbb/task_arena.h>

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

namespace mocap::pipeline {

/// A camera's mask reduced for the scorer (keep these rather than full-size masks).
cv::Mat reduced_mask(const cv::Mat& mask, int max_width);

namespace detail {
/// One camera at the reduced size: each reduced pixel's ray, through the lens model.
struct RayView {
  int w = 0, h = 0, k = 1;            // size, and full-size pixels per reduced pixel
  std::vector<Eigen::Vector3f> rays;  // each pixel's ray direction (world, unit)
  Eigen::Vector3d centre;
};
RayView ray_view(const Camera& cam, int max_width);
}  // namespace detail

class SilhouetteScorer final : public likelihood::ShapeScorer {
 public:
  /// masks[f][c]: frame f's reduced mask of camera c (reduced_mask(), the same `max_width`;
  /// an empty Mat: the camera sits that frame out).
  SilhouetteScorer(const BodyModel& body, const std::vector<Camera>& cameras, std::span<const Eigen::VectorXd> poses,
                   const std::vector<std::vector<cv::Mat>>& masks, int max_width = 320, double margin = 0.10);

  std::size_t frames() const override { return frames_.size(); }
  void per_frame(const std::vector<SuperEllipsoid>& shapes, const std::vector<std::size_t>& subset,
                 std::vector<double>& out) override;
  /// Counted on the pixels where no other part projects: an arm across the torso is judged
  /// by what shows beside it.
  double part_precision(std::size_t part, std::size_t frame, const std::vector<SuperEllipsoid>& shapes) override;
  void frame_iou(const std::vector<SuperEllipsoid>& shapes, std::vector<double>& out) override {
    per_frame(shapes, {}, out);
  }

 private:
  using View = detail::RayView;
  // A part's pixels in one camera for one shape: two of these per part, frame and camera, so
  // that a fit's candidate and the shape it would replace are both kept (a step changes one
  // part, and the others' pixels are reused).
  struct PartPixels {
    bool valid = false;
    SuperEllipsoid shape;
    cv::Rect r;
    std::vector<std::uint8_t> hit;  // r.area() entries
    std::uint64_t used = 0;
  };
  // One camera's silhouette of a frame's base shapes: how many parts cover each pixel of the
  // ROI, and the silhouette's pixel count and its count within the mask.
  struct Coverage {
    std::vector<std::uint8_t> count;  // roi.area() entries
    std::int64_t s = 0, sm = 0;
  };
  struct Frame {
    std::vector<LinkPose> links;
    std::vector<PartPixels> cache;     // [(c * parts + p) * 2 + slot]
    std::vector<cv::Rect> roi;         // per camera: B_f's view (empty: no view)
    std::vector<const cv::Mat*> mask;  // per camera (nullptr: none)
    std::vector<std::int64_t> mask_in_roi;
    // The shapes `cover` holds (empty before the first score), and those of the last score: a
    // part whose shape is asked for twice in a row (a fit's step that was kept) joins the base.
    std::vector<SuperEllipsoid> base, last;
    std::vector<Coverage> cover;  // per camera
    std::uint64_t tick = 0;
  };
  // Part `part`'s pixels in camera c of frame fr, within the ROI (ray-cast, or from the cache).
  const PartPixels& pixels(Frame& fr, std::size_t c, std::size_t part, const SuperEllipsoid& s);
  // Adds (sign 1) or removes (-1) a part's pixels to camera c's counts of fr, and its totals.
  void cover(Frame& fr, std::size_t c, const PartPixels& px, int sign);
  // Moves part `part` of fr's base to shape s, updating every camera's coverage.
  void commit(Frame& fr, std::size_t part, const SuperEllipsoid& s);
  // fr's base made equal to `shapes` (built whole the first time, else part by part).
  void sync(Frame& fr, const std::vector<SuperEllipsoid>& shapes);
  void check_shapes(const std::vector<SuperEllipsoid>& shapes) const;
  // Frame fr's IoU with `shapes`: the base's counts, changed over the parts that differ.
  double score(Frame& fr, const std::vector<SuperEllipsoid>& shapes);

  std::vector<int> links_;
  std::vector<Camera> cameras_;
  std::vector<View> views_;
  std::vector<Frame> frames_;
  std::vector<std::vector<cv::Mat>> masks_;
};

/// [refine]: each frame's estimate moved, after the filter's step, to the nearby pose whose
/// silhouettes match the masks best (docs/trackers.md, "Silhouette refinement"). The filter
/// scores the carved hull, which with masks that disagree (tolerance > 0) is much larger than
/// the person and says little about where in it a limb is; the masks say it in each camera.
/// A coordinate pattern search: each DoF in turn, root first, is moved by ±step and kept where
/// the IoU of the body's silhouettes with the masks (summed over the cameras, within the view
/// of the body's box widened by `margin`) rises; the steps halve each round. Deterministic.
struct PoseRefineOptions {
  bool enabled = false;   // [refine] pose
  int max_width = 320;    // [refine] max_width: the masks reduced to this many pixels across
  int rounds = 3;         // [refine] rounds: step halvings
  double step_deg = 4.0;  // [refine] step_deg: a rotational DoF's first step
  double step_m = 0.02;   // [refine] step_m: a translational DoF's first step
  double margin = 0.3;    // [refine] margin, metres
  bool feedback = true;   // [refine] feedback: the filter goes on from the refined pose
  static PoseRefineOptions from_config(const Config& table);
};

class PoseRefiner {
 public:
  /// threads: 0 for all cores.
  PoseRefiner(const BodyModel& body, const std::vector<Camera>& cameras, const PoseRefineOptions& options,
              int threads = 0);
  ~PoseRefiner();

  struct Result {
    Eigen::VectorXd pose;
    double iou_before = 0, iou_after = 0;  // at the reduced size
    int moves = 0;                         // steps kept
    int scored = 0;                        // poses scored
  };
  /// masks: per camera, full size, CV_8U (an empty Mat: the camera sits this frame out).
  Result refine(const Eigen::VectorXd& pose, const std::vector<cv::Mat>& masks) const;

 private:
  Result refine_in(const Eigen::VectorXd& pose, const std::vector<cv::Mat>& masks) const;

  const BodyModel& body_;
  std::vector<Camera> cameras_;
  std::vector<detail::RayView> views_;
  std::vector<int> links_;  // the links with a shape
  PoseRefineOptions o_;
  std::unique_ptr<tbb::task_arena> arena_;
};

}  // namespace mocap::pipeline

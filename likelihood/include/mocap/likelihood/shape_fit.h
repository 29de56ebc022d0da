// Subject calibration: the body's shapes fitted to the data at tracked poses (docs/calibration.md).
//
// Given a few frames' data and the poses tracked on them, each shaped link's super-ellipsoid is
// adjusted (its cross semi-axes, each end along the link's z axis and, optionally, its
// exponents) to maximise a score summed over frames. A ShapeScorer measures; fit_shapes()
// searches. Two scorers exist: the voxel one here and, in mocap::pipeline, one against the
// cameras' masks (silhouette_fit.h, the default of mocap-run). The voxel scorer's frame score is
//
//   S_f = (|D ∩ Z_f| - κ |D \ Z_f|) / |Z_f ∩ B_f|,
//
// where:
//   D     the voxels of the posed body (span rasterizer, exact);
//   Z_f   the carved hull of frame f;
//   B_f   the box around the starting body's shapes in frame f, widened by `margin` (foreground
//         far from the subject, a ghost or another person, does not count);
//   κ     outside_cost.
// The hull contains the subject (every camera's silhouette does), so a body voxel outside it is
// strong evidence of a part too big. Foreground left uncovered may be hull excess (the space
// between an arm and the torso that no camera sees through): hence κ > 1. Eq. 8 alone would
// always prefer a smaller body; the IoU (reported beside) inflates parts into the hull's excess.
//
// Robustness to the tracked poses' errors, whose misplaced parts would pull shapes thinner and
// shorter:
//   - only the frames whose IoU is at least 0.9 of the best frame's are fitted (the tracker may
//     have lost the subject in the others);
//   - each part is fitted on the better half of those frames for it (where most of its core is
//     foreground, the scorer's part_precision());
//   - a part for which even that half is below `min_precision` keeps its shape;
//   - a step is taken only if the per-frame gains, summed without the top and bottom quarter of
//     frames, are positive.
// The search is a pattern search: coordinate steps of ±8%, halved down to 1%, every value within
// `max_change` of the start. The kinematics (offsets, joint sites) are not changed: bone lengths
// are the data's (retargeting) or the body file's.
#pragma once

#include "mocap/body_model.h"
#include "mocap/voxel_grid.h"

#include <Eigen/Core>

#include <span>
#include <string>
#include <vector>

namespace mocap::likelihood {

struct ShapeFitOptions {
  double max_change = 0.3;         // each semi-axis within [1 - m, 1 + m] of its start; the centre within ±m a_z
  bool exponents = false;          // also fit e1 and e2 (the fitted body is then super-ellipsoids: slower to score)
  double margin = 0.10;            // metres around each frame's body box where foreground counts
  double outside_cost = 3.0;       // κ: the cost of a body voxel outside the hull, per foreground voxel covered
  double min_precision = 0.8;      // a part is fitted only if in half the frames this share of it is foreground
  std::vector<std::string> links;  // the links whose shapes are fitted (empty: every shaped link)
  void validate() const;
};

struct ShapeFitPart {
  std::string link;
  SuperEllipsoid before, after;
};

struct ShapeFitReport {
  double score_before = 0, score_after = 0;  // the mean S_f over the frames
  double iou_before = 0, iou_after = 0;      // the mean voxel IoU |D ∩ Z| / |D ∪ (Z ∩ B)| over the frames
  int evaluations = 0;                       // candidate bodies scored
  int frames_used = 0;                       // frames within 0.9 of the best frame's IoU (the others are left out)
  std::vector<ShapeFitPart> parts;
};

/// What a fit maximises, frame by frame, for candidate shapes of the body's shaped links (in
/// link order); fit_shapes() searches, a scorer measures. The voxel scorer is the S_f above;
/// mocap::pipeline has one against the cameras' masks (silhouette_fit.h).
class ShapeScorer {
 public:
  virtual ~ShapeScorer() = default;
  virtual std::size_t frames() const = 0;
  /// The score of each frame in `subset` (every frame when empty), in its order.
  virtual void per_frame(const std::vector<SuperEllipsoid>& shapes, const std::vector<std::size_t>& subset,
                         std::vector<double>& out) = 0;
  /// The share of part `part`'s own extent (with shape shapes[part], the others as given) that
  /// the data shows as foreground in frame `frame`.
  virtual double part_precision(std::size_t part, std::size_t frame, const std::vector<SuperEllipsoid>& shapes) = 0;
  /// Each frame's IoU of the body with the data.
  virtual void frame_iou(const std::vector<SuperEllipsoid>& shapes, std::vector<double>& out) = 0;
  /// The mean of frame_iou() (what the report gives before and after).
  double iou(const std::vector<SuperEllipsoid>& shapes);
  /// The mean of per_frame() over every frame.
  double mean(const std::vector<SuperEllipsoid>& shapes);
};

/// The search alone, with any scorer.
BodyModel fit_shapes(const BodyModel& body, ShapeScorer& scorer, const ShapeFitOptions& options,
                     ShapeFitReport* report = nullptr, const BodyModel* bounds_from = nullptr);

/// Fits `body`'s shapes to `grids` at `poses` (one per grid). Returns the fitted body, named
/// after `body` with " (calibrated)" (once: a body already so named keeps its name). The limits of max_change are
/// around `bounds_from`'s shapes (a body with the same links; default `body`), so that repeated fits stay near the body
/// they began from.
BodyModel fit_shapes(const BodyModel& body, std::span<const Eigen::VectorXd> poses,
                     std::span<const VoxelGrid* const> grids, const ShapeFitOptions& options,
                     ShapeFitReport* report = nullptr, const BodyModel* bounds_from = nullptr);

/// The mean voxel IoU |D ∩ Z_f| / |D ∪ (Z_f ∩ B_f)| of `body` at `poses` against `grids`, with
/// the boxes B_f taken from `box_body` (the body the fit starts from).
double mean_voxel_iou(const BodyModel& body, const BodyModel& box_body, std::span<const Eigen::VectorXd> poses,
                      std::span<const VoxelGrid* const> grids, double margin);

}  // namespace mocap::likelihood

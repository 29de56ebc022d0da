// The paper's likelihood (eq. 8): how much of the posed body is filled by foreground voxels,
//
//   w(x, Z) = exp(-(1 - |D_x ∩ Z| / |D_x|)),      log w = -(1 - |D_x ∩ Z| / |D_x|)
//
// D_x the voxel centres inside the posed super-ellipsoids of the model's links. Annealing
// raises it to a power: w^β = exp(β log w) (annealed()). An empty D_x (the body wholly
// outside the volume) is scored as no overlap at all, log w = -1: defined, never 0/0.
//
// mode = "bidirectional" also penalises foreground that no part explains, within `margin`
// metres of D_x's bounding box B:  log w = -(1 - |D∩Z|/|D|) - λ (1 - |D∩Z| / |Z ∩ B|)
// (the second term is 0 when Z ∩ B is empty). A run config's [likelihood] table defaults to
// "bidirectional" (better on every motion of the suite, docs/RESULTS.md); LikelihoodOptions{}
// itself is eq. 8, the paper's, which Table 1's configs name.
#pragma once

#include "mocap/body_model.h"
#include "mocap/evaluator.h"
#include "mocap/likelihood/posed_shape.h"
#include "mocap/shbm.h"
#include "mocap/voxel_grid.h"

#include <cmath>
#include <cstdint>
#include <vector>

namespace mocap {
class Config;
}

namespace mocap::likelihood {

struct LikelihoodOptions {
  enum class Mode { Eq8, Bidirectional } mode = Mode::Eq8;
  double lambda = 1.0;   // weight of the unexplained-foreground term (bidirectional)
  double margin = 0.30;  // metres around D's bounding box that count as "near" (bidirectional)
  /// Coarse-to-fine: the host also scores on the frame's grid at twice the voxel size
  /// (VoxelGrid::coarsened), and APF and HS-APF weigh every layer but a frame's last there.
  bool coarse_to_fine = false;
  /// From a [likelihood] table: mode = "eq8" | "bidirectional", lambda, margin, coarse_to_fine.
  static LikelihoodOptions from_config(const Config& table);
  void validate() const;
};

inline double annealed(double log_weight, double beta) { return std::exp(beta * log_weight); }

class OverlapLikelihood final : public Likelihood {
 public:
  /// Checks the body (every shape positive, exponents in (0, 2]) and options.
  OverlapLikelihood(const BodyModel& body, const Shbm& shbm, LikelihoodOptions options = {});

  /// The frame's grid (not owned); it must keep its shape while scratch objects live.
  void set_grid(const VoxelGrid* grid);
  const VoxelGrid* grid() const { return grid_; }

  std::unique_ptr<LikelihoodScratch> make_scratch() const override;
  double log_weight(const double* q, int level, LikelihoodScratch& scratch) const override;

  /// |D| and |D ∩ Z| for pose q at `level` (-1: all links), with the fast rasterizer.
  OverlapCounts counts(const double* q, int level, LikelihoodScratch& scratch) const;
  /// The same with the plain reference (tests, benchmarks).
  OverlapCounts reference_counts(const double* q, int level) const;
  /// The links scored at a level (those with a shape).
  const std::vector<int>& links(int level) const;
  const BodyModel& body() const { return body_; }

  static double eq8_log_weight(const OverlapCounts& c) {
    const double ratio = c.body > 0 ? double(c.overlap) / double(c.body) : 0.0;
    return -(1.0 - ratio);
  }

 private:
  void check_pose(const double* q) const;
  std::int64_t foreground_in_box(const Eigen::Vector3i& lo, const Eigen::Vector3i& hi) const;
  const BodyModel& body_;
  LikelihoodOptions options_;
  std::vector<std::vector<int>> level_links_;  // [level + 1]: index 0 is "all links"
  const VoxelGrid* grid_ = nullptr;
  std::vector<std::int32_t> summed_;  // summed-volume table of Z (bidirectional mode)
};

}  // namespace mocap::likelihood

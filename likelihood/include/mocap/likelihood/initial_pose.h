// Automatic initialisation: the first frame's pose found by searching the likelihood itself
// (docs/run-config.md, "initial pose").
#pragma once

#include "mocap/body_model.h"
#include "mocap/shbm.h"
#include "mocap/voxel_grid.h"

#include <Eigen/Core>

namespace mocap::likelihood {

/// A pose of `body` that explains `grid`, for a person standing over `ground` (x, y; the
/// centre of the carved person, for example). A standing pose turned to the heading (of 24)
/// that scores best, then a grid search of each shoulder and hip over its first two DoFs, then
/// a pattern search over every DoF: each in turn tries 15 values around its current one (half
/// its range either way, translations +-0.3 m), keeping the best, the steps narrowed each
/// sweep. Scored by the bidirectional likelihood, which also asks that the foreground be
/// explained (eq. 8 alone cannot tell a raised arm from a hanging one). Deterministic.
Eigen::VectorXd initial_pose(const BodyModel& body, const Shbm& shbm, const VoxelGrid& grid,
                             const Eigen::Vector2d& ground);

}  // namespace mocap::likelihood

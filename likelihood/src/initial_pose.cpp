#include "mocap/likelihood/initial_pose.h"

#include "mocap/likelihood/overlap_likelihood.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace mocap::likelihood {

Eigen::VectorXd initial_pose(const BodyModel& body, const Shbm& shbm, const VoxelGrid& grid, const Eigen::Vector2d& c) {
  LikelihoodOptions lo;
  lo.mode = LikelihoodOptions::Mode::Bidirectional;
  OverlapLikelihood lik(body, shbm, lo);
  lik.set_grid(&grid);
  auto scratch = lik.make_scratch();
  auto score = [&](const Eigen::VectorXd& q) { return lik.log_weight(q.data(), -1, *scratch); };
  Eigen::VectorXd best = body.standing_pose(c.x(), c.y());
  double best_w = score(best);
  const int yaw = body.dof_index("root_yaw");
  for (int k = 0; k < 24 && yaw >= 0; ++k) {
    Eigen::VectorXd q = body.standing_pose(c.x(), c.y());
    q[yaw] = -std::numbers::pi + 2 * std::numbers::pi * k / 24;
    q = body.clamp(q);
    const double w = score(q);
    if (w > best_w) {
      best_w = w;
      best = q;
    }
  }
  // Limbs: the first two DoFs of every link that has two or more (shoulders, hips) searched
  // together on a grid, since one alone seldom moves a limb from hanging to where it is.
  for (int l = 1; l < body.link_count(); ++l) {
    const auto& dofs = body.links()[std::size_t(l)].dofs;
    if (dofs.size() < 2) continue;
    const Dof &a = body.dofs()[std::size_t(dofs[0])], &b = body.dofs()[std::size_t(dofs[1])];
    const Eigen::VectorXd start = best;
    for (int i = 0; i <= 12; ++i)
      for (int j = 0; j <= 12; ++j) {
        Eigen::VectorXd q = start;
        q[dofs[0]] = a.min + (a.max - a.min) * i / 12.0;
        q[dofs[1]] = b.min + (b.max - b.min) * j / 12.0;
        const double w = score(q);
        if (w > best_w) {
          best_w = w;
          best = q;
        }
      }
  }
  for (int sweep = 0; sweep < 4; ++sweep) {
    const double narrow = std::pow(0.35, sweep);
    for (int d = 0; d < body.dof_count(); ++d) {
      const Dof& dof = body.dofs()[std::size_t(d)];
      const double half = (dof.rotational() ? 0.5 * (dof.max - dof.min) : 0.3) * narrow;
      const double centre = best[d];
      for (int k = -7; k <= 7; ++k) {
        Eigen::VectorXd q = best;
        q[d] = std::clamp(centre + half * k / 7.0, dof.min, dof.max);
        const double w = score(q);
        if (w > best_w) {
          best_w = w;
          best = q;
        }
      }
    }
  }
  return best;
}

}  // namespace mocap::likelihood

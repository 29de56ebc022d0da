// The pieces of HS-APF that the paper defines (section 4.1): the crossover operator G and the
// propagation spread of eq. 6.
#pragma once

#include "mocap/shbm.h"

#include <Eigen/Core>

#include <cstdint>
#include <vector>

namespace mocap::hsapf {

/// The crossover G. Child j is a particle of `fine` (the set of model H_i from t-1) whose
/// common variables (`common`: the DoFs of H_{i-1}) are replaced by those of a particle of
/// `coarse` (the filtered set of H_{i-1}). Pairs are drawn, per child from its own stream, as
/// high-with-high (both by weight) with probability `high_pairing`, otherwise high-with-low or
/// low-with-high (one by weight, the other uniformly) with equal odds: some variability for
/// rapid motion. Weights need not be normalised.
Eigen::MatrixXd crossover(const Eigen::MatrixXd& coarse, const Eigen::VectorXd& coarse_w, const Eigen::MatrixXd& fine,
                          const Eigen::VectorXd& fine_w, const std::vector<int>& common, int n, double high_pairing,
                          std::uint64_t seed, std::uint64_t frame, std::uint64_t stage);

/// Eq. 6: the spread of model H_i: a DoF first added by model H_k (k <= i) gets
/// alpha^(i-k) sigma; DoFs outside H_i get 0 (they do not move).
Eigen::VectorXd level_sigma(const Shbm& shbm, int level, const Eigen::VectorXd& sigma, double alpha);

}  // namespace mocap::hsapf

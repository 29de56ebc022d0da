#include "crossover.h"

#include "mocap/error.h"
#include "mocap/rng.h"

#include <algorithm>
#include <cmath>

namespace mocap::hsapf {

namespace {

std::vector<double> cumulative(const Eigen::VectorXd& w) {
  std::vector<double> c(std::size_t(w.size()));
  double s = 0;
  for (Eigen::Index j = 0; j < w.size(); ++j) c[std::size_t(j)] = s += std::max(0.0, w[j]);
  if (!(s > 0)) {  // no information: uniform
    for (std::size_t j = 0; j < c.size(); ++j) c[j] = double(j + 1);
  }
  return c;
}

int by_weight(const std::vector<double>& cum, double u) {
  const auto it = std::upper_bound(cum.begin(), cum.end(), u * cum.back());
  return int(std::min<std::ptrdiff_t>(it - cum.begin(), std::ptrdiff_t(cum.size()) - 1));
}

}  // namespace

Eigen::MatrixXd crossover(const Eigen::MatrixXd& coarse, const Eigen::VectorXd& coarse_w, const Eigen::MatrixXd& fine,
                          const Eigen::VectorXd& fine_w, const std::vector<int>& common, int n, double high_pairing,
                          std::uint64_t seed, std::uint64_t frame, std::uint64_t stage) {
  if (coarse.cols() == 0 || fine.cols() == 0) throw Error("hsapf crossover: empty particle set");
  if (coarse.rows() != fine.rows()) throw Error("hsapf crossover: sets of different state sizes");
  const auto cc = cumulative(coarse_w), cf = cumulative(fine_w);
  Eigen::MatrixXd out(fine.rows(), n);
  for (int j = 0; j < n; ++j) {
    Rng rng(seed, frame, stage, std::uint64_t(j));
    const double kind = rng.uniform(), u1 = rng.uniform(), u2 = rng.uniform();
    int a, b;
    if (kind < high_pairing) {  // high with high
      a = by_weight(cc, u1);
      b = by_weight(cf, u2);
    } else if (kind < high_pairing + 0.5 * (1 - high_pairing)) {  // high (coarse) with low (fine)
      a = by_weight(cc, u1);
      b = std::min(int(u2 * double(fine.cols())), int(fine.cols()) - 1);
    } else {  // low (coarse) with high (fine)
      a = std::min(int(u1 * double(coarse.cols())), int(coarse.cols()) - 1);
      b = by_weight(cf, u2);
    }
    out.col(j) = fine.col(b);
    for (const int d : common) out(d, j) = coarse(d, a);
  }
  return out;
}

Eigen::VectorXd level_sigma(const Shbm& shbm, int level, const Eigen::VectorXd& sigma, double alpha) {
  Eigen::VectorXd s = Eigen::VectorXd::Zero(sigma.size());
  for (int k = 0; k <= level; ++k)
    for (const int d : shbm.level(k).new_dofs) s[d] = std::pow(alpha, level - k) * sigma[d];
  return s;
}

}  // namespace mocap::hsapf

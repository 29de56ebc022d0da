// The TBB particle evaluator against a direct loop over an analytic likelihood.
#include "mocap/error.h"
#include "mocap/evaluator.h"

#include <doctest/doctest.h>

#include <cmath>

namespace {

struct Counter : mocap::LikelihoodScratch {
  int calls = 0;
};

// log w = -sum_i (q_i - i/10)^2 * (level + 2): analytic, depends on the level.
class Quadratic final : public mocap::Likelihood {
 public:
  std::unique_ptr<mocap::LikelihoodScratch> make_scratch() const override { return std::make_unique<Counter>(); }
  double log_weight(const double* q, int level, mocap::LikelihoodScratch& s) const override {
    static_cast<Counter&>(s).calls++;
    double acc = 0;
    for (int i = 0; i < 25; ++i) acc += (q[i] - i / 10.0) * (q[i] - i / 10.0) * std::sin(q[i] + i);
    return -acc * (level + 2);
  }
};

}  // namespace

TEST_CASE("batch evaluation equals the direct loop, bit for bit, on 1 and 2 threads") {
  Quadratic lik;
  Eigen::MatrixXd poses(25, 1000);
  for (int j = 0; j < poses.cols(); ++j)
    for (int i = 0; i < 25; ++i) poses(i, j) = std::sin(0.37 * j + 1.3 * i);
  Counter direct_scratch;
  Eigen::VectorXd direct(poses.cols());
  for (int j = 0; j < poses.cols(); ++j) direct[j] = lik.log_weight(poses.col(j).data(), 1, direct_scratch);

  for (int threads : {1, 2}) {
    mocap::ParticleEvaluator ev(threads);
    ev.set_likelihood(&lik);
    Eigen::VectorXd w;
    ev.evaluate(poses, 1, w);
    CHECK(ev.threads() == threads);
    CHECK(ev.evaluations() == 1000);
    CHECK((w.array() == direct.array()).all());
  }
}

TEST_CASE("no likelihood set is an error, not a crash") {
  mocap::ParticleEvaluator ev(2);
  Eigen::VectorXd w;
  CHECK_THROWS_AS(ev.evaluate(Eigen::MatrixXd::Zero(25, 3), -1, w), mocap::Error);
}

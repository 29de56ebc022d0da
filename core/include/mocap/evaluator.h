// The particle evaluator: the core, not each plugin, scores batches of particles.
//
// A Likelihood scores one pose; the evaluator runs it over a batch with tbb::parallel_for,
// one scratch object per worker thread (no allocation per particle). Each weight depends only
// on its pose, so results are identical on any number of threads.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <functional>
#include <memory>

namespace mocap {

/// Per-thread working memory of a likelihood.
class LikelihoodScratch {
 public:
  virtual ~LikelihoodScratch() = default;
};

class Likelihood {
 public:
  virtual ~Likelihood() = default;
  virtual std::unique_ptr<LikelihoodScratch> make_scratch() const = 0;
  /// log w(q, Z) of pose q (BodyModel::dof_count() values), scored with the links of SHBM
  /// level `level` of the hierarchy the likelihood was built with (-1: every link).
  virtual double log_weight(const double* q, int level, LikelihoodScratch& scratch) const = 0;
};

class ParticleEvaluator {
 public:
  /// threads <= 0: as many as the machine has.
  explicit ParticleEvaluator(int threads = 0);
  ~ParticleEvaluator();
  ParticleEvaluator(const ParticleEvaluator&) = delete;
  ParticleEvaluator& operator=(const ParticleEvaluator&) = delete;

  /// The likelihood for the frames that follow (not owned). Scratch is kept while the same
  /// object stays set.
  void set_likelihood(const Likelihood* likelihood);
  const Likelihood* likelihood() const;

  /// poses: one column per particle; writes poses.cols() log weights to `out`.
  void evaluate_into(const Eigen::MatrixXd& poses, int level, double* out);
  /// The same into an Eigen vector. Inline on purpose: the vector is (re)allocated by the
  /// caller's code, so a plugin never frees memory that the core allocated.
  void evaluate(const Eigen::MatrixXd& poses, int level, Eigen::VectorXd& log_weights) {
    log_weights.resize(poses.cols());
    evaluate_into(poses, level, log_weights.data());
  }

  /// Runs fn on the evaluator's threads (its task arena), so that the parallel work of a
  /// filter's step besides scoring (propagation, a plugin's own tbb::parallel_for) uses as many
  /// threads as the scoring.
  void run(const std::function<void()>& fn);

  int threads() const;
  /// Poses scored since construction or the last reset_count().
  std::int64_t evaluations() const;
  /// Wall-clock seconds spent in evaluate() (posing and scoring, on all threads), summed over
  /// calls since construction or reset_count().
  double seconds() const;
  void reset_count();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mocap

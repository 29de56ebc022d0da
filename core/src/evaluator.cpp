#include "mocap/evaluator.h"

#include "mocap/error.h"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <atomic>
#include <chrono>

namespace mocap {

struct ParticleEvaluator::Impl {
  explicit Impl(int n) : threads(n > 0 ? n : tbb::info::default_concurrency()), arena(threads) {}
  int threads;
  tbb::task_arena arena;
  const Likelihood* likelihood = nullptr;
  tbb::enumerable_thread_specific<std::unique_ptr<LikelihoodScratch>> scratch;
  std::atomic<std::int64_t> evaluations{0};
  std::atomic<std::int64_t> nanoseconds{0};  // summed over calls
};

ParticleEvaluator::ParticleEvaluator(int threads) : impl_(std::make_unique<Impl>(threads)) {}
ParticleEvaluator::~ParticleEvaluator() = default;

void ParticleEvaluator::set_likelihood(const Likelihood* likelihood) {
  if (likelihood != impl_->likelihood) impl_->scratch.clear();
  impl_->likelihood = likelihood;
}

const Likelihood* ParticleEvaluator::likelihood() const { return impl_->likelihood; }

void ParticleEvaluator::evaluate_into(const Eigen::MatrixXd& poses, int level, double* log_weights) {
  const Likelihood* lik = impl_->likelihood;
  if (!lik) throw Error("particle evaluator: no likelihood set for this frame");
  const Eigen::Index n = poses.cols();
  const auto t0 = std::chrono::steady_clock::now();
  auto body = [&](const tbb::blocked_range<Eigen::Index>& r) {
    auto& s = impl_->scratch.local();
    if (!s) s = lik->make_scratch();
    for (Eigen::Index j = r.begin(); j != r.end(); ++j)
      log_weights[j] = lik->log_weight(poses.col(j).data(), level, *s);
  };
  if (impl_->threads == 1) {
    body(tbb::blocked_range<Eigen::Index>(0, n));
  } else {
    impl_->arena.execute([&] { tbb::parallel_for(tbb::blocked_range<Eigen::Index>(0, n, 16), body); });
  }
  impl_->evaluations += n;
  impl_->nanoseconds +=
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - t0).count();
}

void ParticleEvaluator::run(const std::function<void()>& fn) { impl_->arena.execute(fn); }

int ParticleEvaluator::threads() const { return impl_->threads; }
std::int64_t ParticleEvaluator::evaluations() const { return impl_->evaluations.load(); }
double ParticleEvaluator::seconds() const { return double(impl_->nanoseconds.load()) * 1e-9; }
void ParticleEvaluator::reset_count() {
  impl_->evaluations = 0;
  impl_->nanoseconds = 0;
}

}  // namespace mocap

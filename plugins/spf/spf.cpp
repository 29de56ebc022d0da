// spf: the standard particle filter (SIR; the paper's eq. 3-5 on the whole body).
//
// Each frame: resample the particles by their weights, propagate every DoF with Gaussian noise
// x + N(0, diag(sigma)), weigh each with the likelihood raised to a fixed power beta, and
// report the weighted mean (angles and the root's rotation averaged as such).
//
// Options ([filter] table):
//   particles   = 1000   number of particles
//   beta        = 20.0   fixed exponent of the likelihood (eq. 8 alone varies only within [1/e, 1])
//   sigma_scale = 1.0    propagation spread, in units of half the largest expected motion per DoF
//   root_velocity = false  predict the root's position from its last displacement (not in eq. 3)
//
// If no particle overlaps the data at all (the person left the volume), the filter says so,
// keeps its last estimate and doubles its spread (up to 4x) until it finds the person again.
#include "mocap/body_model.h"
#include "mocap/config.h"
#include "mocap/error.h"
#include "mocap/evaluator.h"
#include "mocap/particles.h"
#include "mocap/plugin.h"

namespace {

using namespace mocap;

class StandardParticleFilter final : public Filter {
 public:
  explicit StandardParticleFilter(const FilterSetup& s)
      : body_(*s.body),
        seed_(s.seed),
        n_(int(s.options->get_in_range("particles", std::int64_t(1000), 1, 10'000'000))),
        beta_(s.options->get_in_range("beta", 20.0, 1e-3, 1e5)),
        sigma_(default_sigma(body_) * s.options->get_in_range("sigma_scale", 1.0, 0.0, 100.0)),
        velocity_(body_, s.options->get<bool>("root_velocity", false)) {}

  void reset(const Eigen::VectorXd& q) override {
    body_.check_pose(q, "spf: initial pose");
    estimate_ = body_.clamp(q);
    X_ = initial_particles(body_, estimate_, n_, sigma_, seed_);
    w_ = Eigen::VectorXd::Constant(n_, 1.0 / n_);
    recovery_.reset();
    velocity_.reset(estimate_);
  }

  Estimate step(const FrameContext& f) override {
    if (X_.cols() == 0) throw Error("step() before reset()");
    Rng rng(seed_, std::uint64_t(f.frame), rng_stage(RngStep::Resample), 0);
    Eigen::MatrixXd Y = resampled(X_, w_, n_, rng);
    velocity_.predict(Y);
    propagate(Y, sigma_ * recovery_.factor(), body_, seed_, std::uint64_t(f.frame), rng_stage(RngStep::Propagate));
    Eigen::VectorXd lw;
    f.evaluator->evaluate(Y, -1, lw);
    X_ = std::move(Y);
    w_ = normalized_weights(lw, beta_);
    Estimate e;
    e.evaluations = n_;
    finish_frame(e, lw.maxCoeff(), X_, w_, estimate_, recovery_, body_);
    velocity_.update(estimate_, e.degenerate);
    return e;
  }

 private:
  const BodyModel& body_;
  std::uint64_t seed_;
  int n_;
  double beta_;
  Eigen::VectorXd sigma_;
  Eigen::MatrixXd X_;
  Eigen::VectorXd w_, estimate_;
  Recovery recovery_;
  RootVelocity velocity_;
};

}  // namespace

MOCAP_EXPORT_FILTER(StandardParticleFilter, "spf", "standard particle filter (SIR, eq. 3-5)")

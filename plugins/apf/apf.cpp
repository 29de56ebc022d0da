// apf: the annealed particle filter (Deutscher & Reid).
//
// Each frame runs `layers` annealing layers on the whole body. In layer m the particles are
// resampled, propagated with a spread shrunk by `shrink`^m, and weighed with w^beta_m, beta_m
// chosen so that the survival rate (effective sample size / N) is `survival`: coarse
// smoothed likelihoods first, sharper ones after. The estimate is the weighted mean of the last
// layer (angles and the root's rotation averaged as such).
//
// Options ([filter] table):
//   particles   = 250    particles per layer
//   layers      = 4      annealing layers per frame
//   survival    = 0.5    target survival rate of each layer
//   shrink      = 0.5    factor on the spread from one layer to the next
//   root_velocity = false  predict the root's position from its last displacement (not the paper's)
//   sigma_scale = 1.0    spread of the first layer, in units of half the largest expected motion
//
// If no particle overlaps the data, the filter says so, keeps its last estimate and widens
// its search (up to 4x) until it finds the person again.
#include "mocap/body_model.h"
#include "mocap/config.h"
#include "mocap/error.h"
#include "mocap/evaluator.h"
#include "mocap/particles.h"
#include "mocap/plugin.h"

#include <cmath>

namespace {

using namespace mocap;

class AnnealedParticleFilter final : public Filter {
 public:
  explicit AnnealedParticleFilter(const FilterSetup& s)
      : body_(*s.body),
        seed_(s.seed),
        n_(int(s.options->get_in_range("particles", std::int64_t(250), 1, 10'000'000))),
        layers_(int(s.options->get_in_range("layers", std::int64_t(4), 1, 100))),
        survival_(s.options->get_in_range("survival", 0.5, 0.01, 1.0)),
        shrink_(s.options->get_in_range("shrink", 0.5, 0.01, 1.0)),
        sigma_(default_sigma(body_) * s.options->get_in_range("sigma_scale", 1.0, 0.0, 100.0)),
        velocity_(body_, s.options->get<bool>("root_velocity", false)) {}

  void reset(const Eigen::VectorXd& q) override {
    body_.check_pose(q, "apf: initial pose");
    estimate_ = body_.clamp(q);
    X_ = initial_particles(body_, estimate_, n_, sigma_, seed_);
    w_ = Eigen::VectorXd::Constant(n_, 1.0 / n_);
    recovery_.reset();
    velocity_.reset(estimate_);
  }

  Estimate step(const FrameContext& f) override {
    if (X_.cols() == 0) throw Error("step() before reset()");
    Estimate e;
    Eigen::VectorXd lw;
    for (int m = 0; m < layers_; ++m) {
      Rng rng(seed_, std::uint64_t(f.frame), rng_stage(RngStep::Resample, std::uint32_t(m)), 0);
      Eigen::MatrixXd Y = resampled(X_, w_, n_, rng);
      if (m == 0) velocity_.predict(Y);
      propagate(Y, sigma_ * (recovery_.factor() * std::pow(shrink_, m)), body_, seed_, std::uint64_t(f.frame),
                rng_stage(RngStep::Propagate, std::uint32_t(m)));
      f.evaluator->evaluate(Y, -1, lw);
      X_ = std::move(Y);
      w_ = normalized_weights(lw, beta_for_survival(lw, survival_));
      e.evaluations += n_;
    }
    finish_frame(e, lw.maxCoeff(), X_, w_, estimate_, recovery_, body_);
    velocity_.update(estimate_, e.degenerate);
    return e;
  }

 private:
  const BodyModel& body_;
  std::uint64_t seed_;
  int n_, layers_;
  double survival_, shrink_;
  Eigen::VectorXd sigma_;
  Eigen::MatrixXd X_;
  Eigen::VectorXd w_, estimate_;
  Recovery recovery_;
  RootVelocity velocity_;
};

}  // namespace

MOCAP_EXPORT_FILTER(AnnealedParticleFilter, "apf", "annealed particle filter (Deutscher & Reid)")

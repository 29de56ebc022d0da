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
//   budget      = (none) likelihood evaluations per frame; when given, particles = budget / layers
//   survival    = 0.5    target survival rate of each layer
//   shrink      = 0.5    factor on the spread from one layer to the next
//   motion      = "velocity"  the motion model: the root's position by its last displacement and
//                             every angle by damping x its last change; "root_velocity" the root
//                             alone; "random_walk" the paper's eq. 3 (Table 1). docs/trackers.md
//   damping     = 0.3    "velocity": the share of an angle's last change predicted
//   twist_reversion = 0.2  the share by which each *_twist DoF is pulled toward 0 a frame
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
      : layers_(int(s.options->get_in_range("layers", std::int64_t(4), 1, 100))),
        p_(*s.body, *s.options, 250, s.seed, layers_),
        survival_(s.options->get_in_range("survival", 0.5, 0.01, 1.0)),
        shrink_(s.options->get_in_range("shrink", 0.5, 0.01, 1.0)) {
    p_.limbs.set_log(s.log);
  }

  void reset(const Eigen::VectorXd& q) override { p_.reset(q, "apf"); }
  void correct(const Eigen::VectorXd& q) override { p_.correct(q, "apf"); }

  Estimate step(const FrameContext& f) override {
    p_.require_started();
    Estimate e;
    Eigen::VectorXd lw;
    for (int m = 0; m < layers_; ++m) {
      Rng rng(p_.seed, std::uint64_t(f.frame), rng_stage(RngStep::Resample, std::uint32_t(m)), 0);
      Eigen::MatrixXd Y = resampled(p_.X, p_.w, p_.n, rng);
      if (m == 0) p_.motion.predict(Y);
      propagate(Y, p_.sigma * (p_.recovery.factor() * std::pow(shrink_, m)), p_.body, p_.seed, std::uint64_t(f.frame),
                rng_stage(RngStep::Propagate, std::uint32_t(m)));
      f.for_layer(m + 1 == layers_)->evaluate(Y, -1, lw);
      p_.X = std::move(Y);
      p_.w = normalized_weights(lw, beta_for_survival(lw, survival_));
      e.evaluations += p_.n;
    }
    finish_frame(e, lw.maxCoeff(), p_.X, p_.w, p_.estimate, p_.recovery, p_.body);
    p_.motion.update(p_.estimate, e.degenerate);
    if (const auto moved = p_.limbs.run(f, p_.estimate, e); !moved.empty()) {
      p_.limbs.apply(p_.X, p_.estimate, moved);
      p_.motion.moved(p_.estimate, moved);
    }
    return e;
  }

 private:
  int layers_;  // before p_, whose particle count may depend on it (budget)
  Population p_;
  double survival_, shrink_;
};

}  // namespace

MOCAP_EXPORT_FILTER(AnnealedParticleFilter, "apf", "annealed particle filter (Deutscher & Reid)")

// spf: the standard particle filter (SIR; the paper's eq. 3-5 on the whole body).
//
// Each frame: resample the particles by their weights, propagate every DoF with Gaussian noise
// x + N(0, diag(sigma)), weigh each with the likelihood raised to a fixed power beta, and
// report the weighted mean (angles and the root's rotation averaged as such).
//
// Options ([filter] table):
//   particles   = 1000   number of particles
//   budget      = (none) likelihood evaluations per frame; when given, particles = budget
//   beta        = 20.0   fixed exponent of the likelihood (eq. 8 alone varies only within [1/e, 1])
//   sigma_scale = 1.0    propagation spread, in units of half the largest expected motion per DoF
//   motion      = "velocity"  the motion model: the root's position by its last displacement and
//                             every angle by damping x its last change; "root_velocity" the root
//                             alone; "random_walk" the paper's eq. 3 (Table 1). docs/trackers.md
//   damping     = 0.3    "velocity": the share of an angle's last change predicted
//   twist_reversion = 0.2  the share by which each *_twist DoF is pulled toward 0 a frame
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
      : p_(*s.body, *s.options, 1000, s.seed), beta_(s.options->get_in_range("beta", 20.0, 1e-3, 1e5)) {
    p_.limbs.set_log(s.log);
  }

  void reset(const Eigen::VectorXd& q) override { p_.reset(q, "spf"); }
  void correct(const Eigen::VectorXd& q) override { p_.correct(q, "spf"); }

  Estimate step(const FrameContext& f) override {
    p_.require_started();
    Rng rng(p_.seed, std::uint64_t(f.frame), rng_stage(RngStep::Resample), 0);
    Eigen::MatrixXd Y = resampled(p_.X, p_.w, p_.n, rng);
    p_.motion.predict(Y);
    propagate(Y, p_.sigma * p_.recovery.factor(), p_.body, p_.seed, std::uint64_t(f.frame),
              rng_stage(RngStep::Propagate));
    Eigen::VectorXd lw;
    f.evaluator->evaluate(Y, -1, lw);
    p_.X = std::move(Y);
    p_.w = normalized_weights(lw, beta_);
    Estimate e;
    e.evaluations = p_.n;
    finish_frame(e, lw.maxCoeff(), p_.X, p_.w, p_.estimate, p_.recovery, p_.body);
    p_.motion.update(p_.estimate, e.degenerate);
    if (const auto moved = p_.limbs.run(f, p_.estimate, e); !moved.empty()) {
      p_.limbs.apply(p_.X, p_.estimate, moved);
      p_.motion.moved(p_.estimate, moved);
    }
    return e;
  }

 private:
  Population p_;
  double beta_;
};

}  // namespace

MOCAP_EXPORT_FILTER(StandardParticleFilter, "spf", "standard particle filter (SIR, eq. 3-5)")

// The pieces every particle filter is built from: weights from log-likelihoods (with an
// annealing exponent), effective sample size and the APF's choice of exponent, systematic
// resampling, seeded propagation within joint limits, and estimates that average angles as
// angles and the root's orientation as a rotation.
//
// A particle set is an Eigen::MatrixXd with one column per particle (BodyModel::dof_count()
// rows). Random numbers come from mocap::Rng keyed by (seed, frame, stage, particle), so the
// result does not depend on the number of threads.
#pragma once

#include "mocap/body_model.h"
#include "mocap/config.h"
#include "mocap/filter.h"
#include "mocap/rng.h"

#include <Eigen/Core>

#include <algorithm>
#include <cstdint>
#include <vector>

namespace mocap {

/// w_j ∝ exp(beta * logw_j), normalised to sum 1, computed stably (the largest term is 1). If
/// every log weight is -inf or NaN the weights are uniform and `degenerate` is set.
Eigen::VectorXd normalized_weights(const Eigen::VectorXd& log_weights, double beta, bool* degenerate = nullptr);

/// 1 / sum w_j^2 for normalised weights.
double effective_sample_size(const Eigen::VectorXd& weights);

/// The annealing exponent beta for which the survival rate ESS(w^beta) / N is `survival`
/// (Deutscher & Reid), by bisection in [0, beta_max]; beta_max when even that keeps more.
double beta_for_survival(const Eigen::VectorXd& log_weights, double survival, double beta_max = 1e4);

/// Systematic resampling: N indices drawn in proportion to `weights` with one uniform number.
std::vector<int> systematic_resample(const Eigen::VectorXd& weights, int n, Rng& rng);

/// The columns of `particles` chosen by systematic resampling of `weights` (n of them).
Eigen::MatrixXd resampled(const Eigen::MatrixXd& particles, const Eigen::VectorXd& weights, int n, Rng& rng);

/// The trackers' shared answer to frames where no particle overlaps the data at all (every
/// log weight -1: the person left the volume, or the filter lost them): say so, hold the last
/// estimate, and widen the search (the spread doubles, up to 4x) until the person is found.
class Recovery {
 public:
  static constexpr const char* kNote =
      "no particle overlaps the data: holding the last estimate and widening the search";
  /// True when the frame is lost (and widens the search); false resets the spread.
  bool lost(double best_log_weight) {
    if (best_log_weight <= -1.0) {
      factor_ = std::min(4.0, factor_ * 2);
      return true;
    }
    factor_ = 1.0;
    return false;
  }
  double factor() const { return factor_; }
  void reset() { factor_ = 1.0; }

 private:
  double factor_ = 1.0;
};

/// A filter's starting set: n copies of `pose` (clamped into the limits) spread by `sigma`,
/// from the streams of stage rng_stage(Init, index).
Eigen::MatrixXd initial_particles(const BodyModel& body, const Eigen::VectorXd& pose, int n,
                                  const Eigen::VectorXd& sigma, std::uint64_t seed, std::uint32_t index = 0);

/// Closes a frame from the final particle set (X, w): the weighted mean becomes `estimate`, or,
/// when `recovery` finds the frame lost, the last estimate is held, the frame flagged and `w`
/// made uniform. Fills e.pose, e.best_log_weight, e.degenerate and e.note.
void finish_frame(Estimate& e, double best_log_weight, const Eigen::MatrixXd& X, Eigen::VectorXd& w,
                  Eigen::VectorXd& estimate, Recovery& recovery, const BodyModel& body);

/// An optional constant-velocity prediction of the root's position (the trackers' option
/// `root_velocity`, off by default: the paper's motion model is eq. 3's random walk). Before a
/// frame's propagation every particle's root translation moves by the estimate's displacement
/// over the last frame; a held (lost) frame stops it.
class RootVelocity {
 public:
  RootVelocity(const BodyModel& body, bool on);
  bool on() const { return on_; }
  void reset(const Eigen::VectorXd& pose);
  void predict(Eigen::MatrixXd& particles) const;
  void update(const Eigen::VectorXd& estimate, bool held);

 private:
  bool on_ = false;
  std::vector<int> dofs_;  // the root's translational DoFs
  Eigen::VectorXd last_, velocity_;
};

/// Adds N(0, sigma_i^2) to every DoF i with sigma_i > 0, each particle from its own stream
/// Rng(seed, frame, stage, j), then clamps into the joint limits.
void propagate(Eigen::MatrixXd& particles, const Eigen::VectorXd& sigma, const BodyModel& body, std::uint64_t seed,
               std::uint64_t frame, std::uint64_t stage);

/// The weighted mean state: translations averaged arithmetically, joint angles as circular
/// means, and the root's three rotational DoFs (if it has them) as the average rotation
/// (Markley's quaternion average), converted back to the body's angle convention.
Eigen::VectorXd weighted_mean(const Eigen::MatrixXd& particles, const Eigen::VectorXd& weights, const BodyModel& body);

/// Per-DoF initial spread: half the largest expected motion per frame (the paper's protocol).
Eigen::VectorXd default_sigma(const BodyModel& body);

/// What a tracker over one population of the whole body keeps between frames (SPF, APF), with
/// the options every such tracker takes from its [filter] table: `particles` (default
/// `default_n`), `sigma_scale` (on default_sigma) and `root_velocity`.
struct Population {
  Population(const BodyModel& body, const Config& options, std::int64_t default_n, std::uint64_t seed);
  /// Starts from pose q (checked, clamped into the limits; `who` names the tracker in errors):
  /// n particles around it, uniform weights, no recovery or velocity yet.
  void reset(const Eigen::VectorXd& q, const char* who);
  /// Throws mocap::Error if reset() was never called.
  void require_started() const;

  const BodyModel& body;
  std::uint64_t seed;
  int n;
  Eigen::VectorXd sigma;
  Eigen::MatrixXd X;
  Eigen::VectorXd w, estimate;
  Recovery recovery;
  RootVelocity velocity;
};

}  // namespace mocap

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

class Logger;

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

/// The trackers' motion model: what a particle is moved by before each frame's propagation.
/// Chosen by the [filter] option `motion`:
///  - "random_walk": the paper's eq. 3, x_t = x_{t-1} + N(0, Σ); no prediction.
///  - "root_velocity": the root's position moves by the estimate's displacement over the last
///    frame (also `root_velocity = true`, the option's older spelling).
///  - "velocity": as "root_velocity" for the root's position, and every angle moves by `damping`
///    times the estimate's change over the last frame (wrapped), a damped constant-velocity
///    model; propagate() then clamps into the joint limits.
/// A held (lost) frame stops the prediction until two frames are tracked again.
/// With `twist_reversion` r > 0, every twist DoF (named *_twist: about a limb's own axis, which
/// a round limb's silhouette hardly shows) is also pulled toward 0 by the share r each frame.
class MotionModel {
 public:
  enum class Kind { RandomWalk, RootVelocity, Velocity };
  MotionModel(const BodyModel& body, Kind kind, double damping = 1.0);
  /// From a [filter] table: `motion` (default `default_kind`), `damping` (0 ..= 1, default
  /// kDefaultDamping, for "velocity"), `twist_reversion` (0 ..= 1, default
  /// kDefaultTwistReversion) and the older `root_velocity`. Errors name the key.
  static MotionModel from_options(const BodyModel& body, const Config& options, Kind default_kind);
  void set_twist_reversion(double r) { reversion_ = r; }
  double twist_reversion() const { return reversion_; }
  static const char* name(Kind kind);
  Kind kind() const { return kind_; }
  double damping() const { return damping_; }
  void reset(const Eigen::VectorXd& pose);
  /// Adds the prediction to every particle: to every DoF it predicts, or only to those of
  /// `dofs` (HS-APF predicts each level's own DoFs at that level).
  void predict(Eigen::MatrixXd& particles, const std::vector<int>* dofs = nullptr) const;
  /// After a frame: the estimate, and whether the frame was held (lost).
  void update(const Eigen::VectorXd& estimate, bool held);
  /// After update(): the estimate's `dofs` were moved (a LimbSearch jump), which is not motion:
  /// those DoFs start again from `estimate` with no velocity.
  void moved(const Eigen::VectorXd& estimate, const std::vector<int>& dofs);
  /// After update(): the estimate `from` was corrected to `to` (Filter::correct). The velocity
  /// takes the correction as update() would have taken it had `to` been the estimate.
  void corrected(const Eigen::VectorXd& from, const Eigen::VectorXd& to);

 private:
  // The share of DoF d's last change that its velocity keeps: all of the root's position's, the
  // damping's of an angle's.
  double weight(int d) const;

  const BodyModel* body_;
  Kind kind_;
  double damping_;
  double reversion_ = 0;
  std::vector<int> dofs_;    // the DoFs it predicts
  std::vector<bool> twist_;  // per DoF: a twist (named *_twist)
  Eigen::VectorXd last_, velocity_;
};

/// Limb search: a tracker that has lost a limb seldom finds it again by local steps (an arm
/// held inside the torso's hull while the arm swings 90 degrees away). Every `limb_search`
/// frames (a [filter] option, 0: never), after the frame's estimate, pairs of DoFs are tried on a
/// `limb_search_steps` x `limb_search_steps` grid over `limb_search_window` of their ranges
/// around the estimate, the rest of the body as estimated, all in one batch scored with the
/// whole body. The pairs: each limb link's (every link but the root with three or more DoFs:
/// shoulders and hips) first two DoFs, and with `limb_search_distal` its first DoF with its
/// child's one DoF (the elbow, the knee). A pair whose best candidate beats the estimate's log
/// weight by more than `limb_search_margin` is a win, and the best win is taken (one pair a
/// frame: 1 + 49 x pairs evaluations, always). The particles then carry the new values (the next
/// frame's propagation spreads them), and the motion model starts those DoFs again.
/// Deterministic: no random numbers. Its evaluations count in the frame's.
class LimbSearch {
 public:
  /// `log` (may be null) hears each move at debug level.
  LimbSearch(const BodyModel& body, const Config& options, Logger* log = nullptr);
  void set_log(Logger* log) { log_ = log; }
  /// On frame f (when due and the frame was not lost): searches around `estimate` and moves it.
  /// Returns the DoFs it changed (empty: none); adds its evaluations to `e` (and the move to
  /// e.limbs_moved, e.pose).
  std::vector<int> run(const FrameContext& f, Eigen::VectorXd& estimate, Estimate& e) const;
  /// Sets `dofs` of a share (`limb_search_share`, every particle at 1) of X's particles, spread
  /// evenly over its columns, to estimate's values; the others keep theirs, so the next frame
  /// weighs both.
  void apply(Eigen::MatrixXd& X, const Eigen::VectorXd& estimate, const std::vector<int>& dofs) const;

 private:
  const BodyModel* body_;
  Logger* log_ = nullptr;
  int every_, steps_;
  double margin_, share_, window_, distal_window_;
  struct Pair {
    int a, b;          // the two DoFs searched together
    double window;     // the grid's span, a share of each DoF's range
    std::string name;  // for the log
  };
  std::vector<Pair> pairs_;
  double grid_value(const Dof& d, double window, double current, int i) const;
};

/// The shipped trackers' defaults: the damped constant-velocity model (the root's velocity keeps
/// every tracker on the runs; the angles' damped share helps the runs further at no cost on the
/// walks) and the twist prior; chosen on every CMU motion in ../shared/data
/// (configs/eval/motion-models.toml, docs/trackers.md, docs/RESULTS.md).
inline constexpr MotionModel::Kind kDefaultMotion = MotionModel::Kind::Velocity;
inline constexpr double kDefaultDamping = 0.3;
inline constexpr double kDefaultTwistReversion = 0.2;
/// Frames between limb searches (0: none): every frame, which lowers every tracker's error on
/// every CMU motion in ../shared/data (configs/eval/limb-search.toml, docs/RESULTS.md).
inline constexpr int kDefaultLimbSearch = 1;
/// The limb search's distal pairs (each searched link's flexion with its child's one DoF, the
/// elbows and knees), off by default: on every CMU motion in ../shared/data they lower every
/// tracker's summed error, SPF's most, which then passes APF on the walks
/// (configs/eval/limb-search-distal.toml, docs/trackers.md). Their window when on.
inline constexpr bool kDefaultLimbSearchDistal = false;
inline constexpr double kDefaultLimbSearchWindow = 0.5;
inline constexpr double kDefaultLimbSearchDistalWindow = 0.3;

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
/// `default_n`), `sigma_scale` (on default_sigma) and the motion model's (`motion`, `damping`,
/// `root_velocity`).
/// The number of particles a filter runs: the `particles` option (default `default_n`), or,
/// when the `budget` option (likelihood evaluations per frame) is given, budget divided by the
/// evaluations each particle costs a frame (APF: its layers), at least 1.
int particle_count(const Config& options, std::int64_t default_n, int evaluations_per_particle = 1);

/// Every particle (a column of X) moved by to - from (a rotational DoF by the shorter turn),
/// then clamped into the limits: a correction of the estimate carried by the whole cloud.
void shift_particles(Eigen::MatrixXd& X, const Eigen::VectorXd& from, const Eigen::VectorXd& to, const BodyModel& body);

struct Population {
  /// n = particle_count(options, default_n, evaluations_per_particle).
  Population(const BodyModel& body, const Config& options, std::int64_t default_n, std::uint64_t seed,
             int evaluations_per_particle = 1);
  /// Starts from pose q (checked, clamped into the limits; `who` names the tracker in errors):
  /// n particles around it, uniform weights, no recovery or velocity yet.
  void reset(const Eigen::VectorXd& q, const char* who);
  /// Throws mocap::Error if reset() was never called.
  void require_started() const;
  /// Filter::correct: the particles shifted by the estimate's correction to q (checked,
  /// clamped), the motion model told, the estimate q.
  void correct(const Eigen::VectorXd& q, const char* who);

  const BodyModel& body;
  std::uint64_t seed;
  int n;
  Eigen::VectorXd sigma;
  Eigen::MatrixXd X;
  Eigen::VectorXd w, estimate;
  Recovery recovery;
  MotionModel motion;
  LimbSearch limbs;
};

}  // namespace mocap

// hsapf: the hierarchical-structure annealed particle filter of Canton-Ferrer, Casas and
// Pardàs (section 4.1): structural annealing over the models H0 ⊂ H1 ⊂ ... of the SHBM.
//
// Each model H_i keeps its own particle set. Per frame:
//   - H0: its set is resampled, propagated with sigma on its DoFs (eq. 3) and weighed with
//     H0's likelihood (eq. 4; only H0's links are scored);
//   - H_i, i > 0: the crossover G (crossover.h) combines the filtered set of H_{i-1} with the
//     set of H_i from t-1, then propagation with diag(alpha^i sigma_H0, ..., sigma_Hi) (eq. 6)
//     and weighing with H_i's likelihood (eq. 7);
//   - back-propagation: the last model's filtered set is carried back through G into every
//     lower model (its variables are a superset of theirs), closing the loop;
//   - the estimate is the weighted mean of the last model's set (angles and the root's
//     rotation averaged as such).
// Weights are the likelihood raised to a power chosen, as in the APF, for a survival rate.
//
// Options ([filter] table):
//   particles    = [200, 400, 400]  particles of each model, one count per model (the paper's
//                                   Table 1 is [250, 500, 250], configs/eval/hsapf.toml; the last
//                                   model, whose set gives the estimate and which adds the elbows
//                                   and knees, gets more: docs/trackers.md)
//   budget       = (none)           likelihood evaluations per frame; when given, the counts
//                                   are scaled to it in particles' proportions
//   alpha        = 0.5              eq. 6's factor on variables filtered by earlier models
//   survival     = 0.2              target survival rate of each model's weights
//   high_pairing = 0.95             share of crossover pairs that are high-weight with high-weight
// (survival and high_pairing were chosen on CMU 02_01 rendered at 60 fps, 3 seeds: survival
// 0.5 / 0.3 / 0.2 gave 56 / 45 / 47 mm, and with high_pairing 0.95 instead of 0.8, 44 mm;
// docs/RESULTS.md.)
//   motion = "velocity"             the motion model: the root's position by its last displacement
//                                   and every angle by damping x its last change (each level
//                                   predicts the DoFs it adds); "root_velocity" the root alone;
//                                   "random_walk" the paper's eq. 3 (Table 1). docs/trackers.md
//   damping = 0.3                   "velocity": the share of an angle's last change predicted
//   twist_reversion = 0.2           the share by which each *_twist DoF is pulled toward 0 a frame
//   sigma_scale  = 1.0              sigma, in units of half the largest expected motion per DoF
#include "crossover.h"
#include "mocap/body_model.h"
#include "mocap/config.h"
#include "mocap/error.h"
#include "mocap/evaluator.h"
#include "mocap/particles.h"
#include "mocap/plugin.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace {

using namespace mocap;

class HierarchicalAnnealedFilter final : public Filter {
 public:
  explicit HierarchicalAnnealedFilter(const FilterSetup& s)
      : body_(*s.body),
        shbm_(*s.shbm),
        seed_(s.seed),
        alpha_(s.options->get_in_range("alpha", 0.5, 0.0, 1.0)),
        survival_(s.options->get_in_range("survival", 0.2, 0.01, 1.0)),
        high_(s.options->get_in_range("high_pairing", 0.95, 0.0, 1.0)),
        sigma_(default_sigma(body_) * s.options->get_in_range("sigma_scale", 1.0, 0.0, 100.0)),
        motion_(MotionModel::from_options(body_, *s.options, kDefaultMotion)),
        limbs_(body_, *s.options, s.log) {
    for (const double c : particle_counts(*s.options, shbm_.size())) n_.push_back(int(c));
  }

  void reset(const Eigen::VectorXd& q) override {
    body_.check_pose(q, "hsapf: initial pose");
    estimate_ = body_.clamp(q);
    X_.clear();
    w_.clear();
    for (int i = 0; i < shbm_.size(); ++i) {
      X_.push_back(initial_particles(body_, estimate_, n_[std::size_t(i)], sigma_, seed_, std::uint32_t(i)));
      w_.push_back(Eigen::VectorXd::Constant(n_[std::size_t(i)], 1.0 / n_[std::size_t(i)]));
    }
    recovery_.reset();
    motion_.reset(estimate_);
  }

  void correct(const Eigen::VectorXd& q) override {
    if (X_.empty()) throw Error("correct() before reset()");
    body_.check_pose(q, "hsapf: corrected pose");
    const Eigen::VectorXd to = body_.clamp(q);
    for (Eigen::MatrixXd& X : X_) shift_particles(X, estimate_, to, body_);
    motion_.corrected(estimate_, to);
    estimate_ = to;
  }

  Estimate step(const FrameContext& f) override {
    if (X_.empty()) throw Error("step() before reset()");
    const int m = shbm_.size();
    const auto frame = std::uint64_t(f.frame);
    Estimate e;
    Eigen::VectorXd lw;
    for (int i = 0; i < m; ++i) {
      const int n = n_[std::size_t(i)];
      Eigen::MatrixXd Y;
      if (i == 0) {
        Rng rng(seed_, frame, rng_stage(RngStep::Resample, 0), 0);
        Y = resampled(X_[0], w_[0], n, rng);
      } else {
        Y = hsapf::crossover(X_[std::size_t(i - 1)], w_[std::size_t(i - 1)], X_[std::size_t(i)], w_[std::size_t(i)],
                             shbm_.level(i - 1).dofs, n, high_, seed_, frame,
                             rng_stage(RngStep::Crossover, std::uint32_t(i)));
      }
      // The DoFs this level adds come from the last frame's posterior and are predicted here;
      // the ones it shares with the level below were predicted there.
      motion_.predict(Y, &shbm_.level(i).new_dofs);
      propagate(Y, hsapf::level_sigma(shbm_, i, sigma_, alpha_) * recovery_.factor(), body_, seed_, frame,
                rng_stage(RngStep::Propagate, std::uint32_t(i)));
      f.for_layer(i + 1 == m)->evaluate(Y, i, lw);
      X_[std::size_t(i)] = std::move(Y);
      w_[std::size_t(i)] = normalized_weights(lw, beta_for_survival(lw, survival_));
      e.evaluations += n;
    }
    const Eigen::MatrixXd& last = X_.back();
    const Eigen::VectorXd& wl = w_.back();
    finish_frame(e, lw.maxCoeff(), last, w_.back(), estimate_, recovery_, body_);
    motion_.update(estimate_, e.degenerate);
    if (e.degenerate) {
      for (auto& w : w_) w.setConstant(1.0 / double(w.size()));
      return e;
    }
    // Back-propagation through G: every lower model takes its variables from the last model's
    // filtered set (drawn by weight); its own previous values are replaced entirely.
    for (int i = 0; i + 1 < m; ++i) {
      X_[std::size_t(i)] = hsapf::crossover(last, wl, X_[std::size_t(i)], w_[std::size_t(i)], shbm_.level(m - 1).dofs,
                                            n_[std::size_t(i)], 1.0, seed_, frame,
                                            rng_stage(RngStep::Crossover, std::uint32_t(100 + i)));
      w_[std::size_t(i)].setConstant(1.0 / n_[std::size_t(i)]);
    }
    if (const auto moved = limbs_.run(f, estimate_, e); !moved.empty()) {
      for (auto& X : X_) limbs_.apply(X, estimate_, moved);
      motion_.moved(estimate_, moved);
    }
    return e;
  }

 private:
  static std::vector<double> particle_counts(const Config& o, int models) {
    std::vector<double> c = models == 3 ? std::vector<double>{200, 400, 400}
                                        : std::vector<double>(std::size_t(models), std::floor(1000.0 / models));
    c = o.get<std::vector<double>>("particles", c);
    if (int(c.size()) != models)
      o.fail("particles", "needs one count per model of the hierarchy (" + std::to_string(models) + " models), got " +
                              std::to_string(c.size()));
    for (double v : c)
      if (!(v >= 1 && v <= 1e7 && v == std::floor(v)))
        o.fail("particles", "counts must be whole numbers from 1 to 10,000,000");
    if (o.has("budget")) {
      const double b = double(o.get_in_range("budget", std::int64_t(1000), 1, 100'000'000));
      double total = 0;
      for (const double v : c) total += v;
      // Largest remainders: the counts add up to the budget exactly (each at least 1).
      std::vector<double> share(c.size());
      double given = 0;
      for (std::size_t i = 0; i < c.size(); ++i) {
        share[i] = c[i] * b / total;
        c[i] = std::clamp(std::floor(share[i]), 1.0, 1e7);
        given += c[i];
      }
      std::vector<std::size_t> order(c.size());
      for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
      std::stable_sort(order.begin(), order.end(), [&](std::size_t x, std::size_t y) {
        return share[x] - std::floor(share[x]) > share[y] - std::floor(share[y]);
      });
      for (std::size_t k = 0; given < b && k < order.size(); ++k, given += 1) c[order[k]] += 1;
    }
    return c;
  }

  const BodyModel& body_;
  const Shbm& shbm_;
  std::uint64_t seed_;
  double alpha_, survival_, high_;
  Eigen::VectorXd sigma_;
  std::vector<int> n_;
  std::vector<Eigen::MatrixXd> X_;
  std::vector<Eigen::VectorXd> w_;
  Eigen::VectorXd estimate_;
  Recovery recovery_;
  MotionModel motion_;
  LimbSearch limbs_;
};

}  // namespace

MOCAP_EXPORT_FILTER(HierarchicalAnnealedFilter, "hsapf",
                    "hierarchical-structure annealed PF (Canton-Ferrer et al.) over the SHBM")

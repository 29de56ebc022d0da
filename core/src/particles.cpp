#include "mocap/particles.h"

#include "mocap/error.h"
#include "mocap/evaluator.h"
#include "mocap/log.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <fmt/format.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <numbers>

namespace mocap {

namespace {

// The largest finite log weight (-inf if none).
double finite_max(const Eigen::VectorXd& lw) {
  double mx = -std::numeric_limits<double>::infinity();
  for (Eigen::Index j = 0; j < lw.size(); ++j)
    if (std::isfinite(lw[j])) mx = std::max(mx, lw[j]);
  return mx;
}

// lw - mx, and -inf for a weight that is not finite (mx finite).
Eigen::VectorXd offsets(const Eigen::VectorXd& lw, double mx) {
  Eigen::VectorXd d(lw.size());
  for (Eigen::Index j = 0; j < lw.size(); ++j)
    d[j] = std::isfinite(lw[j]) ? lw[j] - mx : -std::numeric_limits<double>::infinity();
  return d;
}

// w = e^(beta d) / its sum, 0 where d = -inf and where beta d < -750 (e^x is 0 below -745.2);
// the largest d is 0, so the sum is at least 1. The exponentials in parallel (each on its own),
// the sum in particle order: the same bits on any number of threads.
void exp_normalised(const Eigen::VectorXd& d, double beta, Eigen::VectorXd& w) {
  const Eigen::Index n = d.size();
  w.resize(n);
  tbb::parallel_for(tbb::blocked_range<Eigen::Index>(0, n, 512), [&](const tbb::blocked_range<Eigen::Index>& r) {
    for (Eigen::Index j = r.begin(); j != r.end(); ++j) {
      const double x = beta * d[j];
      w[j] = d[j] > -std::numeric_limits<double>::infinity() && x >= -750.0 ? std::exp(x) : 0.0;
    }
  });
  double sum = 0;
  for (Eigen::Index j = 0; j < n; ++j) sum += w[j];
  w /= sum;
}

}  // namespace

Eigen::VectorXd normalized_weights(const Eigen::VectorXd& lw, double beta, bool* degenerate) {
  const Eigen::Index n = lw.size();
  if (n == 0) throw Error("particles: no particles to weigh");
  const double mx = finite_max(lw);
  Eigen::VectorXd w(n);
  if (!std::isfinite(mx)) {
    w.setConstant(1.0 / double(n));
    if (degenerate) *degenerate = true;
    return w;
  }
  exp_normalised(offsets(lw, mx), beta, w);
  if (degenerate) *degenerate = false;
  return w;
}

double effective_sample_size(const Eigen::VectorXd& w) { return 1.0 / w.squaredNorm(); }

namespace {

// e^x for -708 <= x <= 0 within 1e-12 relative (3e-13 measured; its Taylor polynomial of
// degree 10 in Estrin's form after x = k ln 2 + r, |r| <= ln 2 / 2), and e^-708 (3e-308)
// below, into e[0, n) for x = b d[j]; without branches, so that it vectorises (particles.cpp
// is built with -fno-trapping-math for it, core/CMakeLists.txt), compiled for AVX2 too.
__attribute__((target_clones("arch=x86-64-v3", "default"))) void approx_exps(const double* __restrict d,
                                                                             double* __restrict e, Eigen::Index n,
                                                                             double b) {
  constexpr double log2e = 1.4426950408889634, ln2_hi = 6.93147180369123816490e-01,
                   ln2_lo = 1.90821492927058770002e-10;  // k ln2_hi is exact for |k| < 2^21
  for (Eigen::Index j = 0; j < n; ++j) {
    const double x = std::max(b * d[j], -708.0);
    // k = x log2(e) rounded, by the magic number 1.5 2^52, in whose binade the low bits of the
    // double are k itself (two's complement); 2^k is built from them.
    const double t = x * log2e + 0x1.8p52;
    const double kf = t - 0x1.8p52;
    const double r = (x - kf * ln2_hi) - kf * ln2_lo;
    const double r2 = r * r, r4 = r2 * r2;
    const double a0 = 1.0 + r, a1 = 0.5 + r * (1.0 / 6), a2 = 1.0 / 24 + r * (1.0 / 120),
                 a3 = 1.0 / 720 + r * (1.0 / 5040), a4 = 1.0 / 40320 + r * (1.0 / 362880), a5 = 1.0 / 3628800;
    const double p = (a0 + a1 * r2) + (a2 + a3 * r2) * r4 + (a4 + a5 * r2) * (r4 * r4);
    e[j] = p * std::bit_cast<double>((std::bit_cast<std::uint64_t>(t) + 1023) << 52);  // k >= -1021
  }
}

}  // namespace

double beta_for_survival(const Eigen::VectorXd& lw, double survival, double beta_max) {
  if (!(survival > 0 && survival <= 1))
    throw Error(fmt::format("particles: survival rate {} must lie in (0, 1]", survival));
  const Eigen::Index n = lw.size();
  const double mx = finite_max(lw);
  // The bisection's decisions are those of the rate of normalized_weights(lw, beta), and so is
  // the beta found, bit for bit. Each trial first takes the rate from approx_exps: where it is
  // farther from `survival` than a margin far above its error (1e-12 a term, the sums'
  // rounding, terms below e^-708 taken as e^-708 against a sum of at least 1), that decides.
  // Only the trials near the answer (a fifth of the 60) compute the rate as normalized_weights
  // does (exp_normalised), without its allocations and its search for the largest weight.
  // Degenerate cases (no particle, no finite weight, beta_max <= 0) go through
  // normalized_weights itself.
  const bool plain = n == 0 || !std::isfinite(mx) || !(beta_max > 0);
  // lw - max, and -inf for a weight that is not finite: every trial beta is > 0, so its exact
  // term is 0 and its approximate one e^-708.
  const Eigen::VectorXd d = plain ? Eigen::VectorXd() : offsets(lw, mx);
  Eigen::VectorXd w(plain ? 0 : n);
  auto rate = [&](double b) {
    if (plain) return effective_sample_size(normalized_weights(lw, b)) / double(n);
    exp_normalised(d, b, w);
    return effective_sample_size(w) / double(n);
  };
  // (sum w)^2 / (n sum w^2) from approx_exp; the sum of w is at least 1 (the largest term is e^0).
  const double margin = 1e-9 + 16.0 * double(n) * 0x1p-53;  // relative
  auto decided = [&](double b, bool& above) {
    if (plain) return false;
    approx_exps(d.data(), w.data(), n, b);
    const double t1 = w.sum(), t2 = w.squaredNorm();
    const double r = t1 * t1 / (t2 * double(n));
    above = r >= survival * (1 + margin);
    return above || r < survival * (1 - margin);
  };
  auto survives = [&](double b) {
    bool above = false;
    return decided(b, above) ? above : rate(b) >= survival;
  };
  if (survives(beta_max)) return beta_max;
  double lo = 0, hi = beta_max;
  for (int it = 0; it < 60; ++it) {
    const double mid = 0.5 * (lo + hi);
    (survives(mid) ? lo : hi) = mid;
  }
  return lo;
}

std::vector<int> systematic_resample(const Eigen::VectorXd& w, int n, Rng& rng) {
  std::vector<int> idx(std::size_t(std::max(n, 0)));
  const double step = 1.0 / n;
  double u = rng.uniform() * step, cum = w[0];
  int j = 0;
  for (int k = 0; k < n; ++k) {
    while (u > cum && j + 1 < w.size()) cum += w[++j];
    idx[std::size_t(k)] = j;
    u += step;
  }
  return idx;
}

Eigen::MatrixXd resampled(const Eigen::MatrixXd& X, const Eigen::VectorXd& w, int n, Rng& rng) {
  const std::vector<int> idx = systematic_resample(w, n, rng);
  Eigen::MatrixXd Y(X.rows(), n);
  for (int j = 0; j < n; ++j) Y.col(j) = X.col(idx[std::size_t(j)]);
  return Y;
}

void propagate(Eigen::MatrixXd& X, const Eigen::VectorXd& sigma, const BodyModel& body, std::uint64_t seed,
               std::uint64_t frame, std::uint64_t stage) {
  const int d = body.dof_count();
  // Each particle from its own stream, so in parallel (the caller's task arena) and the same on
  // any number of threads.
  tbb::parallel_for(tbb::blocked_range<Eigen::Index>(0, X.cols(), 64), [&](const tbb::blocked_range<Eigen::Index>& r) {
    for (Eigen::Index j = r.begin(); j != r.end(); ++j) {
      Rng rng(seed, frame, stage, std::uint64_t(j));
      for (int i = 0; i < d; ++i) {
        const double z = rng.normal();  // drawn for every DoF, so streams do not depend on sigma's zeros
        if (sigma[i] > 0) X(i, j) += sigma[i] * z;
        const Dof& dof = body.dofs()[std::size_t(i)];
        X(i, j) = std::clamp(X(i, j), dof.min, dof.max);
      }
    }
  });
}

Eigen::MatrixXd initial_particles(const BodyModel& body, const Eigen::VectorXd& pose, int n,
                                  const Eigen::VectorXd& sigma, std::uint64_t seed, std::uint32_t index) {
  Eigen::MatrixXd X = body.clamp(pose).replicate(1, n);
  propagate(X, sigma, body, seed, 0, rng_stage(RngStep::Init, index));
  return X;
}

void finish_frame(Estimate& e, double best_log_weight, const Eigen::MatrixXd& X, Eigen::VectorXd& w,
                  Eigen::VectorXd& estimate, Recovery& recovery, const BodyModel& body) {
  e.best_log_weight = best_log_weight;
  if (recovery.lost(best_log_weight)) {
    e.degenerate = true;
    e.note = Recovery::kNote;
    w.setConstant(1.0 / double(w.size()));
  } else {
    estimate = weighted_mean(X, w, body);
  }
  e.pose = estimate;
}

MotionModel::MotionModel(const BodyModel& body, Kind kind, double damping)
    : body_(&body), kind_(kind), damping_(damping) {
  if (kind_ == Kind::RootVelocity && body.link_count() > 0) {
    for (const int d : body.links()[0].dofs)
      if (!body.dofs()[std::size_t(d)].rotational()) dofs_.push_back(d);
  } else if (kind_ == Kind::Velocity) {
    for (int d = 0; d < body.dof_count(); ++d) dofs_.push_back(d);
  }
  velocity_ = Eigen::VectorXd::Zero(body.dof_count());
  for (const auto& d : body.dofs()) twist_.push_back(d.name.ends_with("_twist"));
}

MotionModel MotionModel::from_options(const BodyModel& body, const Config& o, Kind default_kind) {
  Kind kind = default_kind;
  if (o.has("motion")) {
    const std::string m = o.require<std::string>("motion");
    if (m == "random_walk") kind = Kind::RandomWalk;
    else if (m == "root_velocity") kind = Kind::RootVelocity;
    else if (m == "velocity") kind = Kind::Velocity;
    else o.fail("motion", "'" + m + "' is not one of random_walk, root_velocity, velocity");
  }
  if (o.has("root_velocity")) {
    const bool on = o.require<bool>("root_velocity");
    if (o.has("motion") && on && kind != Kind::RootVelocity)
      o.fail("root_velocity", "contradicts motion = \"" + std::string(name(kind)) + "\"");
    if (on) kind = Kind::RootVelocity;
    else if (!o.has("motion") && kind == Kind::RootVelocity) kind = Kind::RandomWalk;
  }
  const double damping = o.get_in_range("damping", kDefaultDamping, 0.0, 1.0);
  MotionModel m(body, kind, damping);
  m.set_twist_reversion(o.get_in_range("twist_reversion", kDefaultTwistReversion, 0.0, 1.0));
  return m;
}

const char* MotionModel::name(Kind kind) {
  switch (kind) {
    case Kind::RandomWalk:
      return "random_walk";
    case Kind::RootVelocity:
      return "root_velocity";
    case Kind::Velocity:
      return "velocity";
  }
  return "?";
}

namespace {

// A DoF's change from `from` to `to`; a rotation's by the shorter turn.
double dof_change(const Dof& dof, double from, double to) {
  return dof.rotational() ? std::remainder(to - from, 2 * std::numbers::pi) : to - from;
}

}  // namespace

double MotionModel::weight(int d) const {
  const Dof& dof = body_->dofs()[std::size_t(d)];
  return dof.link == 0 && !dof.rotational() ? 1.0 : damping_;
}

void MotionModel::reset(const Eigen::VectorXd& pose) {
  last_ = pose;
  velocity_.setZero();
}

void MotionModel::predict(Eigen::MatrixXd& particles, const std::vector<int>* dofs) const {
  auto one = [&](int d) {
    if (velocity_[d] != 0) particles.row(d).array() += velocity_[d];
    if (reversion_ > 0 && twist_[std::size_t(d)]) particles.row(d) *= 1.0 - reversion_;
  };
  if (dofs)
    for (const int d : *dofs) one(d);
  else
    for (int d = 0; d < int(particles.rows()); ++d) one(d);
}

void MotionModel::update(const Eigen::VectorXd& estimate, bool held) {
  if (dofs_.empty()) return;
  for (const int d : dofs_) {
    if (held || last_.size() == 0) {
      velocity_[d] = 0;
      continue;
    }
    // The root's position keeps its whole displacement (a body in flight keeps going); the
    // angles, whose per-frame estimates are noisier, a damped share.
    velocity_[d] = weight(d) * dof_change(body_->dofs()[std::size_t(d)], last_[d], estimate[d]);
  }
  last_ = estimate;
}

void MotionModel::moved(const Eigen::VectorXd& estimate, const std::vector<int>& dofs) {
  if (last_.size() != estimate.size()) return;
  for (const int d : dofs) {
    last_[d] = estimate[d];
    velocity_[d] = 0;
  }
}

void MotionModel::corrected(const Eigen::VectorXd& from, const Eigen::VectorXd& to) {
  if (last_.size() != to.size()) return;
  for (const int d : dofs_) {
    // Had `to` been the estimate, update() would have made the velocity differ by this.
    velocity_[d] += weight(d) * dof_change(body_->dofs()[std::size_t(d)], from[d], to[d]);
  }
  last_ = to;
}

LimbSearch::LimbSearch(const BodyModel& body, const Config& o, Logger* log)
    : body_(&body),
      log_(log),
      every_(int(o.get_in_range("limb_search", std::int64_t(kDefaultLimbSearch), 0, 1'000'000))),
      steps_(int(o.get_in_range("limb_search_steps", std::int64_t(7), 2, 41))),
      margin_(o.get_in_range("limb_search_margin", 0.01, 0.0, 10.0)),
      share_(o.get_in_range("limb_search_share", 1.0, 0.0, 1.0)),
      window_(o.get_in_range("limb_search_window", kDefaultLimbSearchWindow, 0.01, 1.0)),
      distal_window_(o.get_in_range("limb_search_distal_window", kDefaultLimbSearchDistalWindow, 0.01, 1.0)) {
  // Every link below the root with three or more DoFs (shoulders and hips), or those named.
  std::vector<int> links;
  if (o.has("limb_search_links")) {
    for (const auto& name : o.get<std::vector<std::string>>("limb_search_links", {})) {
      const int link = body.link_index(name);
      if (link <= 0)
        o.fail("limb_search_links", fmt::format("body '{}' has no link '{}' below its root", body.name(), name));
      if (body.links()[std::size_t(link)].dofs.size() < 2)
        o.fail("limb_search_links", fmt::format("link '{}' has fewer than two DoFs to search", name));
      links.push_back(link);
    }
  } else {
    for (int l = 1; l < body.link_count(); ++l)
      if (body.links()[std::size_t(l)].dofs.size() >= 3) links.push_back(l);
  }
  for (const int l : links) {
    const Link& link = body.links()[std::size_t(l)];
    pairs_.push_back({link.dofs[0], link.dofs[1], window_, link.name});
  }
  // The distal pairs: a searched link's first DoF (the shoulder's or the hip's flexion) with the
  // one DoF of its only child (the elbow, the knee). Together they swing the whole limb and
  // bend it, the walk's and the run's arm and leg motion, which the first pair cannot reach.
  if (o.get<bool>("limb_search_distal", kDefaultLimbSearchDistal)) {
    for (const int l : links) {
      const Link& link = body.links()[std::size_t(l)];
      int child = -1, children = 0;
      for (int c = 0; c < body.link_count(); ++c)
        if (body.links()[std::size_t(c)].parent == l) child = c, ++children;
      if (children != 1 || body.links()[std::size_t(child)].dofs.size() != 1) continue;
      const Link& below = body.links()[std::size_t(child)];
      pairs_.push_back({link.dofs[0], below.dofs[0], distal_window_, link.name + " and " + below.name});
    }
  }
}

double LimbSearch::grid_value(const Dof& d, double window, double current, int i) const {
  // steps_ values across `window` of the DoF's range around its current value, shifted to stay
  // within the limits.
  const double half = 0.5 * window * (d.max - d.min);
  const double lo = std::clamp(current - half, d.min, d.max - 2 * half);
  return lo + 2 * half * i / (steps_ - 1);
}

std::vector<int> LimbSearch::run(const FrameContext& f, Eigen::VectorXd& estimate, Estimate& e) const {
  if (every_ <= 0 || pairs_.empty() || e.degenerate || f.frame % every_ != 0) return {};
  const BodyModel& body = *body_;
  const int per = steps_ * steps_;
  // Column 0 the estimate, then each pair's grid with the rest of the body as estimated.
  Eigen::MatrixXd Q = estimate.replicate(1, 1 + Eigen::Index(pairs_.size()) * per);
  for (std::size_t k = 0; k < pairs_.size(); ++k) {
    const Pair& p = pairs_[k];
    const Dof &a = body.dofs()[std::size_t(p.a)], &b = body.dofs()[std::size_t(p.b)];
    for (int i = 0; i < steps_; ++i)
      for (int j = 0; j < steps_; ++j) {
        const Eigen::Index col = 1 + Eigen::Index(k) * per + i * steps_ + j;
        Q(p.a, col) = grid_value(a, p.window, estimate[p.a], i);
        Q(p.b, col) = grid_value(b, p.window, estimate[p.b], j);
      }
  }
  Eigen::VectorXd lw;
  f.evaluator->evaluate(Q, -1, lw);
  e.evaluations += Q.cols();
  // The candidate that beats the estimate most, if by more than the margin. One pair alone: the
  // others, if still lost, are found on the next search (limbs moved together can interfere,
  // and checking that would cost a variable number of evaluations).
  Eigen::Index best = 0;
  lw.tail(lw.size() - 1).maxCoeff(&best);
  const Eigen::Index col = best + 1;
  const double gain = lw[col] - lw[0];
  if (!(gain > margin_)) return {};
  const Pair& p = pairs_[std::size_t(best / per)];
  const std::vector<int> changed = {p.a, p.b};
  for (const int d : changed) estimate[d] = Q(d, col);
  e.pose = estimate;
  e.limbs_moved += 1;
  if (log_) log_->debug(fmt::format("frame {}: limb search moved {} (+{:.3f})", f.frame, p.name, gain));
  return changed;
}

void LimbSearch::apply(Eigen::MatrixXd& X, const Eigen::VectorXd& estimate, const std::vector<int>& dofs) const {
  // Column j is moved when floor((j + 1) share) > floor(j share): round(share n) of them, evenly.
  for (Eigen::Index j = 0; j < X.cols(); ++j) {
    if (!(std::floor(double(j + 1) * share_) > std::floor(double(j) * share_))) continue;
    for (const int d : dofs) X(d, j) = estimate[d];
  }
}

Eigen::VectorXd default_sigma(const BodyModel& body) {
  Eigen::VectorXd s(body.dof_count());
  for (int i = 0; i < body.dof_count(); ++i) s[i] = 0.5 * body.dofs()[std::size_t(i)].motion;
  return s;
}

namespace {

Eigen::Vector3d axis_of(const Dof& d) {
  const Eigen::Vector3d a = d.type == DofType::Rx   ? Eigen::Vector3d::UnitX()
                            : d.type == DofType::Ry ? Eigen::Vector3d::UnitY()
                                                    : Eigen::Vector3d::UnitZ();
  return a * d.sign;
}

int axis_index(const Dof& d) { return d.type == DofType::Rx ? 0 : d.type == DofType::Ry ? 1 : 2; }

double wrap(double a) { return std::remainder(a, 2 * std::numbers::pi); }

}  // namespace

Eigen::VectorXd weighted_mean(const Eigen::MatrixXd& X, const Eigen::VectorXd& w, const BodyModel& body) {
  const int d = body.dof_count();
  Eigen::VectorXd m(d);
  // Each DoF's mean on its own (in parallel: the angles' sines and cosines are most of the
  // time), its sums in particle order, so the same on any number of threads.
  tbb::parallel_for(0, d, [&](int i) {
    const Dof& dof = body.dofs()[std::size_t(i)];
    if (!dof.rotational()) {
      m[i] = X.row(i).dot(w);
    } else {
      double s = 0, c = 0;
      for (Eigen::Index j = 0; j < X.cols(); ++j) {
        s += w[j] * std::sin(X(i, j));
        c += w[j] * std::cos(X(i, j));
      }
      m[i] = std::atan2(s, c);
    }
  });
  // The root's orientation as a rotation: the principal eigenvector of sum w q q^T.
  std::vector<int> rot;
  for (const int i : body.links()[0].dofs)
    if (body.dofs()[std::size_t(i)].rotational()) rot.push_back(i);
  if (rot.size() == 3) {
    const Dof &a = body.dofs()[std::size_t(rot[0])], &b = body.dofs()[std::size_t(rot[1])],
              &c = body.dofs()[std::size_t(rot[2])];
    if (axis_index(a) != axis_index(b) && axis_index(b) != axis_index(c) && axis_index(a) != axis_index(c)) {
      Eigen::Matrix4d M = Eigen::Matrix4d::Zero();
      for (Eigen::Index j = 0; j < X.cols(); ++j) {
        const Eigen::Quaterniond q = Eigen::AngleAxisd(X(rot[0], j), axis_of(a)) *
                                     Eigen::AngleAxisd(X(rot[1], j), axis_of(b)) *
                                     Eigen::AngleAxisd(X(rot[2], j), axis_of(c));
        const Eigen::Vector4d v(q.w(), q.x(), q.y(), q.z());
        M += w[j] * v * v.transpose();
      }
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> es(M);
      const Eigen::Vector4d v = es.eigenvectors().col(3);
      const Eigen::Matrix3d R = Eigen::Quaterniond(v[0], v[1], v[2], v[3]).normalized().toRotationMatrix();
      // Back to angles about the DoFs' axes; of the two solutions take the one nearest the
      // circular means.
      const Eigen::Vector3d e = R.eulerAngles(axis_index(a), axis_index(b), axis_index(c));
      const Eigen::Vector3d alt(e[0] + std::numbers::pi, std::numbers::pi - e[1], e[2] + std::numbers::pi);
      // Eigen's angles suit a proper (x-y-z style) sequence; check both against R.
      auto angles_of = [&](const Eigen::Vector3d& t) {
        return Eigen::Vector3d(wrap(t[0] * a.sign), wrap(t[1] * b.sign), wrap(t[2] * c.sign));
      };
      const Eigen::Vector3d near(m[rot[0]], m[rot[1]], m[rot[2]]);
      auto dist = [&](const Eigen::Vector3d& t) {
        double s = 0;
        for (int k = 0; k < 3; ++k) s += std::abs(wrap(t[k] - near[k]));
        return s;
      };
      const Eigen::Vector3d s1 = angles_of(e), s2 = angles_of(alt);
      const Eigen::Vector3d best = dist(s1) <= dist(s2) ? s1 : s2;
      for (int k = 0; k < 3; ++k) m[rot[std::size_t(k)]] = best[k];
    }
  }
  return body.clamp(m);
}

int particle_count(const Config& o, std::int64_t default_n, int evaluations_per_particle) {
  const std::int64_t n = o.get_in_range("particles", default_n, 1, 10'000'000);
  if (!o.has("budget")) return int(n);
  const std::int64_t b = o.get_in_range("budget", std::int64_t(1000), 1, 100'000'000);
  return int(std::clamp<std::int64_t>(std::llround(double(b) / std::max(1, evaluations_per_particle)), 1, 10'000'000));
}

Population::Population(const BodyModel& b, const Config& o, std::int64_t default_n, std::uint64_t s,
                       int evaluations_per_particle)
    : body(b),
      seed(s),
      n(particle_count(o, default_n, evaluations_per_particle)),
      sigma(default_sigma(b) * o.get_in_range("sigma_scale", 1.0, 0.0, 100.0)),
      motion(MotionModel::from_options(b, o, kDefaultMotion)),
      limbs(b, o) {}

void Population::reset(const Eigen::VectorXd& q, const char* who) {
  body.check_pose(q, std::string(who) + ": initial pose");
  estimate = body.clamp(q);
  X = initial_particles(body, estimate, n, sigma, seed);
  w = Eigen::VectorXd::Constant(n, 1.0 / n);
  recovery.reset();
  motion.reset(estimate);
}

void shift_particles(Eigen::MatrixXd& X, const Eigen::VectorXd& from, const Eigen::VectorXd& to,
                     const BodyModel& body) {
  for (int d = 0; d < body.dof_count(); ++d) {
    const Dof& dof = body.dofs()[std::size_t(d)];
    const double change = dof_change(dof, from[d], to[d]);
    if (change == 0) continue;
    X.row(d) = (X.row(d).array() + change).cwiseMax(dof.min).cwiseMin(dof.max);
  }
}

void Population::correct(const Eigen::VectorXd& q, const char* who) {
  require_started();
  body.check_pose(q, std::string(who) + ": corrected pose");
  const Eigen::VectorXd to = body.clamp(q);
  shift_particles(X, estimate, to, body);
  motion.corrected(estimate, to);
  estimate = to;
}

void Population::require_started() const {
  if (X.cols() == 0) throw Error("step() before reset()");
}

}  // namespace mocap

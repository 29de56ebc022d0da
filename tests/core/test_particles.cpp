// Particle filter building blocks against hand-worked cases.
#include "mocap/error.h"
#include "mocap/particles.h"
#include "support/test_paths.h"

#include <doctest/doctest.h>
#include <Eigen/Geometry>
#include <tbb/task_arena.h>

#include <numbers>

using namespace mocap;

namespace {
const BodyModel& body() {
  static const BodyModel b = BodyModel::load(test::config_dir() / "body" / "default.toml");
  return b;
}
constexpr double kPi = std::numbers::pi;
}  // namespace

TEST_CASE("weights from log-likelihoods, with beta, stable, never NaN") {
  const Eigen::VectorXd lw = (Eigen::VectorXd(3) << -1.0, -0.5, 0.0).finished();
  const Eigen::VectorXd w = normalized_weights(lw, 2.0);
  const double z = std::exp(-2.0) + std::exp(-1.0) + 1.0;
  CHECK(w[0] == doctest::Approx(std::exp(-2.0) / z));
  CHECK(w[2] == doctest::Approx(1.0 / z));
  // Huge beta: still finite, all the mass on the best.
  const Eigen::VectorXd h = normalized_weights(lw, 1e6);
  CHECK(h[2] == doctest::Approx(1.0));
  CHECK(h.allFinite());
  bool degenerate = false;
  const Eigen::VectorXd u =
      normalized_weights(Eigen::VectorXd::Constant(4, -std::numeric_limits<double>::infinity()), 1.0, &degenerate);
  CHECK(degenerate);
  CHECK(u[0] == doctest::Approx(0.25));
  CHECK(effective_sample_size(Eigen::VectorXd::Constant(8, 0.125)) == doctest::Approx(8));
}

TEST_CASE("APF beta search hits the survival rate") {
  Eigen::VectorXd lw(200);
  for (int j = 0; j < 200; ++j) lw[j] = -std::abs(std::sin(0.37 * j));
  const double b = beta_for_survival(lw, 0.5);
  CHECK(effective_sample_size(normalized_weights(lw, b)) / 200.0 == doctest::Approx(0.5).epsilon(1e-6));
  // Equal weights survive whatever beta: the largest allowed is returned.
  CHECK(beta_for_survival(Eigen::VectorXd::Constant(10, -0.3), 0.5, 100.0) == 100.0);
  CHECK_THROWS_AS(beta_for_survival(lw, 0.0), Error);
}

TEST_CASE("APF beta search: the same beta as a plain bisection on normalized_weights, on any thread count") {
  // A plain reference: the bisection on the rate of normalized_weights itself.
  auto plain = [](const Eigen::VectorXd& lw, double survival, double beta_max) {
    auto rate = [&](double b) { return effective_sample_size(normalized_weights(lw, b)) / double(lw.size()); };
    if (rate(beta_max) >= survival) return beta_max;
    double lo = 0, hi = beta_max;
    for (int it = 0; it < 60; ++it) (rate(0.5 * (lo + hi)) >= survival ? lo : hi) = 0.5 * (lo + hi);
    return lo;
  };
  // Log weights spread over 10^4 (most terms underflow for the early trial betas), with some
  // that are not finite (weight 0).
  Eigen::VectorXd lw(4000);
  for (int j = 0; j < 4000; ++j) lw[j] = -300.0 - 40.0 * std::sin(0.7 * j) - (j % 97 == 0 ? 1e4 : 0.0);
  lw[5] = -std::numeric_limits<double>::infinity();
  lw[17] = std::numeric_limits<double>::quiet_NaN();
  for (const double survival : {0.5, 0.1, 0.9}) {
    const double want = plain(lw, survival, 1e4);
    CHECK(want > 0.0);
    CHECK(want < 1e4);
    for (const int threads : {1, 2}) {
      tbb::task_arena arena(threads);
      double got = 0;
      arena.execute([&] { got = beta_for_survival(lw, survival); });
      CHECK(got == want);  // bit for bit
    }
  }
  // Random log weights of several spreads and counts (not all multiples of the vector width).
  Rng rng(11, 0, 0, 0);
  for (const int n : {1, 2, 7, 100, 1001, 4000, 20000})
    for (const double spread : {0.01, 1.0, 30.0, 3000.0}) {
      Eigen::VectorXd v(n);
      for (int j = 0; j < n; ++j) v[j] = -spread * rng.uniform() * rng.uniform();
      const double survival = 0.05 + 0.9 * rng.uniform();
      CHECK(beta_for_survival(v, survival) == plain(v, survival, 1e4));
    }
  // No finite weight: the plain path, whose weights are uniform (every beta survives).
  CHECK(beta_for_survival(Eigen::VectorXd::Constant(6, -std::numeric_limits<double>::infinity()), 0.5, 7.0) == 7.0);
}

TEST_CASE("systematic resampling: counts within one of N w_j") {
  const Eigen::VectorXd w = (Eigen::VectorXd(4) << 0.1, 0.4, 0.0, 0.5).finished();
  Rng rng(1, 2, 3, 4);
  const auto idx = systematic_resample(w, 1000, rng);
  int count[4] = {0, 0, 0, 0};
  for (int i : idx) count[i]++;
  CHECK(std::abs(count[0] - 100) <= 1);
  CHECK(std::abs(count[1] - 400) <= 1);
  CHECK(count[2] == 0);
  CHECK(std::abs(count[3] - 500) <= 1);
}

TEST_CASE("propagation: seeded, per-DoF spread, inside the limits, thread-order free") {
  Eigen::MatrixXd X = body().standing_pose().replicate(1, 2000);
  const Eigen::VectorXd sigma = default_sigma(body());
  Eigen::MatrixXd Y = X;
  propagate(X, sigma, body(), 5, 7, rng_stage(RngStep::Propagate, 0));
  propagate(Y, sigma, body(), 5, 7, rng_stage(RngStep::Propagate, 0));
  CHECK(X == Y);
  for (Eigen::Index j = 0; j < X.cols(); ++j) CHECK(body().within_limits(X.col(j)));
  const int tx = body().dof_index("root_tx");
  const double mean = X.row(tx).mean(), sd = std::sqrt((X.row(tx).array() - mean).square().mean());
  CHECK(sd == doctest::Approx(sigma[tx]).epsilon(0.05));
  // A knee at its limit (0) stays inside it.
  CHECK(X.row(body().dof_index("lknee_flex")).minCoeff() >= 0.0);
}

TEST_CASE("estimates average angles as angles and the root as a rotation") {
  Eigen::MatrixXd X = body().zero_pose().replicate(1, 2);
  const int yaw = body().dof_index("root_yaw"), twist = body().dof_index("spine_twist");
  // Two yaws either side of +-180 degrees: the mean is 180, not 0.
  X(yaw, 0) = kPi - 0.1;
  X(yaw, 1) = -kPi + 0.1;
  X(twist, 0) = 0.2;
  X(twist, 1) = 0.4;
  const Eigen::VectorXd w = Eigen::VectorXd::Constant(2, 0.5);
  const Eigen::VectorXd m = weighted_mean(X, w, body());
  CHECK(std::abs(std::remainder(m[yaw] - kPi, 2 * kPi)) < 1e-9);
  CHECK(m[twist] == doctest::Approx(0.3));
  // Yaw and pitch together: the mean rotation equals the rotation halfway between.
  X.setZero();
  X.row(2).setConstant(1.0);  // a standing height
  const int pitch = body().dof_index("root_pitch");
  X(yaw, 0) = 0.6;
  X(pitch, 0) = 0.3;
  X(yaw, 1) = 0.6;
  X(pitch, 1) = 0.3;
  const Eigen::VectorXd same = weighted_mean(X, w, body());
  CHECK(same[yaw] == doctest::Approx(0.6));
  CHECK(same[pitch] == doctest::Approx(0.3));
  CHECK(std::abs(same[body().dof_index("root_roll")]) < 1e-9);
}

TEST_CASE("root velocity: particles move by the last displacement; off, or after a held frame, they do not") {
  Eigen::VectorXd q = body().standing_pose(0.0, 0.0);
  MotionModel v(body(), MotionModel::Kind::RootVelocity), off(body(), MotionModel::Kind::RandomWalk);
  v.reset(q);
  off.reset(q);
  Eigen::VectorXd q1 = q;
  q1[body().dof_index("root_tx")] += 0.05;
  q1[body().dof_index("root_tz")] -= 0.01;
  q1[body().dof_index("root_yaw")] += 0.3;  // rotations are not predicted
  v.update(q1, false);
  off.update(q1, false);
  Eigen::MatrixXd X = Eigen::MatrixXd::Zero(body().dof_count(), 3), Y = X;
  v.predict(X);
  off.predict(Y);
  CHECK(X(body().dof_index("root_tx"), 2) == doctest::Approx(0.05));
  CHECK(X(body().dof_index("root_tz"), 0) == doctest::Approx(-0.01));
  CHECK(X(body().dof_index("root_yaw"), 1) == 0.0);
  CHECK(Y.isZero());
  v.update(q1, true);  // a held frame
  X.setZero();
  v.predict(X);
  CHECK(X.isZero());
}

TEST_CASE("the velocity motion model: the root's displacement, angles by damping x their change, wrapped") {
  const BodyModel& b = body();
  const int tx = b.dof_index("root_tx"), yaw = b.dof_index("root_yaw"), knee = b.dof_index("lknee_flex");
  Eigen::VectorXd q = b.standing_pose(0.0, 0.0);
  q[yaw] = std::numbers::pi - 0.05;
  MotionModel m(b, MotionModel::Kind::Velocity, 0.5);
  m.reset(q);
  Eigen::VectorXd q1 = q;
  q1[tx] += 0.04;
  q1[yaw] = -std::numbers::pi + 0.05;  // +0.1 rad across the cut
  q1[knee] += 0.2;
  m.update(q1, false);
  Eigen::MatrixXd X = Eigen::MatrixXd::Zero(b.dof_count(), 2);
  m.predict(X);
  CHECK(X(tx, 0) == doctest::Approx(0.04));  // the root's position: its whole displacement
  CHECK(X(yaw, 1) == doctest::Approx(0.05));
  CHECK(X(knee, 0) == doctest::Approx(0.1));
  // Only the DoFs asked for (HS-APF's level), and nothing after a held frame.
  X.setZero();
  const std::vector<int> only = {knee};
  m.predict(X, &only);
  CHECK(X(knee, 1) == doctest::Approx(0.1));
  CHECK(X(tx, 1) == 0.0);
  m.update(q1, true);
  X.setZero();
  m.predict(X);
  CHECK(X.isZero());
}

TEST_CASE("a corrected estimate: the particles shift by the correction, the velocity counts the corrected pose") {
  const BodyModel& b = body();
  const int tx = b.dof_index("root_tx"), yaw = b.dof_index("root_yaw"), knee = b.dof_index("lknee_flex");
  Eigen::VectorXd q = b.standing_pose(0.0, 0.0);
  q[yaw] = kPi - 0.05;
  q[knee] = 0.3;
  Eigen::VectorXd to = q;
  to[tx] += 0.02;
  to[yaw] = -kPi + 0.03;  // +0.08 rad across the cut
  to[knee] = -0.5;        // below the knee's limit of 0: clamped
  Eigen::MatrixXd X = q.replicate(1, 3);
  X(knee, 1) = 0.9;
  X(yaw, 2) = kPi - 0.2;
  shift_particles(X, q, b.clamp(to), b);
  CHECK(X(tx, 0) == doctest::Approx(q[tx] + 0.02));
  // The shorter turn, +0.08 (not -2 pi + 0.08); like propagation, the limits clamp (at pi).
  CHECK(X(yaw, 2) == doctest::Approx(kPi - 0.12));
  CHECK(X(yaw, 0) == kPi);
  CHECK(X(knee, 0) == 0.0);                   // 0.3 - 0.3, inside the limits
  CHECK(X(knee, 1) == doctest::Approx(0.6));  // the spread kept: 0.9 - 0.3
  for (int i = 0; i < 3; ++i) CHECK(b.within_limits(X.col(i)));
  // The velocity model: update(q1) then corrected(q1, q2) predicts as update(q2) would have.
  MotionModel a(b, MotionModel::Kind::Velocity, 0.5), direct(b, MotionModel::Kind::Velocity, 0.5);
  a.reset(q);
  direct.reset(q);
  Eigen::VectorXd q1 = q, q2 = q;
  q1[tx] += 0.04;
  q1[knee] += 0.2;
  q2[tx] += 0.01;
  q2[knee] += 0.3;
  q2[yaw] = -kPi + 0.05;
  a.update(q1, false);
  a.corrected(q1, q2);
  direct.update(q2, false);
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(b.dof_count(), 1), D = A;
  a.predict(A);
  direct.predict(D);
  CHECK(A.isApprox(D, 1e-12));
  CHECK(A(tx, 0) == doctest::Approx(0.01));
  CHECK(A(knee, 0) == doctest::Approx(0.15));
  // And the next frame's change is measured from the corrected pose.
  Eigen::VectorXd q3 = q2;
  q3[knee] += 0.1;
  a.update(q3, false);
  direct.update(q3, false);
  A.setZero();
  D.setZero();
  a.predict(A);
  direct.predict(D);
  CHECK(A.isApprox(D, 1e-12));
}

TEST_CASE("motion models from [filter] options: names, the older root_velocity, bad values named") {
  const BodyModel& b = body();
  auto from = [&](const std::string& text) {
    return MotionModel::from_options(b, Config::parse(text, "filter.toml"), MotionModel::Kind::RandomWalk);
  };
  CHECK(from("").kind() == MotionModel::Kind::RandomWalk);
  CHECK(from("motion = \"velocity\"\ndamping = 0.4").kind() == MotionModel::Kind::Velocity);
  CHECK(from("motion = \"velocity\"\ndamping = 0.4").damping() == doctest::Approx(0.4));
  CHECK(from("root_velocity = true").kind() == MotionModel::Kind::RootVelocity);
  CHECK(from("motion = \"root_velocity\"\nroot_velocity = true").kind() == MotionModel::Kind::RootVelocity);
  CHECK(MotionModel::from_options(b, Config::parse("root_velocity = false", "f.toml"), MotionModel::Kind::Velocity)
            .kind() == MotionModel::Kind::Velocity);
  CHECK_THROWS_WITH_AS(from("motion = \"fast\""), doctest::Contains("'fast' is not one of random_walk"), Error);
  CHECK_THROWS_WITH_AS(from("motion = \"velocity\"\nroot_velocity = true"), doctest::Contains("contradicts"), Error);
  CHECK_THROWS_WITH_AS(from("damping = 1.5"), doctest::Contains("damping"), Error);
}

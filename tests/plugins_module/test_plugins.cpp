// The tracker plugins: each really loads as a shared library; the HS-APF parts against
// hand-worked cases; determinism across threads; and tracking a walking person.
#include "mocap/pipeline/scene.h"
#include "crossover.h"
#include "mocap/body_model.h"
#include "mocap/config.h"
#include "mocap/error.h"
#include "mocap/evaluator.h"
#include "mocap/likelihood/overlap_likelihood.h"
#include "mocap/log.h"
#include "mocap/particles.h"
#include "mocap/plugin_loader.h"
#include "support/test_paths.h"

#include <doctest/doctest.h>

#include <cstring>
#include <numbers>
#include <tuple>

#include <fmt/format.h>

using namespace mocap;

namespace {

const BodyModel& body() {
  static const BodyModel b = BodyModel::load(test::config_dir() / "body" / "default.toml");
  return b;
}

// A tracker loaded from its .so with a [filter] table's text (`type` names the plugin); the
// table, the logger and the setup live as long as the filter.
struct Loaded {
  Loaded(const std::string& filter_table, std::uint64_t seed)
      : cfg(Config::parse(filter_table, "test [filter]")), log(LogLevel::Error) {
    setup.body = &body();
    setup.shbm = &body().shbm();
    setup.options = &cfg;
    setup.seed = seed;
    setup.log = &log;
    PluginLoader loader({test::plugin_dir()});
    filter = loader.create((test::plugin_dir() / (cfg.require<std::string>("type") + ".so")).string(), setup);
    cfg.check_unused();
  }
  Config cfg;
  StderrLogger log;
  FilterSetup setup;
  std::unique_ptr<FilterHandle> filter;
};

struct Run {
  double mean_error_mm = 0;
  std::vector<Eigen::VectorXd> poses;
  std::int64_t fine_evaluations = 0, coarse_evaluations = 0;
};

// Tracks `frames` frames of the built-in walking scene with the plugin file `name`.so; with
// `coarse`, the host also offers the frame at twice the voxel size (coarse-to-fine).
// With `oracle`, each frame's estimate is corrected to the true pose after the step (the host's
// Filter::correct, as [refine] feedback does).
Run track(const std::string& name, int frames, int threads, const std::string& options = "", bool coarse = false,
          bool oracle = false) {
  const BodyModel subject = body().varied(7, 0.10);
  Loaded loaded("type = \"" + name + "\"\n" + options, 3);
  FilterHandle* filter = loaded.filter.get();
  likelihood::OverlapLikelihood lik(body(), body().shbm()), coarse_lik(body(), body().shbm());
  ParticleEvaluator ev(threads), coarse_ev(threads);
  filter->reset(pipeline::walking_motion(body(), 0));
  Run r;
  for (int f = 0; f < frames; ++f) {
    const Eigen::VectorXd truth = pipeline::walking_motion(body(), f);
    const VoxelGrid grid = pipeline::person_grid(subject, truth, 0.02, 7, 100 + std::uint64_t(f));
    lik.set_grid(&grid);
    ev.set_likelihood(&lik);
    VoxelGrid coarse_grid;
    if (coarse) {
      coarse_grid = grid.coarsened();
      coarse_lik.set_grid(&coarse_grid);
      coarse_ev.set_likelihood(&coarse_lik);
    }
    const Estimate e = filter->step({f, &ev, coarse ? &coarse_ev : nullptr});
    r.poses.push_back(e.pose);
    const auto est = body().joint_positions(e.pose), ref = subject.joint_positions(truth);
    double m = 0;
    for (std::size_t j = 0; j < est.size(); ++j) m += (est[j] - ref[j]).norm() * 1000 / 15.0;
    r.mean_error_mm += m / frames;
    if (oracle) filter->correct(truth);
  }
  r.fine_evaluations = ev.evaluations();
  r.coarse_evaluations = coarse_ev.evaluations();
  return r;
}

}  // namespace

TEST_CASE("every tracker loads from its .so by name and tells what it is") {
  PluginLoader loader({test::plugin_dir()});
  for (const char* name : {"hold", "spf", "apf", "hsapf"}) {
    const auto& info = loader.info((test::plugin_dir() / (std::string(name) + ".so")).string());
    CHECK(std::string(info.name) == name);
    CHECK(std::strlen(info.description) > 10);
  }
}

TEST_CASE("crossover G: common variables come from H_{i-1}, the rest from H_i; pairing by weight") {
  Eigen::MatrixXd coarse(4, 2), fine(4, 3);
  coarse << 1, 2,  //
      10, 20,      //
      100, 200,    //
      1000, 2000;
  fine << -1, -2, -3,    //
      -10, -20, -30,     //
      -100, -200, -300,  //
      -1000, -2000, -3000;
  const Eigen::VectorXd wc = (Eigen::VectorXd(2) << 0.0, 1.0).finished();       // only coarse particle 1 counts
  const Eigen::VectorXd wf = (Eigen::VectorXd(3) << 0.0, 0.0, 1.0).finished();  // only fine particle 2
  const Eigen::MatrixXd kids = hsapf::crossover(coarse, wc, fine, wf, {0, 1}, 50, 1.0, 1, 2, 3);
  for (Eigen::Index j = 0; j < kids.cols(); ++j) {
    CHECK(kids(0, j) == 2);  // common: from coarse particle 1
    CHECK(kids(1, j) == 20);
    CHECK(kids(2, j) == -300);  // others: from fine particle 2
    CHECK(kids(3, j) == -3000);
  }
  // With high_pairing 0, some pairs take a uniformly drawn (low-weight) partner.
  const Eigen::MatrixXd mixed = hsapf::crossover(coarse, wc, fine, wf, {0, 1}, 400, 0.0, 1, 2, 3);
  int low_coarse = 0, low_fine = 0;
  for (Eigen::Index j = 0; j < mixed.cols(); ++j) {
    low_coarse += mixed(0, j) == 1;
    low_fine += mixed(2, j) != -300;
  }
  CHECK(low_coarse > 50);
  CHECK(low_fine > 50);
  // Same seed, same children.
  CHECK(hsapf::crossover(coarse, wc, fine, wf, {0}, 20, 0.5, 9, 9, 9) ==
        hsapf::crossover(coarse, wc, fine, wf, {0}, 20, 0.5, 9, 9, 9));
}

TEST_CASE("eq. 6: newer variables drift more, variables of earlier models by alpha per level") {
  const Shbm& s = body().shbm();
  const Eigen::VectorXd sigma = Eigen::VectorXd::Ones(body().dof_count());
  const double a = 0.5;
  const Eigen::VectorXd s0 = hsapf::level_sigma(s, 0, sigma, a), s2 = hsapf::level_sigma(s, 2, sigma, a);
  const int root = body().dof_index("root_tx"), hip = body().dof_index("lhip_flex"),
            knee = body().dof_index("lknee_flex");
  CHECK(s0[root] == 1.0);
  CHECK(s0[hip] == 0.0);  // not in H0: does not move
  CHECK(s2[root] == doctest::Approx(a * a));
  CHECK(s2[hip] == doctest::Approx(a));
  CHECK(s2[knee] == 1.0);
}

TEST_CASE("the same seed gives bit-identical estimates on 1 and 2 threads") {
  for (const char* name : {"spf", "apf", "hsapf"}) {
    const Run one =
        track(name, 4, 1, "particles = " + std::string(name == std::string("hsapf") ? "[60, 120, 60]" : "120") + "\n");
    const Run two =
        track(name, 4, 2, "particles = " + std::string(name == std::string("hsapf") ? "[60, 120, 60]" : "120") + "\n");
    for (std::size_t f = 0; f < one.poses.size(); ++f)
      CHECK(std::memcmp(one.poses[f].data(), two.poses[f].data(), sizeof(double) * 25) == 0);
  }
}

TEST_CASE("every tracker follows a walking person far better than holding still") {
  const Run hold = track("hold", 20, 2, "score = false\n");
  for (const char* name : {"spf", "apf", "hsapf"}) {
    const Run r = track(name, 20, 2);
    MESSAGE(std::string(name) << ": mean joint error " << r.mean_error_mm
                              << " mm over 20 frames (hold: " << hold.mean_error_mm << ")");
    CHECK(r.mean_error_mm < 150);
    CHECK(r.mean_error_mm < hold.mean_error_mm / 3);
  }
}

TEST_CASE("correct: every tracker goes on from the corrected estimate") {
  for (const char* name : {"spf", "apf", "hsapf"}) {
    const Run plain = track(name, 12, 2), corrected = track(name, 12, 2, "", false, true);
    MESSAGE(std::string(name) << ": mean joint error " << plain.mean_error_mm
                              << " mm, corrected to the truth after each frame " << corrected.mean_error_mm << " mm");
    CHECK(corrected.mean_error_mm < plain.mean_error_mm);
  }
  // hold: the next estimate is the corrected pose itself.
  Loaded loaded("type = \"hold\"\nscore = false\n", 1);
  const Eigen::VectorXd q = pipeline::walking_motion(body(), 5);
  CHECK_THROWS_AS(loaded.filter->correct(q), Error);  // before reset()
  loaded.filter->reset(pipeline::walking_motion(body(), 0));
  loaded.filter->correct(q);
  CHECK(loaded.filter->step({1, nullptr, nullptr}).pose.isApprox(body().clamp(q)));
  CHECK_THROWS_AS(loaded.filter->correct(Eigen::VectorXd::Zero(3)), Error);
}

TEST_CASE("coarse-to-fine: every layer but a frame's last is scored on the coarse grid, and the walk is followed") {
  // APF's 4 layers of 250: 3 coarse, 1 fine; HS-APF's models of 200, 400, 400: the last fine.
  // SPF has one layer a frame, its last: it never uses the coarse grid.
  const int frames = 12;
  struct Expect {
    const char* name;
    std::int64_t coarse, fine;
  };
  for (const Expect x : {Expect{"apf", 750, 250}, Expect{"hsapf", 600, 400}, Expect{"spf", 0, 1000}}) {
    const Run fine = track(x.name, frames, 2, "limb_search = 0\n");
    const Run c2f = track(x.name, frames, 2, "limb_search = 0\n", true);
    MESSAGE(std::string(x.name) << ": mean joint error " << c2f.mean_error_mm << " mm coarse-to-fine, "
                                << fine.mean_error_mm << " mm on the fine grid alone");
    CHECK(c2f.coarse_evaluations == x.coarse * frames);
    CHECK(c2f.fine_evaluations == x.fine * frames);
    CHECK(fine.coarse_evaluations == 0);
    CHECK(c2f.mean_error_mm < 150);
    CHECK(c2f.mean_error_mm < 1.5 * fine.mean_error_mm + 10);
  }
}

namespace {

// The walk's frame 10 with the right arm raised forward and out, and the same pose with the arm
// The limb search's tests score with the default likelihood, the bidirectional one.
likelihood::LikelihoodOptions bidirectional() {
  likelihood::LikelihoodOptions o;
  o.mode = likelihood::LikelihoodOptions::Mode::Bidirectional;
  return o;
}

// where the walk has it: a tracker that lost the arm.
struct RaisedArm {
  Eigen::VectorXd truth, lost;
  int flex = body().dof_index("rshoulder_flex"), abduct = body().dof_index("rshoulder_abduct");
  RaisedArm() {
    lost = pipeline::walking_motion(body(), 10);
    truth = lost;
    truth[flex] += 50 * std::numbers::pi / 180;
    truth[abduct] += 30 * std::numbers::pi / 180;
  }
  double wrist_error_mm(const Eigen::VectorXd& q) const {
    const std::size_t j = 8;  // kJointNames: rwrist
    return (body().joint_positions(q)[j] - body().joint_positions(truth)[j]).norm() * 1000;
  }
};

}  // namespace

TEST_CASE("limb search: a lost arm is found again, the rest of the body is left as it was") {
  const RaisedArm arm;
  REQUIRE(arm.flex >= 0);
  REQUIRE(arm.abduct >= 0);
  const VoxelGrid grid = pipeline::person_grid(body(), arm.truth, 0.02, 7, 42);
  likelihood::OverlapLikelihood lik(body(), body().shbm(), bidirectional());
  lik.set_grid(&grid);
  ParticleEvaluator ev(2);
  ev.set_likelihood(&lik);
  auto search = [&](const std::string& options, int frame, Eigen::VectorXd& q, Estimate& e) {
    const Config cfg = Config::parse(options, "test [filter]");
    const LimbSearch ls(body(), cfg);
    cfg.check_unused();
    return ls.run({frame, &ev, nullptr}, q, e);
  };
  // The lost arm: moved, the wrist near the truth, every other DoF untouched.
  Eigen::VectorXd q = arm.lost;
  Estimate e;
  const auto moved = search("limb_search = 1\n", 0, q, e);
  MESSAGE("wrist error " << arm.wrist_error_mm(arm.lost) << " mm lost, " << arm.wrist_error_mm(q)
                         << " mm after the search");
  REQUIRE(moved.size() == 2);
  CHECK(((moved[0] == arm.flex && moved[1] == arm.abduct)));
  CHECK(arm.wrist_error_mm(q) < 0.3 * arm.wrist_error_mm(arm.lost));
  for (int d = 0; d < body().dof_count(); ++d)
    if (d != arm.flex && d != arm.abduct) CHECK(q[d] == arm.lost[d]);
  CHECK(e.pose == q);
  CHECK(e.limbs_moved == 1);
  // 4 limbs (shoulders, hips) x 7 x 7, and the estimate itself (the distal pairs are off by
  // default).
  CHECK(e.evaluations == 1 + 4 * 49);
  // Where nothing is lost, nothing moves; nor when the margin is out of reach, or the frame
  // is not due (and then nothing is scored).
  for (const auto& [options, frame, truth] :
       {std::tuple{std::string("limb_search = 1\n"), 0, true},
        std::tuple{std::string("limb_search = 1\nlimb_search_margin = 5.0\n"), 0, false},
        std::tuple{std::string("limb_search = 3\n"), 4, false},
        std::tuple{std::string("limb_search = 0\n"), 0, false}}) {
    Eigen::VectorXd p = truth ? arm.truth : arm.lost;
    Estimate none;
    CHECK(search(options, frame, p, none).empty());
    CHECK(p == (truth ? arm.truth : arm.lost));
    CHECK(none.limbs_moved == 0);
    if (frame == 4 || options == "limb_search = 0\n") CHECK(none.evaluations == 0);
  }
  CHECK_THROWS_WITH_AS(search("limb_search = 1\nlimb_search_links = [\"tail\"]\n", 0, q, e),
                       doctest::Contains("has no link 'tail'"), Error);
}

TEST_CASE("limb search: a lost forearm is found by its distal pair, and only with it") {
  // The walk's frame 10 with the right arm swung 25 degrees forward and the elbow bent 35 more
  // (within a distal window of half the ranges: +-60 and +-37.5 degrees): the first pair
  // (flexion, abduction) cannot bend the elbow; the distal pair (flexion, elbow) can.
  const Eigen::VectorXd lost = pipeline::walking_motion(body(), 10);
  const int flex = body().dof_index("rshoulder_flex"), elbow = body().dof_index("relbow_flex");
  REQUIRE(flex >= 0);
  REQUIRE(elbow >= 0);
  Eigen::VectorXd truth = lost;
  truth[flex] += 25 * std::numbers::pi / 180;
  truth[elbow] += 35 * std::numbers::pi / 180;
  const VoxelGrid grid = pipeline::person_grid(body(), truth, 0.02, 7, 43);
  likelihood::OverlapLikelihood lik(body(), body().shbm(), bidirectional());
  lik.set_grid(&grid);
  ParticleEvaluator ev(2);
  ev.set_likelihood(&lik);
  auto wrist_mm = [&](const Eigen::VectorXd& q) {
    const std::size_t j = 8;  // kJointNames: rwrist
    return (body().joint_positions(q)[j] - body().joint_positions(truth)[j]).norm() * 1000;
  };
  for (const bool distal : {true, false}) {
    const Config cfg = Config::parse(fmt::format("limb_search_distal = {}\nlimb_search_distal_window = 0.5\n", distal),
                                     "test [filter]");
    const LimbSearch ls(body(), cfg);
    cfg.check_unused();
    Eigen::VectorXd q = lost;
    Estimate e;
    const auto moved = ls.run({0, &ev, nullptr}, q, e);
    MESSAGE("distal " << distal << ": wrist error " << wrist_mm(lost) << " mm lost, " << wrist_mm(q)
                      << " mm after the search");
    CHECK(e.evaluations == 1 + (distal ? 8 : 4) * 49);
    if (distal) {
      REQUIRE(moved.size() == 2);
      CHECK(((moved[0] == flex && moved[1] == elbow)));
      CHECK(wrist_mm(q) < 0.3 * wrist_mm(lost));
      for (int d = 0; d < body().dof_count(); ++d)
        if (d != flex && d != elbow) CHECK(q[d] == lost[d]);
    } else {
      CHECK(q[elbow] == lost[elbow]);  // no pair of the first kind holds the elbow
    }
  }
}

TEST_CASE("limb search: every tracker started with a lost arm finds it, and does not without the search") {
  // The walk with the right arm raised throughout; each tracker starts from the arm as walked.
  const RaisedArm arm;
  const Eigen::VectorXd raise = arm.truth - arm.lost;
  for (const char* name : {"spf", "apf", "hsapf"}) {
    double error[2] = {0, 0};
    int moves[2] = {0, 0};
    for (const int on : {0, 1}) {
      Loaded loaded(fmt::format("type = \"{}\"\nlimb_search = {}\n", name, on), 3);
      FilterHandle* filter = loaded.filter.get();
      likelihood::OverlapLikelihood lik(body(), body().shbm(), bidirectional());
      ParticleEvaluator ev(2);
      filter->reset(pipeline::walking_motion(body(), 0));
      const int frames = 8;
      for (int f = 0; f < frames; ++f) {
        const Eigen::VectorXd truth = pipeline::walking_motion(body(), f) + raise;
        const VoxelGrid grid = pipeline::person_grid(body(), truth, 0.02, 7, 100 + std::uint64_t(f));
        lik.set_grid(&grid);
        ev.set_likelihood(&lik);
        const Estimate e = filter->step({f, &ev, nullptr});
        moves[on] += e.limbs_moved;  // across the plugin boundary
        if (f == frames - 1) {
          const std::size_t j = 8;  // kJointNames: rwrist
          error[on] = (body().joint_positions(e.pose)[j] - body().joint_positions(truth)[j]).norm() * 1000;
        }
      }
    }
    MESSAGE(std::string(name) << ": right wrist error at frame 7: " << error[0] << " mm without the limb search, "
                              << error[1] << " mm with it");
    CHECK(moves[0] == 0);
    CHECK(moves[1] >= 1);
    CHECK(error[1] < 150);
    CHECK(error[1] < 0.25 * error[0]);
  }
}

TEST_CASE("options are validated with the file, line and key") {
  CHECK_THROWS_WITH_AS(track("hsapf", 1, 1, "particles = [10, 20]\n"),
                       doctest::Contains("key 'particles': needs one count per model"), Error);
  CHECK_THROWS_WITH_AS(track("apf", 1, 1, "survival = 2.0\n"),
                       doctest::Contains("key 'survival': value 2 is out of range"), Error);
  CHECK_THROWS_WITH_AS(track("spf", 1, 1, "particels = 10\n"), doctest::Contains("unknown key 'particels'"), Error);
}

TEST_CASE("a frame with an empty volume: no NaN, the tracker says so and recovers") {
  const Config cfg = Config::parse("type = \"hsapf\"\n", "test [filter]");
  StderrLogger log(LogLevel::Error);
  FilterSetup setup;
  setup.body = &body();
  setup.shbm = &body().shbm();
  setup.options = &cfg;
  setup.seed = 5;
  setup.log = &log;
  PluginLoader loader({test::plugin_dir()});
  for (const char* name : {"spf", "apf", "hsapf"}) {
    auto filter = loader.create((test::plugin_dir() / (std::string(name) + ".so")).string(), setup);
    likelihood::OverlapLikelihood lik(body(), body().shbm());
    ParticleEvaluator ev(2);
    filter->reset(pipeline::walking_motion(body(), 0));
    const VoxelGrid empty = VoxelGrid::covering({-1.5, -1.5, 0}, {1.5, 1.5, 2}, 0.02);
    double last_error = 0;
    for (int f = 0; f < 8; ++f) {
      const Eigen::VectorXd truth = pipeline::walking_motion(body(), f);
      const VoxelGrid full = pipeline::person_grid(body(), truth, 0.02, 5, 50 + std::uint64_t(f));
      lik.set_grid(f == 2 || f == 3 ? &empty : &full);
      ev.set_likelihood(&lik);
      const Estimate e = filter->step({f, &ev});
      CHECK(e.pose.allFinite());
      if (f == 2 || f == 3) {
        CHECK(e.degenerate);
        CHECK(e.note.find("no particle overlaps") != std::string::npos);
      }
      const auto est = body().joint_positions(e.pose), ref = body().joint_positions(truth);
      last_error = 0;
      for (std::size_t j = 0; j < 15; ++j) last_error += (est[j] - ref[j]).norm() / 15;
    }
    CAPTURE(name);
    CHECK(last_error < 0.15);  // found the person again
  }
}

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
#include "mocap/plugin_loader.h"
#include "support/test_paths.h"

#include <doctest/doctest.h>

#include <cstring>

using namespace mocap;

namespace {

const BodyModel& body() {
  static const BodyModel b = BodyModel::load(test::config_dir() / "body" / "default.toml");
  return b;
}

struct Run {
  double mean_error_mm = 0;
  std::vector<Eigen::VectorXd> poses;
  std::int64_t fine_evaluations = 0, coarse_evaluations = 0;
};

// Tracks `frames` frames of the built-in walking scene with the plugin file `name`.so; with
// `coarse`, the host also offers the frame at twice the voxel size (coarse-to-fine).
Run track(const std::string& name, int frames, int threads, const std::string& options = "", bool coarse = false) {
  const BodyModel subject = body().varied(7, 0.10);
  const Config cfg = Config::parse("type = \"" + name + "\"\n" + options, "test [filter]");
  StderrLogger log(LogLevel::Error);
  FilterSetup setup;
  setup.body = &body();
  setup.shbm = &body().shbm();
  setup.options = &cfg;
  setup.seed = 3;
  setup.log = &log;
  PluginLoader loader({test::plugin_dir()});
  auto filter = loader.create((test::plugin_dir() / (cfg.require<std::string>("type") + ".so")).string(), setup);
  cfg.check_unused();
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

TEST_CASE("coarse-to-fine: every layer but a frame's last is scored on the coarse grid, and the walk is followed") {
  // APF's 4 layers of 250: 3 coarse, 1 fine; HS-APF's models of 250, 500, 250: the last fine.
  // SPF has one layer a frame, its last: it never uses the coarse grid.
  const int frames = 12;
  struct Expect {
    const char* name;
    std::int64_t coarse, fine;
  };
  for (const Expect x : {Expect{"apf", 750, 250}, Expect{"hsapf", 750, 250}, Expect{"spf", 0, 1000}}) {
    const Run fine = track(x.name, frames, 2);
    const Run c2f = track(x.name, frames, 2, "", true);
    MESSAGE(std::string(x.name) << ": mean joint error " << c2f.mean_error_mm << " mm coarse-to-fine, "
                                << fine.mean_error_mm << " mm on the fine grid alone");
    CHECK(c2f.coarse_evaluations == x.coarse * frames);
    CHECK(c2f.fine_evaluations == x.fine * frames);
    CHECK(fine.coarse_evaluations == 0);
    CHECK(c2f.mean_error_mm < 150);
    CHECK(c2f.mean_error_mm < 1.5 * fine.mean_error_mm + 10);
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

// mocap-eval as a user runs it: a small suite, its report, a failed run that does not stop the
// suite, and --resume running only what is missing, with the same results.
#include "mocap/pipeline/eval.h"
#include "mocap/pipeline/scene.h"
#include "mocap/pipeline/synth.h"
#include "support/test_paths.h"

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>
#include <fmt/format.h>

#include <fstream>
#include <sstream>

using namespace mocap;

namespace {

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

int eval(const std::string& args, const std::filesystem::path& log) {
  const std::string cmd = (test::bin_dir() / "mocap-eval").string() + " " + args + " > " + log.string() + " 2>&1";
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

// A suite of two trackers and two seeds on a 6-frame rendered walk.
std::filesystem::path suite(const std::filesystem::path& d, bool with_bad) {
  pipeline::SynthOptions o;
  o.demo = true;
  o.frames = 6;
  o.out = d / "walk";
  o.images = false;
  o.background_frames = 0;
  pipeline::make_dataset(o);
  // The harness is under test, not the subject calibration (test_calibration's): the runs leave it out.
  std::ofstream(d / "apf.toml") << "[filter]\ntype = \"apf\"\nparticles = 100\nlayers = 2\n[body]\ncalibrate = false\n";
  std::ofstream(d / "hsapf.toml") << "[filter]\ntype = \"hsapf\"\nparticles = [60, 100, 60]\n[body]\ncalibrate = "
                                     "false\n";
  std::ofstream(d / "bad.toml") << "[filter]\ntype = \"hsapf\"\nparticles = [1, 2]\n";
  std::ofstream s(d / "suite.toml");
  s << "name = \"small\"\nseeds = [3, 4]\n[[dataset]]\nname = \"walk\"\npath = \"walk\"\n"
    << "[[tracker]]\nname = \"APF\"\nconfig = \"apf.toml\"\npaper_mu = 143.16\npaper_mu_theta = 10.79\n"
    << "[[tracker]]\nname = \"HS-APF\"\nconfig = \"hsapf.toml\"\npaper_mu = 115.21\npaper_mu_theta = 7.21\n";
  if (with_bad) s << "[[tracker]]\nname = \"broken\"\nconfig = \"bad.toml\"\n";
  return d / "suite.toml";
}

}  // namespace

TEST_CASE("a suite: every run, the table with spreads over seeds, reductions beside the paper's, plots") {
  const auto d = test::scratch_dir("eval-suite");
  const auto file = suite(d, true);
  CHECK(eval(fmt::format("{} --out {}", file.string(), (d / "out").string()), d / "log") == 1);  // one tracker fails
  const std::string log = slurp(d / "log");
  CHECK(log.find("6 runs") != std::string::npos);
  CHECK(log.find("broken / seed 3: FAILED") != std::string::npos);
  const std::string md = slurp(d / "out" / "results.md"), json = slurp(d / "out" / "results.json");
  CHECK(md.find("| APF |") != std::string::npos);
  CHECK(md.find("| HS-APF |") != std::string::npos);
  CHECK(md.find("APF → HS-APF") != std::string::npos);
  CHECK(md.find("19.5%") != std::string::npos);  // the paper's APF -> HS-APF reduction, 1 - 115.21 / 143.16
  CHECK(md.find("Failed runs") != std::string::npos);
  CHECK(md.find("needs one count per model") != std::string::npos);
  // results.json read by a JSON library, not by string search.
  const auto results = nlohmann::json::parse(json);
  CHECK(results["datasets"][0]["trackers"][0]["seed_mean_joint_error_mm"].contains("3"));
  CHECK(results["failed"].size() >= 1);
  CHECK(std::filesystem::exists(d / "out" / "error_walk.png"));
  CHECK(std::filesystem::exists(d / "out" / "angles_walk_hs-apf.png"));
  // The seed mean in the table is the mean of the runs' own metrics.
  const auto a = pipeline::read_run_metrics(d / "out" / "runs" / "walk" / "apf" / "seed-3" / "metrics.json");
  const auto b = pipeline::read_run_metrics(d / "out" / "runs" / "walk" / "apf" / "seed-4" / "metrics.json");
  REQUIRE(a.ok);
  REQUIRE(b.ok);
  CHECK(md.find(fmt::format("| APF | {:.1f} ±", (a.mu + b.mu) / 2)) != std::string::npos);
}

TEST_CASE("--resume runs only the runs without a valid result, and the results are the same") {
  const auto d = test::scratch_dir("eval-resume");
  const auto file = suite(d, false);
  REQUIRE(eval(fmt::format("{} --out {}", file.string(), (d / "out").string()), d / "log1") == 0);
  const std::string first = slurp(d / "out" / "runs" / "walk" / "hs-apf" / "seed-4" / "poses.csv");
  // A run killed part-way leaves no (or an incomplete) metrics.json.
  std::filesystem::remove(d / "out" / "runs" / "walk" / "hs-apf" / "seed-4" / "metrics.json");
  std::ofstream(d / "out" / "runs" / "walk" / "apf" / "seed-3" / "metrics.json") << "{\n  \"filter\": \"apf\",\n";
  REQUIRE(eval(fmt::format("{} --out {} --resume", file.string(), (d / "out").string()), d / "log2") == 0);
  const std::string log = slurp(d / "log2");
  CHECK(log.find("4 runs (1 datasets x 2 trackers x 2 seeds), 2 to do") != std::string::npos);
  CHECK(slurp(d / "out" / "runs" / "walk" / "hs-apf" / "seed-4" / "poses.csv") == first);
  CHECK(pipeline::read_run_metrics(d / "out" / "runs" / "walk" / "apf" / "seed-3" / "metrics.json").ok);
}

#ifdef MOCAP_TEST_MPIRUN
namespace {
int mpirun(int ranks, const std::string& args, const std::filesystem::path& log) {
  // (OpenMPI keeps memory to the end; the sanitizer build must not count it as leaks.)
  const std::string cmd =
      fmt::format("{} --allow-run-as-root --oversubscribe -x ASAN_OPTIONS=detect_leaks=0 -np {} {} {} > {} 2>&1",
                  MOCAP_TEST_MPIRUN, ranks, (test::bin_dir() / "mocap-eval").string(), args, log.string());
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}
}  // namespace

TEST_CASE("MPI: mpirun -np 3 writes the local run's results.json byte for byte") {
  const auto d = test::scratch_dir("eval-mpi");
  const auto file = suite(d, false);
  REQUIRE(eval(fmt::format("{} --out {}", file.string(), (d / "local").string()), d / "log-local") == 0);
  REQUIRE(mpirun(3, fmt::format("{} --out {}", file.string(), (d / "mpi").string()), d / "log-mpi") == 0);
  const std::string log = slurp(d / "log-mpi");
  CHECK(log.find("over 3 MPI ranks") != std::string::npos);
  CHECK(log.find("[rank ") != std::string::npos);  // the other ranks ran runs too
  CHECK(slurp(d / "mpi" / "results.json") == slurp(d / "local" / "results.json"));
  CHECK(slurp(d / "mpi" / "runs" / "walk" / "apf" / "seed-4" / "poses.csv") ==
        slurp(d / "local" / "runs" / "walk" / "apf" / "seed-4" / "poses.csv"));
}

TEST_CASE("MPI: a run killed part-way fails alone; --resume completes the suite with the same results") {
  const auto d = test::scratch_dir("eval-mpi-kill");
  const auto file = suite(d, false);
  // Slow runs, so that one can be killed while it works.
  std::ofstream(d / "hsapf.toml", std::ios::app) << "[run]\niterations = " << (test::kSanitized ? 60 : 300) << "\n";
  REQUIRE(eval(fmt::format("{} --out {}", file.string(), (d / "local").string()), d / "log-local") == 0);
  const auto victim = d / "killed" / "runs" / "walk" / "hs-apf" / "seed-4";
  const std::string cmd = fmt::format(
      "bash -c '{} --allow-run-as-root --oversubscribe -x ASAN_OPTIONS=detect_leaks=0 -np 2 {} {} --out {} > {} 2>&1 & "
      "m=$!; "
      "for i in $(seq 600); do [ -f {}/run.log ] && break; sleep 0.05; done; sleep 0.3; "
      "for p in $(pgrep -f {}); do [ \"$(cat /proc/$p/comm)\" = mocap-run ] && kill -9 $p; done; wait $m'",
      MOCAP_TEST_MPIRUN, (test::bin_dir() / "mocap-eval").string(), file.string(), (d / "killed").string(),
      (d / "log-killed").string(), victim.string(), victim.string());
  const int rc = std::system(cmd.c_str());
  REQUIRE(WIFEXITED(rc));
  CHECK(WEXITSTATUS(rc) == 1);  // the suite went on and said a run failed
  CHECK(slurp(d / "killed" / "results.md").find("signal 9") != std::string::npos);
  REQUIRE(mpirun(2, fmt::format("{} --out {} --resume", file.string(), (d / "killed").string()), d / "log-resume") ==
          0);
  CHECK(slurp(d / "log-resume").find("1 to do") != std::string::npos);
  CHECK(slurp(d / "killed" / "results.json") == slurp(d / "local" / "results.json"));
}
#endif

TEST_CASE("a budget sweep: every tracker's error against its evaluations a frame, one plot, frames/s at each point") {
  const auto d = test::scratch_dir("eval-sweep");
  suite(d, false);  // the dataset and configs
  std::ofstream(d / "sweep.toml") << "name = \"budget\"\nseeds = [3]\n[[dataset]]\nname = \"walk\"\npath = \"walk\"\n"
                                  << "[[tracker]]\nname = \"APF\"\nconfig = \"apf.toml\"\nsweep = { key = "
                                     "\"filter.budget\", values = [100, 1000] }\n"
                                  << "[[tracker]]\nname = \"HS-APF\"\nconfig = \"hsapf.toml\"\n"
                                  << "sweep = { key = \"filter.budget\", values = [100, 1000] }\n";
  REQUIRE(eval(fmt::format("{} --out {} --quiet", (d / "sweep.toml").string(), (d / "out").string()), d / "log") == 0);
  const std::string md = slurp(d / "out" / "results.md");
  CHECK(md.find("APF with `filter.budget` swept") != std::string::npos);
  CHECK(md.find("HS-APF with `filter.budget` swept") != std::string::npos);
  CHECK(md.find("| filter.budget | μ (mm) | μθ (deg) | frames/s (tracking) | frames/s (whole run) |") !=
        std::string::npos);
  CHECK(md.find("![sweep](sweep_walk_filter-budget.png)") != std::string::npos);
  CHECK(std::filesystem::exists(d / "out" / "sweep_walk_filter-budget.png"));
  // Each point ran at its budget: 100 and 1000 evaluations a frame, and the limb search's 197 on
  // top (1 + 4 limbs x 49).
  const auto r = nlohmann::json::parse(slurp(d / "out" / "results.json"));
  std::vector<double> evals;
  for (const auto& t : r["datasets"][0]["trackers"]) evals.push_back(t["evaluations_per_frame"].get<double>());
  CHECK(evals == std::vector<double>{297, 1197, 297, 1197});
}

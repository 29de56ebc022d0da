// mocap-eval: a suite of runs (datasets x trackers x seeds), each a mocap-run in its own
// process, and the report over them (docs/eval.md).
#pragma once

#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace mocap::pipeline {

struct SuiteDataset {
  std::string name;
  std::filesystem::path path;
};

struct SuiteTracker {
  std::string name;
  std::filesystem::path config;                    // a run config ([filter], [likelihood], ...)
  std::optional<double> paper_mu, paper_mu_theta;  // the paper's figures, shown beside ours
  std::vector<std::string> set;                    // "section.key=value" overrides: mocap-run --set each
  // A point of a parameter sweep: mocap-run --set "<sweep_key>=<value>" on top of `config`.
  std::string sweep_group, sweep_key;
  double sweep_value = 0;
};

struct Suite {
  std::string name;
  std::filesystem::path file;
  std::vector<SuiteDataset> datasets;
  std::vector<SuiteTracker> trackers;
  std::vector<std::uint64_t> seeds;
  int frames = 0;    // 0: all
  int parallel = 0;  // runs at once (0: the cores / threads per run)
  int threads = 1;   // threads of each run

  static Suite load(const std::filesystem::path& file);
};

/// One run of the suite; its seed depends only on the entry, never on the order.
struct SuiteRun {
  int dataset = 0, tracker = 0;
  std::uint64_t seed = 0;
  std::filesystem::path dir;  // OUT/runs/<dataset>/<tracker>/seed-<s>
};

/// What a run's metrics.json says (only what the report needs).
/// One run of a suite as mocap-eval sees it: its exit and the figures of its metrics.json
/// (read through RunMetrics, common/run_metrics.h).
struct RunOutcome {
  bool ok = false;
  std::string error;
  int exit_code = 0;  // of mocap-run (negative: the signal that ended it)
  int frames = 0;
  double mu = 0, sigma = 0, mu_theta = 0, sigma_theta = 0, fps = 0, fps_whole = 0, evaluations = 0;
  std::vector<double> per_joint, frame_error, frame_angle_error;
  std::vector<std::pair<std::string, double>> per_dof;  // each joint angle's error, deg
};

RunOutcome read_run_metrics(const std::filesystem::path& metrics_json);

struct EvalOptions {
  std::filesystem::path out;
  bool resume = false;              // run only what has no valid result
  std::filesystem::path mocap_run;  // the program (default: beside mocap-eval)
  bool quiet = false;
};

/// Expands the suite into its runs (datasets x trackers x seeds, in that order).
std::vector<SuiteRun> expand(const Suite& suite, const std::filesystem::path& out);

/// What a suite has to do: its runs, the results already there (with resume), the runs to do.
struct SuitePlan {
  std::vector<SuiteRun> runs;
  std::vector<RunOutcome> results;
  std::vector<std::size_t> todo;
};
SuitePlan plan_suite(const Suite& suite, const EvalOptions& options);

/// One run as a process of its own: started (its output in run.log), then waited for.
int start_run(const Suite& suite, const SuiteRun& run, const EvalOptions& options);  // the pid
/// Waits for a started run (or, with block false, returns false if it is still going) and
/// reads its result; a non-zero exit becomes the result's error.
bool finish_run(int pid, const SuiteRun& run, bool block, RunOutcome& result);
/// The result of a run that ended with `exit_code`, from what it wrote.
RunOutcome run_result(const SuiteRun& run, int exit_code);
/// The progress line of a finished run: [done/total], or [rank done] when total is 0.
void print_run(const Suite& suite, const SuiteRun& run, const RunOutcome& m, int done, int total, double elapsed_s);

/// Runs what is needed (all, or with resume the runs without a valid metrics.json), in
/// parallel, then writes results.json, results.md and the plots into options.out.
/// Returns the number of runs that failed.
int run_suite(const Suite& suite, const EvalOptions& options);

/// Writes the report from the runs' results (also what rank 0 does after a cluster run).
void write_report(const Suite& suite, const std::vector<SuiteRun>& runs, const std::vector<RunOutcome>& results,
                  const std::filesystem::path& out);

}  // namespace mocap::pipeline

// mocap-eval: runs a suite (datasets x trackers x seeds, each a mocap-run of its own) and
// reports μ, σ, μθ, σθ, speed, reductions between trackers and plots (docs/eval.md).
//
//   mocap-eval SUITE.toml --out DIR [--resume]
#include "common/eval.h"
#ifdef MOCAP_WITH_MPI
#include "common/eval_mpi.h"
#endif
#include "common/tool_main.h"
#include "mocap/error.h"

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <unistd.h>

using namespace mocap;

int main(int argc, char** argv) {
  return tools::guarded_main("mocap-eval", [&]() -> int {
    CLI::App app{"mocap-eval: every tracker on every dataset for every seed, and the report"};
    std::string suite_file, out, mocap_run;
    tools::EvalOptions o;
    app.add_option("suite", suite_file, "suite file (TOML)")->required()->check(CLI::ExistingFile);
    app.add_option("--out,-o", out, "output folder (results.json, results.md, plots, runs/)")->required();
    app.add_flag("--resume", o.resume, "run only the runs without a valid result");
    app.add_option("--mocap-run", mocap_run, "the mocap-run program (default: the one beside mocap-eval)");
    app.add_flag("--quiet", o.quiet, "no progress lines");
    try {
      app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
      return app.exit(e) == 0 ? tools::kOk : tools::kUsage;
    }
    const tools::Suite suite = tools::Suite::load(suite_file);
    o.out = out;
    o.mocap_run = mocap_run.empty() ? std::filesystem::canonical("/proc/self/exe").parent_path() / "mocap-run"
                                    : std::filesystem::path(mocap_run);
    if (!std::filesystem::exists(o.mocap_run)) throw mocap::Error(fmt::format("{}: mocap-run not found", o.mocap_run.string()));
    bool root = true;
#ifdef MOCAP_WITH_MPI
    const int failed = tools::launched_by_mpi() ? tools::run_suite_mpi(suite, o, argc, argv, root) : tools::run_suite(suite, o);
#else
    const int failed = tools::run_suite(suite, o);
#endif
    if (!root) return failed ? tools::kBadInput : tools::kOk;
    fmt::print("mocap-eval: {} written (results.json, results.md, plots){}\n", out,
               failed ? fmt::format("; {} runs failed (listed in results.md)", failed) : "");
    return failed ? tools::kBadInput : tools::kOk;
  });
}

// mocap-eval: runs a suite (datasets x trackers x seeds, each a mocap-run of its own) and
// reports μ, σ, μθ, σθ, speed, reductions between trackers and plots (docs/eval.md).
//
//   mocap-eval SUITE.toml --out DIR [--resume]
#include "mocap/pipeline/eval.h"
#include "mocap/pipeline/eval_mpi.h"
#include "mocap/pipeline/tool_main.h"
#include "mocap/error.h"

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <unistd.h>

using namespace mocap;

int main(int argc, char** argv) {
  return pipeline::guarded_main("mocap-eval", [&]() -> int {
    CLI::App app{"mocap-eval: every tracker on every dataset for every seed, and the report"};
    std::string suite_file, out, mocap_run;
    pipeline::EvalOptions o;
    app.add_option("suite", suite_file, "suite file (TOML)")->required()->check(CLI::ExistingFile);
    app.add_option("--out,-o", out, "output folder (results.json, results.md, plots, runs/)")->required();
    app.add_flag("--resume", o.resume, "run only the runs without a valid result");
    app.add_option("--mocap-run", mocap_run, "the mocap-run program (default: the one beside mocap-eval)");
    app.add_flag("--quiet", o.quiet, "no progress lines");
    try {
      app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
      return app.exit(e) == 0 ? pipeline::kOk : pipeline::kUsage;
    }
    const pipeline::Suite suite = pipeline::Suite::load(suite_file);
    o.out = out;
    o.mocap_run = mocap_run.empty() ? std::filesystem::canonical("/proc/self/exe").parent_path() / "mocap-run"
                                    : std::filesystem::path(mocap_run);
    if (!std::filesystem::exists(o.mocap_run))
      throw mocap::Error(fmt::format("{}: mocap-run not found", o.mocap_run.string()));
    bool root = true;
    const int failed = pipeline::launched_by_mpi() ? pipeline::run_suite_mpi(suite, o, argc, argv, root)
                                                   : pipeline::run_suite(suite, o);
    if (!root) return failed ? pipeline::kBadInput : pipeline::kOk;
    fmt::print("mocap-eval: {} written (results.json, results.md, plots){}\n", out,
               failed ? fmt::format("; {} runs failed (listed in results.md)", failed) : "");
    return failed ? pipeline::kBadInput : pipeline::kOk;
  });
}

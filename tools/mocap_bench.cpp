// mocap-bench: throughput of mocap's hot paths against their reference implementations,
// measured in the same run.
//
//   mocap-bench likelihood [--json] [--poses N] [--seconds S] [--body FILE]
//   mocap-bench carve [--json] [--seconds S]
#include "bench/carve_bench.h"
#include "bench/likelihood_bench.h"
#include "common/tool_main.h"

#include <CLI/CLI.hpp>

int main(int argc, char** argv) {
  return mocap::tools::guarded_main("mocap-bench", [&]() -> int {
    CLI::App app{"mocap-bench: throughput of the likelihood and the carver against their references"};
    app.require_subcommand(1);
    mocap::bench::LikelihoodBenchOptions lo;
    lo.body_file = (mocap::tools::config_dir() / "body" / "default.toml").string();
    auto* lik = app.add_subcommand("likelihood", "poses scored per second, fast vs reference, 2 and 1 cm, 1 and 2 threads");
    lik->add_flag("--json", lo.json, "print one JSON object");
    lik->add_option("--poses", lo.poses, "distinct poses scored")->check(CLI::Range(16, 1 << 20));
    lik->add_option("--reference-poses", lo.reference_poses, "poses scored by the reference")->check(CLI::Range(1, 1 << 16));
    lik->add_option("--seconds", lo.seconds, "minimum time per measurement")->check(CLI::Range(0.05, 600.0));
    lik->add_option("--body", lo.body_file, "body file")->check(CLI::ExistingFile);
    mocap::bench::CarveBenchOptions co;
    co.body_file = lo.body_file;
    auto* carve = app.add_subcommand("carve", "frames carved per second, Embree vs brute force, 2 and 1 cm, 1 and 2 threads");
    carve->add_flag("--json", co.json, "print one JSON object");
    carve->add_option("--seconds", co.seconds, "minimum time per measurement")->check(CLI::Range(0.05, 600.0));
    try {
      app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
      return app.exit(e) == 0 ? mocap::tools::kOk : mocap::tools::kUsage;
    }
    if (*lik) return mocap::bench::run_likelihood_bench(lo);
    if (*carve) return mocap::bench::run_carve_bench(co);
    return mocap::tools::kUsage;
  });
}

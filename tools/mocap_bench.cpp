// mocap-bench: throughput of mocap's hot paths against their reference implementations,
// measured in the same run.
//
//   mocap-bench likelihood [--json] [--poses N] [--seconds S] [--rounds R] [--body FILE]... [--bodytrack DIR]
//   mocap-bench carve [--json] [--seconds S]
#include "bench/carve_bench.h"
#include "bench/likelihood_bench.h"
#include "mocap/pipeline/tool_main.h"

#include <CLI/CLI.hpp>

#include <filesystem>
#include <string>
#include <vector>

int main(int argc, char** argv) {
  return mocap::pipeline::guarded_main("mocap-bench", [&]() -> int {
    CLI::App app{"mocap-bench: throughput of the likelihood and the carver against their references"};
    app.require_subcommand(1);
    mocap::bench::LikelihoodBenchOptions lo;
    const auto body_dir = mocap::pipeline::config_dir() / "body";
    const std::vector<std::string> default_bodies = {(body_dir / "default.toml").string(),
                                                     (body_dir / "superellipsoid.toml").string()};
    // The bodytrack sequence beside the project, where the shared data usually is.
    const auto bodytrack = mocap::pipeline::config_dir().parent_path().parent_path() / "shared" / "data" /
                           "bodytrack-sequenceB" / "sequenceB_1";
    if (std::filesystem::exists(bodytrack / "BodyShapeParameters.txt")) lo.bodytrack_dir = bodytrack.string();
    auto* lik =
        app.add_subcommand("likelihood", "poses scored per second, fast vs reference, 4, 2 and 1 cm, 1 and 2 threads");
    lik->add_flag("--json", lo.json, "print one JSON object");
    lik->add_option("--poses", lo.poses, "distinct poses scored")->check(CLI::Range(16, 1 << 20));
    lik->add_option("--reference-poses", lo.reference_poses, "poses scored by the reference")
        ->check(CLI::Range(1, 1 << 16));
    lik->add_option("--seconds", lo.seconds, "minimum time per measurement, split over the rounds")
        ->check(CLI::Range(0.05, 600.0));
    lik->add_option("--rounds", lo.rounds,
                    "rounds in which the bodies take turns; each rate is the body's best round (default 3)")
        ->check(CLI::Range(1, 100));
    lik->add_option("--body", lo.body_files,
                    "body file (repeat for several; default: default.toml and superellipsoid.toml)")
        ->check(CLI::ExistingFile);
    lik->add_option("--bodytrack", lo.bodytrack_dir,
                    "a PARSEC bodytrack sequence folder: also score the body mocap builds for it (default: the shared "
                    "data's sequenceB_1 when it is there)")
        ->check(CLI::ExistingDirectory);
    mocap::bench::CarveBenchOptions co;
    co.body_file = default_bodies.front();
    auto* carve =
        app.add_subcommand("carve", "frames carved per second, Embree vs brute force, 2 and 1 cm, 1 and 2 threads");
    carve->add_flag("--json", co.json, "print one JSON object");
    carve->add_option("--seconds", co.seconds, "minimum time per measurement")->check(CLI::Range(0.05, 600.0));
    try {
      app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
      return app.exit(e) == 0 ? mocap::pipeline::kOk : mocap::pipeline::kUsage;
    }
    if (lo.body_files.empty()) lo.body_files = default_bodies;
    if (*lik) return mocap::bench::run_likelihood_bench(lo);
    if (*carve) return mocap::bench::run_carve_bench(co);
    return mocap::pipeline::kUsage;
  });
}

// mocap-run: track a person through a multi-camera dataset with a filter plugin.
//
//   mocap-run --config run.toml [--out DIR] [--threads N] [--seed S] [--set section.key=value]
//   mocap-run --dataset DIR --filter NAME [--out DIR] [--set section.key=value]
//   mocap-run --demo
//   mocap-run --list-plugins
#include "mocap/log.h"
#include "mocap/pipeline/run_config.h"
#include "mocap/pipeline/session.h"
#include "mocap/pipeline/tool_main.h"
#include "mocap/plugin_loader.h"

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <fmt/std.h>

#include <atomic>
#include <csignal>
#include <cstdio>
#include <optional>

namespace {

using namespace mocap;

int list_plugins() {
  PluginLoader loader;
  auto all = loader.list();
  fmt::print("plugin folders searched: {}\n", fmt::join(loader.dirs(), ", "));
  if (all.empty()) fmt::print("no filter plugins found\n");
  for (const auto& p : all) fmt::print("  {:<10} {}  ({})\n", p.name, p.description, p.origin);
  return pipeline::kOk;
}

std::atomic<bool> g_stop{false};
extern "C" void on_signal(int) { g_stop = true; }

int run(pipeline::RunConfig rc, const std::string& config_name, const std::string& out, bool verbose) {
  StderrLogger log(verbose ? LogLevel::Debug : LogLevel::Info);
  pipeline::Session session(std::move(rc), config_name, out, log);
  fmt::print("{}", session.banner());
  std::fflush(stdout);
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  const pipeline::PipelineResult r = session.run(g_stop);
  fmt::print("{}", session.summary(r));
  return r.interrupted ? pipeline::kInterrupted : pipeline::kOk;
}

}  // namespace

int main(int argc, char** argv) {
  return pipeline::guarded_main("mocap-run", [&]() -> int {
    CLI::App app{"mocap-run: markerless multi-camera motion capture with particle filters"};
    std::string config, out, dataset, filter_name, bvh_names;
    bool demo = false, list = false, verbose = false;
    std::optional<int> threads, frames;
    std::optional<std::uint64_t> seed;
    std::vector<std::string> sets;
    app.add_option("--config,-c", config, "run config (TOML)");
    app.add_option("--dataset,-d", dataset, "dataset folder (with --filter: a run with default settings)");
    app.add_option("--filter,-f", filter_name, "filter plugin for --dataset (spf, apf, hsapf, ...)");
    app.add_flag("--demo", demo, "run the built-in demo (configs/demo.toml)");
    app.add_flag("--list-plugins", list, "list the filter plugins that can be loaded");
    app.add_flag("--verbose,-v", verbose, "also log the trackers' details (each limb search move)");
    app.add_option("--out,-o", out, "output folder");
    app.add_option("--threads,-j", threads, "worker threads (0: all cores)")->check(CLI::Range(0, 1024));
    app.add_option("--seed", seed, "random seed (overrides [run] seed)");
    app.add_option("--set", sets, "override a config key, section.key=value (TOML value; repeatable)");
    app.add_option("--frames", frames, "frames to track (overrides [run] frames; 0: all)")
        ->check(CLI::Range(0, 10'000'000));
    app.add_option("--bvh-names", bvh_names, "motion.bvh's joint names: mocap or cmu (overrides [output] bvh_names)")
        ->check(CLI::IsMember({"mocap", "cmu"}));
    try {
      app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
      return app.exit(e) == 0 ? pipeline::kOk : pipeline::kUsage;
    }
    if (list) return list_plugins();
    const auto usage = [](const char* message) {
      fmt::print(stderr, "mocap-run: error: {}\n", message);
      return pipeline::kUsage;
    };
    std::string name = config;
    pipeline::RunConfig rc;
    if (!dataset.empty() && !config.empty()) {
      // A run config on another dataset (what mocap-eval does): --dataset replaces [dataset] path.
      if (demo || !filter_name.empty())
        return usage("--config with --dataset takes the filter from the config, not --filter or --demo");
      rc = pipeline::read_run_config(config, sets);
      rc.dataset = dataset;
    } else if (!dataset.empty()) {
      if (demo) return usage("--dataset goes with --filter or --config, not with --demo");
      rc = pipeline::shortcut_run_config(dataset, filter_name.empty() ? "hsapf" : filter_name, sets);
      name = "--dataset " + dataset;
    } else {
      if (!filter_name.empty())
        return usage("--filter goes with --dataset (a run config names its filter in [filter] type)");
      if (demo) name = (pipeline::config_dir() / "demo.toml").string();
      if (name.empty()) return usage("give --config FILE, --dataset DIR or --demo (see --help)");
      rc = pipeline::read_run_config(name, sets);
    }
    if (frames) rc.frames = *frames;
    if (threads) rc.threads = *threads;
    if (seed) rc.seed = *seed;
    if (!bvh_names.empty()) rc.bvh_names = bvh_names == "cmu" ? BvhNames::Cmu : BvhNames::Mocap;
    return run(std::move(rc), name, out, verbose);
  });
}

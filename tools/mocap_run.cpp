// mocap-run: track a person through a multi-camera dataset with a filter plugin.
//
//   mocap-run --config run.toml [--out DIR] [--threads N] [--seed S]
//   mocap-run --demo [--out DIR]
//   mocap-run --list-plugins
#include "common/run_config.h"
#include "common/tool_main.h"
#include "mocap/body_model.h"
#include "mocap/log.h"
#include "mocap/plugin_loader.h"

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <fmt/std.h>

#include <numbers>

namespace {

using namespace mocap;

int list_plugins() {
  PluginLoader loader;
  auto all = loader.list();
  fmt::print("plugin folders searched: {}\n", fmt::join(loader.dirs(), ", "));
  if (all.empty()) fmt::print("no filter plugins found\n");
  for (const auto& p : all) fmt::print("  {:<10} {}  ({})\n", p.name, p.description, p.origin);
  return tools::kOk;
}

int run(const std::filesystem::path& config_path, std::optional<int> threads, std::optional<std::uint64_t> seed) {
  tools::RunConfig rc = tools::read_run_config(config_path);
  if (threads) rc.threads = *threads;
  if (seed) rc.seed = *seed;
  const BodyModel body = BodyModel::load(rc.body_file);
  const Shbm shbm = rc.shbm_file ? Shbm::load(*rc.shbm_file, body) : body.shbm();

  StderrLogger log;
  PluginLoader loader;
  FilterSetup setup;
  setup.body = &body;
  setup.shbm = &shbm;
  setup.options = &rc.filter_options;
  setup.seed = rc.seed;
  setup.log = &log;
  auto filter = loader.create(rc.filter, setup);
  rc.file.check_unused();  // after the plugin has read its options

  fmt::print("mocap-run: config {}\n", config_path.string());
  fmt::print("  body      {} ({}): {} links, {} DoF\n", body.name(), rc.body_file.string(), body.link_count(),
             body.dof_count());
  for (const auto& lv : shbm.levels())
    fmt::print("  model     {}: {} links, {} DoF ({} new)\n", lv.name, lv.links.size(), lv.dofs.size(),
               lv.new_dofs.size());
  fmt::print("  filter    {} from {}: {}\n", filter->name(), filter->origin(), filter->description());
  fmt::print("  seed      {}, threads {}\n", rc.seed, rc.threads == 0 ? std::string("all") : std::to_string(rc.threads));
  fmt::print("would track {} frames of {}\n", rc.frames,
             rc.dataset ? rc.dataset->string() : std::string("the built-in demo scene"));
  return tools::kOk;
}

}  // namespace

int main(int argc, char** argv) {
  return tools::guarded_main("mocap-run", [&]() -> int {
    CLI::App app{"mocap-run: markerless multi-camera motion capture with particle filters"};
    std::string config;
    bool demo = false, list = false;
    std::optional<int> threads;
    std::optional<std::uint64_t> seed;
    std::string out;
    app.add_option("--config,-c", config, "run config (TOML)");
    app.add_flag("--demo", demo, "run the built-in demo (configs/demo.toml)");
    app.add_flag("--list-plugins", list, "list the filter plugins that can be loaded");
    app.add_option("--out,-o", out, "output folder");
    app.add_option("--threads,-j", threads, "worker threads (0: all cores)")->check(CLI::Range(0, 1024));
    app.add_option("--seed", seed, "random seed (overrides [run] seed)");
    try {
      app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
      return app.exit(e) == 0 ? tools::kOk : tools::kUsage;
    }
    if (list) return list_plugins();
    if (demo) config = (tools::config_dir() / "demo.toml").string();
    if (config.empty()) {
      fmt::print(stderr, "mocap-run: error: give --config FILE or --demo (see --help)\n");
      return tools::kUsage;
    }
    return run(config, threads, seed);
  });
}

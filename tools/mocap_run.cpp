// mocap-run: track a person through a multi-camera dataset with a filter plugin.
//
//   mocap-run --config run.toml [--out DIR] [--threads N] [--seed S]
//   mocap-run --dataset DIR --filter NAME [--out DIR]
//   mocap-run --demo
//   mocap-run --list-plugins
#include "common/eval.h"
#include "common/pipeline.h"
#include "common/run_config.h"
#include "common/scene.h"
#include "common/synth.h"
#include "common/tool_main.h"
#include "mocap/body_model.h"
#include "mocap/dataset.h"
#include "mocap/evaluator.h"
#include "mocap/likelihood/overlap_likelihood.h"
#include "mocap/log.h"
#include "mocap/plugin_loader.h"

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <fmt/std.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <numbers>
#include <optional>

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

std::atomic<bool> g_stop{false};
extern "C" void on_signal(int) { g_stop = true; }

int run(tools::RunConfig rc, const std::string& config_name, std::optional<int> threads, std::optional<std::uint64_t> seed,
        const std::string& out_dir) {
  if (threads) rc.threads = *threads;
  if (seed) rc.seed = *seed;
  // Without a dataset: the built-in demo, a walk rendered by mocap-synth's renderer into a
  // dataset beside the outputs, then the whole pipeline on it.
  const std::filesystem::path demo_out = out_dir.empty() ? std::filesystem::path("mocap-out") / "demo" : std::filesystem::path(out_dir);
  if (!rc.dataset) {
    tools::SynthOptions so;
    so.demo = true;
    so.frames = rc.frames > 0 ? rc.frames : 40;
    so.seed = rc.seed;
    so.voxel_size = rc.voxel_size;
    so.out = demo_out.string() + "-dataset";
    so.force = true;
    so.render.threads = rc.threads;
    so.background_frames = 0;
    const auto t0 = std::chrono::steady_clock::now();
    const tools::SynthSummary sum = tools::make_dataset(so);
    fmt::print("demo      rendered {} frames of a walk for 4 cameras into {} ({:.1f} s)\n", sum.frames, so.out.string(),
               std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    rc.dataset = so.out;
  }
  // A dataset may carry the subject's proportions (body.toml of mocap-synth); a run config's
  // [body] file wins over it.
  std::optional<Dataset> dataset;
  if (rc.dataset) dataset = Dataset::load(*rc.dataset);
  if (dataset && dataset->body && !rc.body_given) rc.body_file = *dataset->body;
  // The body's per-frame motions are for its motion_fps; a dataset at another rate scales them.
  BodyModel loaded = BodyModel::load(rc.body_file);
  if (dataset && dataset->body_shape && !rc.body_given)  // bodytrack's body shape file: the subject's proportions
    loaded = bodytrack_body(*dataset->body_shape, loaded);
  const BodyModel body = loaded.at_frame_rate(dataset->fps);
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

  fmt::print("mocap-run: config {}\n", config_name);
  fmt::print("  body      {} ({}): {} links, {} DoF\n", body.name(), rc.body_file.string(), body.link_count(),
             body.dof_count());
  for (const auto& lv : shbm.levels())
    fmt::print("  model     {}: {} links, {} DoF ({} new)\n", lv.name, lv.links.size(), lv.dofs.size(),
               lv.new_dofs.size());
  fmt::print("  filter    {} from {}: {}\n", filter->name(), filter->origin(), filter->description());
  fmt::print("  seed      {}, threads {}\n", rc.seed, rc.threads == 0 ? std::string("all") : std::to_string(rc.threads));
  const Dataset& ds = *dataset;
  const std::filesystem::path out =
      !out_dir.empty() ? std::filesystem::path(out_dir) : rc.dataset == demo_out.string() + "-dataset" ? demo_out
                                                                                                       : std::filesystem::path("mocap-out") / ds.name;
  fmt::print("  dataset   {} ({}): {} cameras, {} frames at {} fps\n", ds.name, rc.dataset->string(), ds.cameras.size(),
             ds.frames, ds.fps);
  std::fflush(stdout);
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  const tools::PipelineResult r = tools::run_pipeline(rc, ds, body, shbm, *filter, out, log, g_stop);
  fmt::print("outputs   {}: poses.csv, joints.csv, joints.trc, motion.bvh, motion.glb, angles.png, metrics.json, overlays/ "
             "({} frames{})\n",
             r.out.string(), r.frames_done, r.interrupted ? ", interrupted" : "");
  if (const tools::RunOutcome m = tools::read_run_metrics(out / "metrics.json"); m.ok)
    fmt::print("metrics   mean joint error {:.1f} mm (sd {:.1f}), mean joint-angle error {:.2f} deg (sd {:.2f}), {:.0f} frames/s "
               "tracking, {:.0f} frames/s whole run, {:.0f} evaluations a frame\n",
               m.mu, m.sigma, m.mu_theta, m.sigma_theta, m.fps, m.fps_whole, m.evaluations);
  return r.interrupted ? tools::kInterrupted : tools::kOk;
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
    std::string dataset, filter_name;
    app.add_option("--config,-c", config, "run config (TOML)");
    app.add_option("--dataset,-d", dataset, "dataset folder (with --filter: a run with default settings)");
    app.add_option("--filter,-f", filter_name, "filter plugin for --dataset (spf, apf, hsapf, ...)");
    app.add_flag("--demo", demo, "run the built-in demo (configs/demo.toml)");
    app.add_flag("--list-plugins", list, "list the filter plugins that can be loaded");
    app.add_option("--out,-o", out, "output folder");
    app.add_option("--threads,-j", threads, "worker threads (0: all cores)")->check(CLI::Range(0, 1024));
    app.add_option("--seed", seed, "random seed (overrides [run] seed)");
    std::optional<int> frames;
    std::vector<std::string> sets;
    app.add_option("--set", sets, "override a config key, section.key=value (TOML value; repeatable; with --config)");
    app.add_option("--frames", frames, "frames to track (overrides [run] frames; 0: all)")->check(CLI::Range(0, 10'000'000));
    std::string bvh_names;
    app.add_option("--bvh-names", bvh_names, "motion.bvh's joint names: mocap or cmu (overrides [output] bvh_names)")
        ->check(CLI::IsMember({"mocap", "cmu"}));
    try {
      app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
      return app.exit(e) == 0 ? tools::kOk : tools::kUsage;
    }
    if (list) return list_plugins();
    const auto overrides = [&](tools::RunConfig& rc) {
      if (frames) rc.frames = *frames;
      if (!bvh_names.empty()) rc.bvh_names = bvh_names == "cmu" ? BvhNames::Cmu : BvhNames::Mocap;
    };
    if (!dataset.empty() && !config.empty()) {
      // A run config on another dataset (what mocap-eval does): --dataset replaces [dataset] path.
      if (demo || !filter_name.empty()) {
        fmt::print(stderr, "mocap-run: error: --config with --dataset takes the filter from the config, not --filter or --demo\n");
        return tools::kUsage;
      }
      tools::RunConfig rc = tools::read_run_config(config, sets);
      rc.dataset = dataset;
      overrides(rc);
      return run(rc, config, threads, seed, out);
    }
    if (!dataset.empty()) {
      if (demo) {
        fmt::print(stderr, "mocap-run: error: --dataset goes with --filter or --config, not with --demo\n");
        return tools::kUsage;
      }
      tools::RunConfig rc = tools::shortcut_run_config(dataset, filter_name.empty() ? "hsapf" : filter_name);
      overrides(rc);
      return run(rc, "--dataset " + dataset, threads, seed, out);
    }
    if (demo) config = (tools::config_dir() / "demo.toml").string();
    if (config.empty()) {
      fmt::print(stderr, "mocap-run: error: give --config FILE, --dataset DIR or --demo (see --help)\n");
      return tools::kUsage;
    }
    tools::RunConfig rc = tools::read_run_config(config, sets);
    overrides(rc);
    return run(rc, config, threads, seed, out);
  });
}

// mocap-synth: a multi-camera dataset with ground truth from real motion capture (BVH) or the
// built-in walk, rendered with Embree (docs/synth.md).
//
//   mocap-synth --bvh FILE --out DIR [--frames N] [--rig FILE|DIR] [--seed S] [--noise FILE] ...
//   mocap-synth --config FILE            (the same as TOML: [synth] and [noise])
//   mocap-synth --demo --out DIR
#include "mocap/pipeline/synth.h"
#include "mocap/pipeline/tool_main.h"
#include "mocap/config.h"

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <chrono>
#include <cstdio>
#include <unistd.h>

using namespace mocap;

int main(int argc, char** argv) {
  return pipeline::guarded_main("mocap-synth", [&]() -> int {
    CLI::App app{"mocap-synth: render a multi-camera dataset with ground truth from a BVH file or the built-in walk"};
    std::string config, bvh, out, rig, noise, body;
    std::optional<int> frames, first, threads;
    std::optional<std::uint64_t> seed;
    std::optional<double> fps, bvh_fps, unit_scale, variation, sensor_noise;
    bool demo = false, no_images = false, force = false, quiet = false;
    app.add_option("--config", config, "TOML file with [synth] options and a [noise] table")->check(CLI::ExistingFile);
    app.add_option("--bvh", bvh, "motion capture file (BVH) to render")->check(CLI::ExistingFile);
    app.add_flag("--demo", demo, "render the built-in procedural walk (no file needed)");
    app.add_option("--out", out, "output dataset folder (written whole, or not at all)");
    app.add_option("--frames", frames, "frames to write (default: all; demo 100)")->check(CLI::Range(1, 1'000'000));
    app.add_option("--first", first, "first BVH frame to use")->check(CLI::Range(0, 1'000'000));
    app.add_option("--bvh-fps", bvh_fps, "the BVH's true frame rate (CMU's files say 30, were captured at 120)")
        ->check(CLI::Range(1.0, 10000.0));
    app.add_option("--fps", fps, "output frame rate (takes every n-th BVH frame)")->check(CLI::Range(1.0, 10000.0));
    app.add_option("--unit-scale", unit_scale, "metres per BVH length unit (default 0.056444, CMU)")
        ->check(CLI::Range(1e-6, 1e3));
    app.add_option("--rig", rig, "camera rig: a rig TOML or a dataset folder (default: the 4-camera room)")
        ->check(CLI::ExistingPath);
    app.add_option("--body", body, "the tracker's body model to retarget to (default configs/body/default.toml)")
        ->check(CLI::ExistingFile);
    app.add_option("--seed", seed, "seed of the subject's shapes, the noise and the calibration error");
    app.add_option("--noise", noise, "TOML file with a [noise] table (masks and calibration)")
        ->check(CLI::ExistingFile);
    app.add_option("--variation", variation, "how much the subject's shapes differ from the model (0.15 = 15%)")
        ->check(CLI::Range(0.0, 0.5));
    app.add_option("--sensor-noise", sensor_noise, "image noise, grey levels (default 2.5)")
        ->check(CLI::Range(0.0, 100.0));
    app.add_flag("--no-images", no_images, "write masks only");
    app.add_flag("--force", force, "replace an existing output folder");
    app.add_option("--threads", threads, "threads (default: all cores)")->check(CLI::Range(1, 1024));
    app.add_flag("--quiet", quiet, "no progress bar");
    try {
      app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
      return app.exit(e) == 0 ? pipeline::kOk : pipeline::kUsage;
    }
    pipeline::SynthOptions o;
    Config file = Config::empty();
    if (!config.empty()) {
      file = Config::load(config);
      o = pipeline::SynthOptions::from_config(file);
      file.check_unused();
    }
    if (!bvh.empty()) o.bvh = bvh;
    if (demo) o.demo = true;
    if (!out.empty()) o.out = out;
    if (frames) o.frames = *frames;
    if (first) o.first = *first;
    if (bvh_fps) o.bvh_fps = *bvh_fps;
    if (fps) o.fps = *fps;
    if (unit_scale) o.unit_scale = *unit_scale;
    if (!rig.empty()) o.rig = rig;
    if (!body.empty()) o.body_file = body;
    if (seed) o.seed = *seed;
    if (variation) o.variation = *variation;
    if (sensor_noise) o.render.noise_sigma = *sensor_noise;
    if (no_images) o.images = false;
    if (force) o.force = true;
    if (threads) o.render.threads = *threads;
    if (!noise.empty()) {
      const Config n = Config::load(noise);
      o.noise = pipeline::MaskNoise::from_config(n.table("noise"));
      n.check_unused();
    }
    const auto t0 = std::chrono::steady_clock::now();
    // The library's progress bar (pipeline::Progress), or nothing with --quiet.
    const std::function<void(int, int)> progress = quiet ? [](int, int) {} : std::function<void(int, int)>{};
    const pipeline::SynthSummary s = pipeline::make_dataset(o, progress);
    const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    fmt::print("mocap-synth: wrote {} ({} from {})\n", o.out.string(), o.demo ? "demo" : "dataset", s.source);
    fmt::print("  frames    {} at {:.4g} fps, {} cameras of {} x {}{}\n", s.frames, s.fps, s.cameras, s.width, s.height,
               s.dropped ? fmt::format(", {} camera frames dropped by the noise model", s.dropped) : "");
    if (s.residual_mm) {
      std::string per;
      for (std::size_t j = 0; j < 15; ++j) per += fmt::format(" {} {:.1f}", kJointNames[j], (*s.residual_mm)[j]);
      fmt::print("  retarget  mean joint residual {:.1f} mm;{}\n", s.mean_residual_mm, per);
    }
    fmt::print("  time      {:.1f} s: retarget {:.1f} s, render {:.1f} s ({:.1f} ms a frame), write {:.1f} s\n", total,
               s.retarget_s, s.render_s, 1000 * s.render_s / std::max(1, s.frames), s.write_s);
    return pipeline::kOk;
  });
}

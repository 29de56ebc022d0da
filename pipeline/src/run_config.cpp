#include "mocap/pipeline/run_config.h"

#include "mocap/pipeline/tool_main.h"
#include "mocap/error.h"

#include <fmt/format.h>

namespace mocap::pipeline {

namespace {

std::filesystem::path find_shipped(const Config& c, std::string_view key, const std::string& sub,
                                   const std::filesystem::path& fallback) {
  std::filesystem::path p = c.get_path(key, fallback);
  if (std::filesystem::exists(p)) return p;
  auto shipped = config_dir() / sub / std::filesystem::path(c.get<std::string>(key, fallback.string())).filename();
  if (std::filesystem::exists(shipped)) return shipped;
  c.fail(key, fmt::format("file '{}' not found", p.string()));
}

}  // namespace

namespace {

void apply_sets(Config& c, const std::vector<std::string>& sets) {
  for (const auto& s : sets) {
    const auto eq = s.find('=');
    if (eq == std::string::npos) throw Error(fmt::format("--set {}: expected section.key=value", s));
    c.set(s.substr(0, eq), s.substr(eq + 1), "--set " + s);
  }
}

RunConfig interpret(Config file) {
  RunConfig r;
  r.file = std::move(file);
  const Config& c = r.file;

  const Config run = c.table("run");
  r.frames = int(run.get_in_range("frames", std::int64_t(0), 0, 10'000'000));
  r.seed = std::uint64_t(run.get_in_range("seed", std::int64_t(1), 0, std::numeric_limits<std::int64_t>::max()));
  r.threads = int(run.get_in_range("threads", std::int64_t(0), 0, 1024));
  r.iterations = int(run.get_in_range("iterations", std::int64_t(1), 1, 100'000));
  r.smoothing = int(run.get_in_range("smoothing", std::int64_t(0), 0, 1000));

  const Config body = c.table("body");
  r.body_given = body.has("file");
  r.body_file = find_shipped(body, "file", "body", config_dir() / "body" / "default.toml");
  if (body.has("shbm")) r.shbm_file = find_shipped(body, "shbm", "shbm", {});
  // Calibration is on by default for a body mocap picks (the default body, or a dataset's
  // body.toml), and off for one the config names in [body] file (a calibrated body, a subject's
  // measured one), which is then tracked as it is.
  r.calibrate = body.get<bool>("calibrate", !r.body_given);
  r.calibration_frames = int(body.get_in_range("calibration_frames", std::int64_t(r.calibration_frames), 1, 100'000));
  r.calibration_rounds = int(body.get_in_range("calibration_rounds", std::int64_t(r.calibration_rounds), 1, 20));
  r.calibrate_on_silhouettes =
      body.get_choice("calibration_data", "silhouettes", {"silhouettes", "voxels"}) == "silhouettes";
  r.shape_fit.exponents = body.get<bool>("calibrate_exponents", false);
  r.shape_fit.links = body.get<std::vector<std::string>>("calibration_links", {});
  r.shape_fit.max_change = body.get_in_range("calibration_max_change", r.shape_fit.max_change, 0.01, 0.8);

  r.filter_options = c.table("filter");
  r.filter = r.filter_options.require<std::string>("type");

  const Config ds = c.table("dataset");
  if (ds.has("path")) r.dataset = ds.require_path("path");

  r.likelihood = likelihood::LikelihoodOptions::from_config(c.table("likelihood"));
  r.carve = carve::CarveOptions::from_config(c.table("carve"));
  r.segmentation = carve::SegmentationOptions::from_config(c.table("segmentation"));
  r.refine = PoseRefineOptions::from_config(c.table("refine"));

  r.overlay_every = int(c.table("output").get_in_range("overlay_every", std::int64_t(r.overlay_every), 0, 1'000'000));
  r.diagnostics_every = int(c.table("output").get_in_range("diagnostics_every", std::int64_t(0), 0, 1'000'000));
  r.overlay_scale = c.table("output").get_in_range("overlay_scale", r.overlay_scale, 0.05, 1.0);
  r.bvh_names =
      c.table("output").get_choice("bvh_names", "mocap", {"mocap", "cmu"}) == "cmu" ? BvhNames::Cmu : BvhNames::Mocap;

  const Config demo = c.table("demo");
  r.voxel_size = demo.get_in_range("voxel_size", 0.02, 0.002, 0.2);
  return r;
}

}  // namespace

RunConfig read_run_config(const std::filesystem::path& path, const std::vector<std::string>& sets) {
  Config c = Config::load(path);
  apply_sets(c, sets);
  return interpret(std::move(c));
}

RunConfig shortcut_run_config(const std::filesystem::path& dataset, const std::string& filter,
                              const std::vector<std::string>& sets) {
  Config c = Config::empty("--dataset");
  c.set("filter.type", fmt::format("\"{}\"", filter), "--filter " + filter);
  apply_sets(c, sets);
  RunConfig r = interpret(std::move(c));
  r.dataset = dataset;
  return r;
}

}  // namespace mocap::pipeline

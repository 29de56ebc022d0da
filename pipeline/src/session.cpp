#include "mocap/pipeline/session.h"

#include "mocap/bodytrack.h"

#include "mocap/pipeline/run_metrics.h"
#include "mocap/pipeline/synth.h"
#include "mocap/pipeline/video.h"

#include <fmt/format.h>
#include <fmt/std.h>

namespace mocap::pipeline {

Session::Session(RunConfig rc, std::string config_name, const std::filesystem::path& out, Logger& log)
    : rc_(std::move(rc)), config_name_(std::move(config_name)), log_(log) {
  // Without a dataset: the built-in demo, a walk rendered by mocap-synth's renderer into a
  // dataset beside the outputs.
  const bool demo = !rc_.dataset;
  const std::filesystem::path demo_out = out.empty() ? std::filesystem::path("mocap-out") / "demo" : out;
  if (demo) {
    SynthOptions so;
    so.demo = true;
    so.frames = rc_.frames > 0 ? rc_.frames : 40;
    so.seed = rc_.seed;
    so.voxel_size = rc_.voxel_size;
    so.out = demo_out.string() + "-dataset";
    so.force = true;
    so.render.threads = rc_.threads;
    so.background_frames = 0;
    const SynthSummary sum = make_dataset(so);
    log_.info(fmt::format("demo: rendered {} frames of a walk for {} cameras into {} ({:.1f} s)", sum.frames,
                          sum.cameras, so.out.string(), sum.render_s + sum.retarget_s + sum.write_s));
    rc_.dataset = so.out;
  }
  dataset_ = std::make_unique<Dataset>(Dataset::load(*rc_.dataset));
  check_dataset_videos(*dataset_, log_);
  // A dataset may carry the subject's proportions (body.toml of mocap-synth, bodytrack's body
  // shape); a run config's [body] file wins over it.
  if (dataset_->body && !rc_.body_given) rc_.body_file = *dataset_->body;
  BodyModel loaded = BodyModel::load(rc_.body_file);
  if (dataset_->body_shape && !rc_.body_given) loaded = bodytrack_body(*dataset_->body_shape, loaded);
  // The body's per-frame motions are for its motion_fps; a dataset at another rate scales them.
  body_ = std::make_unique<BodyModel>(loaded.at_frame_rate(dataset_->fps));
  shbm_ = std::make_unique<Shbm>(rc_.shbm_file ? Shbm::load(*rc_.shbm_file, *body_) : body_->shbm());
  FilterSetup setup;
  setup.body = body_.get();
  setup.shbm = shbm_.get();
  setup.options = &rc_.filter_options;
  setup.seed = rc_.seed;
  setup.log = &log_;
  filter_ = loader_.create(rc_.filter, setup);
  rc_.file.check_unused();  // after the plugin has read its options
  out_ = !out.empty() ? out : demo ? demo_out : std::filesystem::path("mocap-out") / dataset_->name;
}

Session::~Session() = default;

std::string Session::banner() const {
  std::string s = fmt::format("mocap-run: config {}\n", config_name_);
  s += fmt::format(
      "  dataset   {} ({}): {} cameras, {} frames at {} fps{}\n", dataset_->name, rc_.dataset->string(),
      dataset_->cameras.size(), dataset_->frames, dataset_->fps,
      rc_.frames > 0 && rc_.frames < dataset_->frames ? fmt::format(", tracking the first {}", rc_.frames) : "");
  s += fmt::format("  body      {} ({}): {} links, {} DoF\n", body_->name(), rc_.body_file.string(),
                   body_->link_count(), body_->dof_count());
  for (const auto& lv : shbm_->levels())
    s += fmt::format("  model     {}: {} links, {} DoF ({} new)\n", lv.name, lv.links.size(), lv.dofs.size(),
                     lv.new_dofs.size());
  s += fmt::format("  filter    {} from {}: {}\n", filter_->name(), filter_->origin(), filter_->description());
  std::vector<std::string> opts;
  for (const auto& o : rc_.filter_options.settings())
    if (o.key != "type") opts.push_back(fmt::format("{} = {}{}", o.key, o.value, o.given ? "" : " (default)"));
  if (!opts.empty()) s += fmt::format("            {}\n", fmt::join(opts, ", "));
  s += fmt::format("  seed      {}, threads {}\n", rc_.seed,
                   rc_.threads == 0 ? std::string("all") : std::to_string(rc_.threads));
  s += fmt::format("  out       {}\n", out_.string());
  return s;
}

PipelineResult Session::run(const std::atomic<bool>& stop) {
  return run_pipeline(rc_, *dataset_, *body_, *shbm_, *filter_, out_, log_, stop);
}

std::string Session::summary(const PipelineResult& r) const {
  const RunSummary& t = r.summary;
  const double total = std::max(t.total, 1e-9);
  auto pct = [&](double x) { return 100.0 * x / total; };
  std::string s = fmt::format(
      "outputs   {}: poses.csv, joints.csv, joints.trc, motion.bvh, motion.glb, angles.png, trajectory.png, "
      "metrics.json, "
      "overlays/ "
      "({} "
      "frames{})\n",
      r.out.string(), r.frames_done, r.interrupted ? ", interrupted" : "");
  s += fmt::format(
      "speed     {:.1f} frames/s ({} frames in {:.2f} s: decode {:.0f}%, segment {:.0f}%, carve {:.0f}%, "
      "track {:.0f}%, outputs {:.0f}%), {} evaluations a frame\n",
      t.frames_per_second(), t.frames, t.total, pct(t.decode), pct(t.segment), pct(t.carve), pct(t.track), pct(t.sinks),
      t.frames ? t.evaluations / t.frames : 0);
  if (const auto file = r.out / "metrics.json"; std::filesystem::exists(file)) {
    const RunMetrics m = RunMetrics::read(file);
    if (m.mean_joint_error_mm)
      s += fmt::format("accuracy  mean joint error {:.1f} mm (sd {:.1f})", *m.mean_joint_error_mm,
                       m.std_joint_error_mm.value_or(0));
    if (m.mean_angle_error_deg)
      s += fmt::format(", mean joint-angle error {:.2f} deg (sd {:.2f})", *m.mean_angle_error_deg,
                       m.std_angle_error_deg.value_or(0));
    if (m.mean_joint_error_mm) s += "\n";
    if (m.mean_silhouette_iou) {
      s += fmt::format("silhouette IoU with the masks {:.3f}", *m.mean_silhouette_iou);
      if (m.mean_hull_iou) s += fmt::format(" (the carved hull's {:.3f})", *m.mean_hull_iou);
      s += "\n";
    }
  }
  return s;
}

}  // namespace mocap::pipeline

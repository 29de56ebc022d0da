#include "mocap/pipeline/session.h"

#include "mocap/bodytrack.h"
#include "mocap/error.h"

#include "mocap/pipeline/run_metrics.h"
#include "mocap/pipeline/silhouette_fit.h"
#include "mocap/pipeline/synth.h"
#include "mocap/pipeline/outputs.h"
#include "mocap/pipeline/render.h"
#include "mocap/pipeline/video.h"

#include <fmt/format.h>
#include <fmt/std.h>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <chrono>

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
  // The ground truth is read now, not first when the metrics begin (after the subject
  // calibration and the background refinement): a broken file fails the run before any work.
  if (dataset_->joints) (void)read_joints_csv(*dataset_->joints, dataset_->frames);
  if (dataset_->angles) (void)read_poses_csv(*dataset_->angles, *body_, dataset_->frames);
  for (const auto& name : rc_.shape_fit.links) {
    const int l = body_->link_index(name);
    if (l < 0 || !body_->links()[std::size_t(l)].shape)
      throw Error(fmt::format("{}: [body] calibration_links: body '{}' has no link '{}' with a shape", config_name_,
                              body_->name(), name));
  }
  filter_ = make_filter(*body_, *shbm_);
  rc_.file.check_unused();  // after the plugin has read its options
  out_ = !out.empty() ? out : demo ? demo_out : std::filesystem::path("mocap-out") / dataset_->name;
}

Session::~Session() = default;

std::unique_ptr<FilterHandle> Session::make_filter(const BodyModel& body, const Shbm& shbm) {
  FilterSetup setup;
  setup.body = &body;
  setup.shbm = &shbm;
  setup.options = &rc_.filter_options;
  setup.seed = rc_.seed;
  setup.log = &log_;
  return loader_.create(rc_.filter, setup);
}

namespace {

// Keeps each frame's estimate and its carved grid or reduced masks (the calibration's frames).
class CollectSink final : public Sink {
 public:
  explicit CollectSink(bool silhouettes) : silhouettes_(silhouettes) {}
  void frame(const FrameRecord& r) override {
    poses.push_back(r.estimate.pose);
    if (!silhouettes_) {
      grids.push_back(r.grid);
      return;
    }
    masks.emplace_back();
    for (const cv::Mat& m : r.input.masks) masks.back().push_back(reduced_mask(m, kCalibrationWidth));
  }
  void finish(RunSummary&) override {}
  static constexpr int kCalibrationWidth = 320;  // the masks' width for the silhouette fit
  std::vector<VoxelGrid> grids;
  std::vector<std::vector<cv::Mat>> masks;
  std::vector<Eigen::VectorXd> poses;

 private:
  bool silhouettes_;
};

// Keeps the pose and the masks of the frames a clip background is estimated from.
class SampleSink final : public Sink {
 public:
  explicit SampleSink(std::vector<int> frames) : frames_(std::move(frames)) {}
  void frame(const FrameRecord& r) override {
    if (!std::binary_search(frames_.begin(), frames_.end(), r.frame)) return;
    Sample s{r.frame, r.estimate.pose, {}};
    for (const cv::Mat& m : r.input.masks) s.masks.push_back(m.clone());
    samples.push_back(std::move(s));
  }
  void finish(RunSummary&) override {}
  struct Sample {
    int frame;
    Eigen::VectorXd pose;
    std::vector<cv::Mat> masks;
  };
  std::vector<Sample> samples;

 private:
  std::vector<int> frames_;
};

// `camera` with its images `f` times smaller (pixel centres at integers: x' = (x + 0.5) / f - 0.5;
// the skew is a ratio of fx, unchanged).
Camera scaled_camera(const Camera& camera, int f) {
  if (f == 1) return camera;
  Camera s = camera;
  s.width = (camera.width + f - 1) / f;
  s.height = (camera.height + f - 1) / f;
  s.fx = camera.fx / f;
  s.fy = camera.fy / f;
  s.cx = (camera.cx + 0.5) / f - 0.5;
  s.cy = (camera.cy + 0.5) / f - 0.5;
  return s;
}

}  // namespace

std::vector<cv::Mat> Session::clip_backgrounds_now() {
  const std::size_t n = dataset_->cameras.size();
  if (medians_.empty()) {
    medians_.resize(n);
    for (std::size_t c = 0; c < n; ++c)
      if (segmented_from_clip(dataset_->cameras[c]))
        medians_[c] = clip_median(*dataset_, int(c), rc_.segmentation, log_);
  }
  std::vector<cv::Mat> out = medians_;
  for (std::size_t c = 0; c < std::min(n, backgrounds_.size()); ++c)
    if (!backgrounds_[c].empty()) out[c] = backgrounds_[c];
  return out;
}

bool Session::refine_backgrounds(const std::atomic<bool>& stop) {
  const carve::SegmentationOptions& so = rc_.segmentation;
  std::vector<int> clip_cams;
  for (std::size_t c = 0; c < dataset_->cameras.size(); ++c)
    if (segmented_from_clip(dataset_->cameras[c])) clip_cams.push_back(int(c));
  refined_ = true;
  if (so.refine == 0 || clip_cams.empty()) return true;
  const auto t0 = std::chrono::steady_clock::now();
  // The whole clip, whatever the run tracks: the background comes from the same frames as the
  // clip's median.
  const int frames = dataset_->frames;
  const std::vector<int> wanted = clip_sample_frames(frames, so.clip_samples);
  const std::vector<Camera> cams = dataset_->camera_models();
  // The exclusions are drawn at a reduced size, f times smaller (about 480 pixels on the larger
  // side), and enlarged after: the widening (38 pixels at 1920) dwarfs the blocks, and the
  // rendering, widening and enlarging cost a sixteenth at 1920. The widening, refine_widen of
  // the image's larger side, is in reduced pixels.
  std::vector<Camera> small = cams;
  std::vector<cv::Mat> widen(cams.size());
  for (const int c : clip_cams) {
    const Camera& cam = cams[std::size_t(c)];
    const int larger = std::max(cam.width, cam.height), f = std::max(1, larger / 480);
    small[std::size_t(c)] = scaled_camera(cam, f);
    const int r = int(std::lround(so.refine_widen * larger / double(f)));
    if (r > 0) widen[std::size_t(c)] = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 1, 2 * r + 1));
  }
  RenderOptions ro;
  ro.room = false;
  ro.noise_sigma = 0;
  ro.threads = rc_.threads;
  const SubjectRenderer renderer(small, ro);
  for (int pass = 0; pass < so.refine; ++pass) {
    log_.info(fmt::format("segmentation: refining the clip backgrounds, pass {} of {}: tracking frames 0-{}", pass + 1,
                          so.refine, frames - 1));
    RunConfig rc = rc_;
    rc.frames = 0;  // all
    auto filter = make_filter(*body_, *shbm_);
    Pipeline p(rc, *dataset_, *body_, *shbm_, *filter, log_);
    p.set_clip_backgrounds(clip_backgrounds_now());
    auto sink = std::make_unique<SampleSink>(wanted);
    SampleSink& got = *sink;
    p.add_sink(std::move(sink));
    if (rc_.diagnostics_every > 0) p.add_sink(make_diagnostics_sink());
    if (p.run(out_, stop).interrupted) return false;
    // Where the person may be in each sample frame: the model's silhouette and the mask, widened.
    std::vector<std::vector<cv::Mat>> exclude(cams.size()), narrow(cams.size());
    std::vector<int> at;
    for (const auto& smp : got.samples) {
      at.push_back(smp.frame);
      const std::vector<cv::Mat> sil = renderer.render(*body_, smp.pose, 0, std::uint64_t(smp.frame)).masks;
      for (const int c : clip_cams) {
        const cv::Size full(cams[std::size_t(c)].width, cams[std::size_t(c)].height);
        cv::Mat m = sil[std::size_t(c)].clone();
        const cv::Mat& mask = smp.masks[std::size_t(c)];
        if (mask.size() == full) {
          cv::Mat reduced;  // a block with any of the mask in it
          cv::resize(mask, reduced, m.size(), 0, 0, cv::INTER_AREA);
          m |= reduced > 0;
        }
        cv::Mat near, wide;
        cv::resize(m, near, full, 0, 0, cv::INTER_NEAREST);
        if (!widen[std::size_t(c)].empty()) cv::dilate(m, m, widen[std::size_t(c)]);
        cv::resize(m, wide, full, 0, 0, cv::INTER_NEAREST);
        narrow[std::size_t(c)].push_back(std::move(near));
        exclude[std::size_t(c)].push_back(std::move(wide));
      }
    }
    backgrounds_.resize(cams.size());
    for (const int c : clip_cams) {
      std::vector<cv::Mat> images = clip_frames(*dataset_, c, at), use, ex, near;
      for (std::size_t k = 0; k < images.size(); ++k)
        if (!images[k].empty() && images[k].size() == exclude[std::size_t(c)][k].size()) {
          use.push_back(std::move(images[k]));
          ex.push_back(exclude[std::size_t(c)][k]);
          near.push_back(narrow[std::size_t(c)][k]);
        }
      if (use.size() < 3) {
        log_.warn(
            fmt::format("camera {}: {} sample frames tracked, too few to refine its background; the clip's "
                        "median stays",
                        cams[std::size_t(c)].name, use.size()));
        continue;
      }
      cv::Mat unknown;
      const int min_samples = std::max(1, int(std::ceil(so.refine_min_share * double(use.size()))));
      const int fallback_min = std::max(1, int(std::ceil(so.refine_fallback_share * double(use.size()))));
      backgrounds_[std::size_t(c)] =
          carve::refined_background(use, ex, min_samples, &unknown, so.refine_agree,
                                    widen[std::size_t(c)].empty() ? nullptr : &near, fallback_min);
      const double filled = double(cv::countNonZero(unknown)) / double(unknown.total());
      if (pass + 1 == so.refine) refine_filled_.emplace_back(cams[std::size_t(c)].name, filled);
      log_.info(
          fmt::format("camera {}: background from {} frames without the person; {:.1f}% of its pixels "
                      "free in fewer than {}, filled from around them",
                      cams[std::size_t(c)].name, use.size(), 100.0 * filled, min_samples));
    }
  }
  refine_seconds_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  log_.info(fmt::format("segmentation: {} refining pass{} in {:.1f} s", so.refine, so.refine > 1 ? "es" : "",
                        refine_seconds_));
  return true;
}

bool Session::calibrate(const std::atomic<bool>& stop) {
  const auto t0 = std::chrono::steady_clock::now();
  RunConfig rc = rc_;
  rc.frames = std::min(rc_.calibration_frames, rc_.frames > 0 ? rc_.frames : dataset_->frames);
  likelihood::ShapeFitReport report;
  const BodyModel original = *body_;
  for (int round = 0; round < rc_.calibration_rounds; ++round) {
    log_.info(fmt::format("calibration: round {} of {}, tracking frames 0-{}", round + 1, rc_.calibration_rounds,
                          rc.frames - 1));
    auto filter = make_filter(*body_, *shbm_);
    Pipeline p(rc, *dataset_, *body_, *shbm_, *filter, log_);
    p.set_clip_backgrounds(clip_backgrounds_now());
    auto sink = std::make_unique<CollectSink>(rc_.calibrate_on_silhouettes);
    CollectSink& got = *sink;
    p.add_sink(std::move(sink));
    // [output] diagnostics_every shows the calibration's frames too (a frame that carves to
    // nothing fails here first), in the run's own diagnostics/.
    if (rc_.diagnostics_every > 0) p.add_sink(make_diagnostics_sink());
    const PipelineResult r = p.run(out_, stop);
    if (r.interrupted || got.poses.empty()) return false;
    likelihood::ShapeFitReport rr;
    std::unique_ptr<BodyModel> fitted;
    if (rc_.calibrate_on_silhouettes) {
      SilhouetteScorer scorer(*body_, dataset_->camera_models(), got.poses, got.masks, CollectSink::kCalibrationWidth,
                              rc_.shape_fit.margin);
      fitted = std::make_unique<BodyModel>(likelihood::fit_shapes(*body_, scorer, rc_.shape_fit, &rr, &original));
    } else {
      std::vector<const VoxelGrid*> grids;
      for (const auto& g : got.grids) grids.push_back(&g);
      fitted =
          std::make_unique<BodyModel>(likelihood::fit_shapes(*body_, got.poses, grids, rc_.shape_fit, &rr, &original));
    }
    if (round == 0) {
      report = rr;
    } else {
      for (std::size_t i = 0; i < report.parts.size(); ++i) report.parts[i].after = rr.parts[i].after;
      report.iou_after = rr.iou_after;
      report.evaluations += rr.evaluations;
      report.frames_used = rr.frames_used;
    }
    log_.info(fmt::format("calibration: round {}: {} IoU {:.4f} -> {:.4f} ({} bodies scored)", round + 1,
                          rc_.calibrate_on_silhouettes ? "silhouette" : "voxel", rr.iou_before, rr.iou_after,
                          rr.evaluations));
    // The new body first, then what refers to it; the old ones go last.
    auto shbm = std::make_unique<Shbm>(rc_.shbm_file ? Shbm::load(*rc_.shbm_file, *fitted) : fitted->shbm());
    auto main_filter = make_filter(*fitted, *shbm);
    filter_ = std::move(main_filter);
    shbm_ = std::move(shbm);
    body_ = std::move(fitted);
  }
  calibration_ = report;
  calibration_frames_ = rc.frames;
  calibration_seconds_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  log_.info(fmt::format("calibration: {} frames, {} rounds in {:.1f} s", rc.frames, rc_.calibration_rounds,
                        calibration_seconds_));
  return true;
}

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
  // The calibration and the run are one run to the output folder: a failure in either leaves
  // no half-written folder (the calibrated body is written with the run's outputs).
  const bool created = !std::filesystem::exists(out_);
  try {
    return run_calibrated(stop, created);
  } catch (...) {
    if (created) discard_failed_output(out_);
    throw;
  }
}

PipelineResult Session::run_calibrated(const std::atomic<bool>& stop, bool created) {
  auto interrupted = [&](const char* during) {
    log_.warn(fmt::format("interrupted {}: no frame tracked, nothing written", during));
    if (created) discard_failed_output(out_);
    PipelineResult r;
    r.out = out_;
    r.interrupted = true;
    return r;
  };
  const bool calibrate_here = rc_.calibrate && !calibration_;
  if (calibrate_here && !calibrate(stop)) return interrupted("during the subject calibration");
  if (!refined_) {
    // With the calibrated body, whose silhouettes cover the person better than the default's.
    if (!refine_backgrounds(stop)) return interrupted("while refining the clip backgrounds");
    // That body was fitted to the clip-median masks: fitted again to the refined ones.
    const bool refined =
        std::any_of(backgrounds_.begin(), backgrounds_.end(), [](const cv::Mat& b) { return !b.empty(); });
    if (calibrate_here && refined) {
      const double first = calibration_seconds_;
      log_.info("calibration: again, on the masks of the refined backgrounds");
      if (!calibrate(stop)) return interrupted("during the subject calibration");
      calibration_seconds_ += first;
    }
  }
  PipelineResult r = run_pipeline(rc_, *dataset_, *body_, *shbm_, *filter_, out_, log_, stop, clip_backgrounds_now());
  for (std::size_t c = 0; c < backgrounds_.size(); ++c) {
    if (backgrounds_[c].empty()) continue;
    std::filesystem::create_directories(out_ / "segmentation");
    write_png(out_ / "segmentation" / (dataset_->cameras[c].camera.name + "_background.png"), backgrounds_[c]);
  }
  if (calibration_) {
    std::filesystem::create_directories(out_ / "calibration");
    body_->save(out_ / "calibration" / "body.toml");
    log_.info(fmt::format("calibration: body written to {}", (out_ / "calibration" / "body.toml").string()));
  }
  const auto file = r.out / "metrics.json";
  if (!refine_filled_.empty() && std::filesystem::exists(file)) {
    RunMetrics m = RunMetrics::read(file);
    m.clip_backgrounds = RunMetrics::ClipBackgrounds{rc_.segmentation.refine, refine_seconds_, refine_filled_};
    m.write(file);
  }
  if (calibration_ && std::filesystem::exists(file)) {
    RunMetrics m = RunMetrics::read(file);
    RunMetrics::Calibration c;
    c.data = rc_.calibrate_on_silhouettes ? "silhouettes" : "voxels";
    c.frames = calibration_frames_;
    c.rounds = rc_.calibration_rounds;
    c.frames_used = calibration_->frames_used;
    c.seconds = calibration_seconds_;
    c.iou_before = calibration_->iou_before;  // before the first round's fit
    c.iou_after = calibration_->iou_after;    // after the last
    c.body = "calibration/body.toml";
    m.calibration = c;
    m.write(file);
  }
  return r;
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
    if (m.limb_search_moves > 0)
      s += fmt::format("limbs     the limb search moved a limb on {} of {} filter steps (-v logs each)\n",
                       m.limb_search_moves, m.filter_steps);
    if (m.smoothed && m.smoothed->mean_joint_error_mm)
      s += fmt::format("smoothed  with a lag of {} frames (poses_smoothed.csv): {:.1f} mm, {:.2f} deg\n",
                       m.smoothed->lag, *m.smoothed->mean_joint_error_mm, m.smoothed->mean_angle_error_deg.value_or(0));
    if (m.calibration)
      s += fmt::format("body      calibrated on {} of {} frames ({}) in {:.1f} s, IoU {:.3f} -> {:.3f}: {}\n",
                       m.calibration->frames_used, m.calibration->frames, m.calibration->data, m.calibration->seconds,
                       m.calibration->iou_before, m.calibration->iou_after, (r.out / m.calibration->body).string());
    if (m.mean_silhouette_iou) {
      s += fmt::format("silhouette IoU with the masks {:.3f}", *m.mean_silhouette_iou);
      if (m.mean_hull_iou) s += fmt::format(" (the carved hull's {:.3f})", *m.mean_hull_iou);
      s += "\n";
    }
  }
  return s;
}

}  // namespace mocap::pipeline

#include "mocap/pipeline/pipeline.h"

#include "mocap/carve/carver.h"
#include "mocap/carve/components.h"
#include "mocap/carve/mesh.h"
#include "mocap/error.h"
#include "mocap/likelihood/initial_pose.h"
#include "mocap/pipeline/progress.h"

#include <fmt/format.h>

#include <chrono>
#include <cmath>

namespace mocap::pipeline {

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// Where a person stands in a carved grid: the centre of its largest blob, on the ground.
Eigen::Vector2d person_centre(const VoxelGrid& grid) {
  const VoxelGrid blob = carve::largest_component(grid);
  if (blob.count() == 0)
    throw Error(
        "automatic initialisation: the first frame carves to nothing (no person?). To see why, run again with "
        "--set output.diagnostics_every=1 --frames 1: diagnostics/ then holds each camera's mask and the carved hull. "
        "Check that the person is inside the dataset's volume and that every camera's mask shows them; on footage "
        "without empty background plates try [segmentation] learning_rate = 0, and on grey images "
        "suppress_shadows = false");
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (int y = 0; y < blob.ny(); ++y)
    for (int x = 0; x < blob.nx(); ++x)
      for (int z = 0; z < blob.nz(); ++z)
        if (blob.get(x, y, z)) sum += blob.centre(x, y, z);
  const Eigen::Vector3d c = sum / double(blob.count());
  return {c.x(), c.y()};
}

}  // namespace

Tracking::Tracking(const RunConfig& rc, const Dataset& ds, const BodyModel& body, const Shbm& shbm,
                   FilterHandle& filter)
    : rc_(rc),
      ds_(ds),
      body_(body),
      shbm_(shbm),
      filter_(filter),
      lik_(body, shbm, rc.likelihood),
      evaluator_(rc.threads),
      coarse_(rc.likelihood.coarse_to_fine ? std::make_unique<Coarse>(body, shbm, rc) : nullptr) {}

Tracking::Coarse::Coarse(const BodyModel& body, const Shbm& shbm, const RunConfig& rc)
    : lik(body, shbm, rc.likelihood), evaluator(rc.threads) {}

std::int64_t Tracking::evaluations() const {
  return evaluator_.evaluations() + (coarse_ ? coarse_->evaluator.evaluations() : 0);
}

double Tracking::likelihood_seconds() const {
  return evaluator_.seconds() + (coarse_ ? coarse_->evaluator.seconds() : 0.0);
}

std::optional<Estimate> Tracking::step(int f, const VoxelGrid& grid, const VoxelGrid* centre_grid,
                                       const std::atomic<bool>* stop) {
  const auto t0 = Clock::now();
  lik_.set_grid(&grid);
  evaluator_.set_likelihood(&lik_);
  if (f == 0) {
    Eigen::VectorXd q0;
    if (ds_.initial_pose) q0 = read_poses_csv(*ds_.initial_pose, body_, 1)[0];
    else if (ds_.angles) q0 = read_poses_csv(*ds_.angles, body_, ds_.frames)[0];
    else q0 = likelihood::initial_pose(body_, shbm_, grid, person_centre(centre_grid ? *centre_grid : grid));
    filter_.reset(q0);
  }
  // Several steps on one frame (a fit): each its own random streams, frame f * iterations + k.
  Estimate e;
  const std::int64_t evals0 = evaluations();
  const double lik0 = likelihood_seconds();
  const auto ts = Clock::now();
  ParticleEvaluator* coarse = nullptr;
  if (coarse_) {  // made once a frame, part of the tracker's time
    grid.coarsen_into(coarse_->grid);
    coarse_->lik.set_grid(&coarse_->grid);
    coarse_->evaluator.set_likelihood(&coarse_->lik);
    coarse = &coarse_->evaluator;
  }
  int done = 0;
  evaluator_.run([&] {
    for (; done < rc_.iterations && !(stop && *stop); ++done) {
      e = filter_.step({f * rc_.iterations + done, &evaluator_, coarse});
      limb_moves_ += e.limbs_moved;
    }
  });
  step_seconds_ += since(ts);
  steps_ += done;
  step_evals_ += evaluations() - evals0;
  step_likelihood_ += likelihood_seconds() - lik0;
  seconds_ += since(t0);
  if (done < rc_.iterations) return std::nullopt;
  return e;
}

void Tracking::correct(const Eigen::VectorXd& pose) { filter_.correct(pose); }

void Tracking::report(RunSummary& s) const {
  s.track = seconds_;
  s.evaluations = evaluations();
  s.steps = steps_;
  s.step_evaluations = step_evals_;
  s.limb_search_moves = limb_moves_;
  s.step_seconds = step_seconds_;
  s.step_likelihood_seconds = step_likelihood_;
}

Pipeline::Pipeline(const RunConfig& rc, const Dataset& ds, const BodyModel& body, const Shbm& shbm,
                   FilterHandle& filter, Logger& log)
    : rc_(rc),
      ds_(ds),
      body_(body),
      shbm_(shbm),
      filter_(filter),
      log_(log),
      source_(std::make_unique<DatasetFrames>(ds)) {}

void Pipeline::set_source(std::unique_ptr<FrameSource> source) {
  if (!source || source->cameras() != int(ds_.cameras.size()))
    throw Error(fmt::format("pipeline: the frame source must give the dataset's {} cameras", ds_.cameras.size()));
  source_ = std::move(source);
}

void Pipeline::add_sink(std::unique_ptr<Sink> sink) { sinks_.push_back(std::move(sink)); }

void Pipeline::add_standard_sinks() {
  add_sink(make_trajectory_sink());
  add_sink(make_overlay_sink());
  add_sink(make_diagnostics_sink());
  add_sink(make_metrics_sink());
}

PipelineResult Pipeline::run(const std::filesystem::path& out, const std::atomic<bool>& stop) {
  const bool created = !std::filesystem::exists(out);
  std::error_code ec;
  std::filesystem::create_directories(out, ec);
  if (ec) throw Error(fmt::format("{}: cannot create the output folder: {}", out.string(), ec.message()));
  try {
    return run_in(out, stop);
  } catch (...) {
    // What this run made goes (a folder that existed keeps its other files; each output file is
    // replaced whole or not at all), but the diagnostics that show what went wrong stay.
    if (created) discard_failed_output(out);
    throw;
  }
}

void discard_failed_output(const std::filesystem::path& out) {
  std::error_code ec;
  if (std::filesystem::exists(out / "diagnostics")) {
    for (const auto& e : std::filesystem::directory_iterator(out, ec))
      if (e.path().filename() != "diagnostics") std::filesystem::remove_all(e.path(), ec);
  } else {
    std::filesystem::remove_all(out, ec);
  }
}

PipelineResult Pipeline::run_in(const std::filesystem::path& out, const std::atomic<bool>& stop) {
  PipelineResult result;
  result.out = out;
  const int frames = rc_.frames > 0 ? std::min(rc_.frames, source_->frames()) : source_->frames();

  const std::vector<Camera> cams = ds_.camera_models();
  std::vector<carve::Mesh> meshes;
  for (const auto& o : ds_.occluders) meshes.push_back(carve::read_obj(o.mesh, o.unit_scale));
  const VoxelGrid volume = VoxelGrid::covering(ds_.volume_min, ds_.volume_max, ds_.voxel_size);
  carve::CarveOptions co = rc_.carve;
  co.threads = rc_.threads;
  carve::SilhouetteCarver carver(cams, volume, meshes, co);
  for (const auto& n : carver.notes()) log_.warn(n);
  // Carving that lets cameras disagree (tolerance > 0, for masks with holes) also keeps clutter
  // that all but one camera's masks share. The automatic initialisation places the body on the
  // largest blob's centre, and a block of clutter larger than the person would take it there, so
  // it can find the centre on frame 0 carved strictly ([carve] init_tolerance, 0: where every
  // camera agrees; off by default) when that could hold the body; its search around the centre
  // scores the frame's own hull, whose limbs the strict one may have lost.
  std::unique_ptr<carve::SilhouetteCarver> strict;
  if (co.init_tolerance >= 0 && co.init_tolerance < co.tolerance && !ds_.initial_pose && !ds_.angles) {
    carve::CarveOptions so = co;
    so.tolerance = co.init_tolerance;
    strict = std::make_unique<carve::SilhouetteCarver>(cams, volume, meshes, so);
  }
  Segmentation segmentation(ds_, rc_.segmentation, log_, &backgrounds_);
  Tracking tracking(rc_, ds_, body_, shbm_, filter_);
  std::unique_ptr<PoseRefiner> refiner;
  RunSummary::Refine refine_sum;
  if (rc_.refine.enabled) refiner = std::make_unique<PoseRefiner>(body_, cams, rc_.refine, rc_.threads);
  const RunContext ctx{ds_, body_, cams, rc_, out, frames};
  for (auto& s : sinks_) s->begin(ctx);

  RunSummary sum;
  sum.filter = filter_.name();
  double t_carve = 0, t_sinks = 0;
  FrameInput in;
  VoxelGrid grid;
  Progress progress("frames", frames, "frames");
  const auto t_start = Clock::now();
  for (int f = 0; f < frames && !stop; ++f) {
    source_->read(f, in, log_);
    segmentation.apply(in);
    const auto tc = Clock::now();
    const carve::CarveReport rep = carver.carve(in.masks, grid);
    t_carve += since(tc);
    auto ts = Clock::now();
    for (auto& s : sinks_) s->carved(in, grid);
    t_sinks += since(ts);
    VoxelGrid strict_grid;
    const VoxelGrid* centre_grid = nullptr;
    if (f == 0 && strict) {
      const auto t0 = Clock::now();
      strict->carve(in.masks, strict_grid);
      t_carve += since(t0);
      // Used when its largest blob could hold the body: half the body's volume at least.
      double body_volume = 0;
      for (const auto& l : body_.links())
        if (l.shape) body_volume += l.shape->volume();
      const std::int64_t strict_n = carve::largest_component(strict_grid).count();
      const double strict_volume = double(strict_n) * std::pow(ds_.voxel_size, 3);
      if (strict_volume >= 0.5 * body_volume) {
        centre_grid = &strict_grid;
        log_.info(
            fmt::format("frame 0: the automatic initialisation centres the body on the hull carved with tolerance {} "
                        "(its largest blob {:.3f} m3, the body {:.3f} m3)",
                        co.init_tolerance, strict_volume, body_volume));
      } else {
        log_.info(fmt::format(
            "frame 0: the hull carved with tolerance {} keeps {:.3f} m3 in its largest blob, under "
            "half the body's {:.3f} m3: the initialisation centres the body on the hull carved with tolerance {}",
            co.init_tolerance, strict_volume, body_volume, co.tolerance));
      }
    }
    std::optional<Estimate> stepped = tracking.step(f, grid, centre_grid, &stop);
    if (!stepped) break;  // stopped during the frame's filter steps: the frame is not written
    Estimate& e = *stepped;
    if (e.degenerate || !e.note.empty()) log_.warn(fmt::format("frame {}: {}", f, e.note));
    if (refiner) {
      // The estimate fitted to this frame's masks; with feedback, the filter goes on from it.
      const auto tr = Clock::now();
      const PoseRefiner::Result r = refiner->refine(e.pose, in.masks);
      e.pose = r.pose;
      if (rc_.refine.feedback) tracking.correct(e.pose);
      ++refine_sum.frames;
      refine_sum.iou_before += r.iou_before;
      refine_sum.iou_after += r.iou_after;
      refine_sum.scored += r.scored;
      refine_sum.moves += r.moves;
      refine_sum.seconds += since(tr);
    }
    const JointPositions joints = body_.joint_positions(e.pose);
    ts = Clock::now();
    const FrameRecord rec{f, in, grid, e, joints};
    for (auto& s : sinks_) s->frame(rec);
    t_sinks += since(ts);
    result.frames_done = f + 1;
    progress.update(f + 1, rep.warnings.empty() ? "" : "(cameras missing)");
  }
  sum.total = since(t_start);
  progress.finish();
  result.interrupted = stop && result.frames_done < frames;
  sum.frames = result.frames_done;
  sum.interrupted = result.interrupted;
  sum.decode = source_->decode_seconds();
  sum.segment = segmentation.seconds();
  sum.carve = t_carve;
  sum.sinks = t_sinks;
  tracking.report(sum);
  if (refiner) {
    sum.refine = refine_sum;
    sum.track += refine_sum.seconds;
  }
  for (auto& s : sinks_) s->finish(sum);
  result.summary = sum;
  return result;
}

PipelineResult run_pipeline(const RunConfig& rc, const Dataset& ds, const BodyModel& body, const Shbm& shbm,
                            FilterHandle& filter, const std::filesystem::path& out, Logger& log,
                            const std::atomic<bool>& stop, std::vector<cv::Mat> clip_backgrounds) {
  Pipeline p(rc, ds, body, shbm, filter, log);
  p.set_clip_backgrounds(std::move(clip_backgrounds));
  p.add_standard_sinks();
  return p.run(out, stop);
}

}  // namespace mocap::pipeline

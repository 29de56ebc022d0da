#include "common/pipeline.h"

#include "common/gltf_writer.h"
#include "common/outputs.h"
#include "common/render.h"
#include "common/run_metrics.h"
#include "mocap/trc.h"
#include "mocap/bvh.h"

#include "mocap/atomic_file.h"
#include "mocap/carve/carver.h"
#include "mocap/carve/components.h"
#include "mocap/carve/mesh.h"
#include "mocap/carve/segmentation.h"
#include "mocap/error.h"
#include "mocap/evaluator.h"
#include "mocap/likelihood/overlap_likelihood.h"

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>

namespace mocap::tools {

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// Automatic initialisation (docs/run-config.md): a standing pose over the largest carved blob,
// turned to the heading (of 24) that scores best, a grid search of each shoulder and hip over
// its first two DoFs, then a pattern search over every DoF: each in turn tries 15 values
// around its current one (half its range either way, translations +-0.3 m), keeping the best,
// the steps narrowed each sweep. Scored by the bidirectional likelihood, which also asks
// that the foreground be explained (eq. 8 alone cannot tell a raised arm from a hanging one).
Eigen::VectorXd automatic_pose(const BodyModel& body, const Shbm& shbm, const VoxelGrid& grid) {
  const VoxelGrid blob = carve::largest_component(grid);
  if (blob.count() == 0) throw Error("automatic initialisation: the first frame carves to nothing (no person?)");
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (int y = 0; y < blob.ny(); ++y)
    for (int x = 0; x < blob.nx(); ++x)
      for (int z = 0; z < blob.nz(); ++z)
        if (blob.get(x, y, z)) sum += blob.centre(x, y, z);
  const Eigen::Vector3d c = sum / double(blob.count());
  likelihood::LikelihoodOptions lo;
  lo.mode = likelihood::LikelihoodOptions::Mode::Bidirectional;
  likelihood::OverlapLikelihood lik(body, shbm, lo);
  lik.set_grid(&grid);
  auto scratch = lik.make_scratch();
  auto score = [&](const Eigen::VectorXd& q) { return lik.log_weight(q.data(), -1, *scratch); };
  Eigen::VectorXd best = body.standing_pose(c.x(), c.y());
  double best_w = score(best);
  const int yaw = body.dof_index("root_yaw");
  for (int k = 0; k < 24 && yaw >= 0; ++k) {
    Eigen::VectorXd q = body.standing_pose(c.x(), c.y());
    q[yaw] = -std::numbers::pi + 2 * std::numbers::pi * k / 24;
    q = body.clamp(q);
    const double w = score(q);
    if (w > best_w) {
      best_w = w;
      best = q;
    }
  }
  // Limbs: the first two DoFs of every link that has two or more (shoulders, hips) searched
  // together on a grid, since one alone seldom moves a limb from hanging to where it is.
  for (int l = 1; l < body.link_count(); ++l) {
    const auto& dofs = body.links()[std::size_t(l)].dofs;
    if (dofs.size() < 2) continue;
    const Dof &a = body.dofs()[std::size_t(dofs[0])], &b = body.dofs()[std::size_t(dofs[1])];
    const Eigen::VectorXd start = best;
    for (int i = 0; i <= 12; ++i)
      for (int j = 0; j <= 12; ++j) {
        Eigen::VectorXd q = start;
        q[dofs[0]] = a.min + (a.max - a.min) * i / 12.0;
        q[dofs[1]] = b.min + (b.max - b.min) * j / 12.0;
        const double w = score(q);
        if (w > best_w) {
          best_w = w;
          best = q;
        }
      }
  }
  for (int sweep = 0; sweep < 4; ++sweep) {
    const double narrow = std::pow(0.35, sweep);
    for (int d = 0; d < body.dof_count(); ++d) {
      const Dof& dof = body.dofs()[std::size_t(d)];
      const double half = (dof.rotational() ? 0.5 * (dof.max - dof.min) : 0.3) * narrow;
      const double centre = best[d];
      for (int k = -7; k <= 7; ++k) {
        Eigen::VectorXd q = best;
        q[d] = std::clamp(centre + half * k / 7.0, dof.min, dof.max);
        const double w = score(q);
        if (w > best_w) {
          best_w = w;
          best = q;
        }
      }
    }
  }
  return best;
}

double wrapped_deg(double a) { return std::abs(std::remainder(a, 2 * std::numbers::pi)) * 180 / std::numbers::pi; }

}  // namespace

namespace {
PipelineResult run_pipeline_in(const RunConfig& rc, const Dataset& ds, const BodyModel& body, const Shbm& shbm,
                               FilterHandle& filter, const std::filesystem::path& out, Logger& log,
                               const std::atomic<bool>& stop);
}  // namespace

PipelineResult run_pipeline(const RunConfig& rc, const Dataset& ds, const BodyModel& body, const Shbm& shbm,
                            FilterHandle& filter, const std::filesystem::path& out, Logger& log,
                            const std::atomic<bool>& stop) {
  // A run that fails leaves no half-written folder: what it made is removed (a folder that
  // existed before keeps its other files; each output file is replaced whole or not at all).
  const bool created = !std::filesystem::exists(out);
  std::error_code ec;
  std::filesystem::create_directories(out, ec);
  if (ec) throw Error(fmt::format("{}: cannot create the output folder: {}", out.string(), ec.message()));
  try {
    return run_pipeline_in(rc, ds, body, shbm, filter, out, log, stop);
  } catch (...) {
    if (created) std::filesystem::remove_all(out, ec);
    throw;
  }
}

namespace {
PipelineResult run_pipeline_in(const RunConfig& rc, const Dataset& ds, const BodyModel& body, const Shbm& shbm,
                               FilterHandle& filter, const std::filesystem::path& out, Logger& log,
                               const std::atomic<bool>& stop) {
  PipelineResult result;
  result.out = out;
  const int frames = rc.frames > 0 ? std::min(rc.frames, ds.frames) : ds.frames;

  std::vector<Camera> cams;
  for (const auto& c : ds.cameras) cams.push_back(c.camera);
  std::vector<carve::Mesh> meshes;
  for (const auto& o : ds.occluders) meshes.push_back(carve::read_obj(o.mesh, o.unit_scale));
  const VoxelGrid volume = VoxelGrid::covering(ds.volume_min, ds.volume_max, ds.voxel_size);
  carve::CarveOptions co = rc.carve;
  co.threads = rc.threads;
  carve::SilhouetteCarver carver(cams, volume, meshes, co);
  for (const auto& n : carver.notes()) log.warn(n);
  std::vector<carve::Segmenter> segmenters;
  for (const auto& c : ds.cameras) {
    segmenters.emplace_back(rc.segmentation);
    if (!c.masks) {
      std::vector<cv::Mat> bg;
      for (const auto& b : c.background) bg.push_back(carve::read_image(b, c.camera.width, c.camera.height));
      segmenters.back().train(bg);
    }
  }
  likelihood::OverlapLikelihood lik(body, shbm, rc.likelihood);
  RenderOptions silhouette_options;
  silhouette_options.room = false;
  silhouette_options.noise_sigma = 0;
  silhouette_options.threads = rc.threads;
  const SubjectRenderer silhouettes(cams, silhouette_options);  // the model's silhouettes, for overlays and IoU
  std::vector<double> iou_sum(cams.size(), 0.0);
  std::vector<int> iou_n(cams.size(), 0);
  ParticleEvaluator evaluator(rc.threads);

  std::optional<std::vector<JointPositions>> truth_joints;
  if (ds.joints) truth_joints = read_joints_csv(*ds.joints, ds.frames);
  std::optional<std::vector<Eigen::VectorXd>> truth_angles;
  if (ds.angles) truth_angles = read_poses_csv(*ds.angles, body, ds.frames);

  double t_decode = 0, t_segment = 0, t_carve = 0, t_track = 0, t_write = 0;
  double t_steps = 0, t_step_likelihood = 0;  // the filter steps alone, and the likelihood within them
  std::int64_t steps = 0, step_evals = 0;
  std::vector<Eigen::VectorXd> poses;
  std::vector<JointPositions> joints;
  std::vector<double> joint_err, angle_err;
  std::vector<double> per_joint(15, 0.0);
  VoxelGrid grid;
  const auto t_start = Clock::now();
  for (int f = 0; f < frames && !stop; ++f) {
    auto t0 = Clock::now();
    std::vector<cv::Mat> masks(ds.cameras.size());
    for (std::size_t c = 0; c < ds.cameras.size(); ++c) {
      const auto& dc = ds.cameras[c];
      const auto path = dc.masks ? ds.mask_path(int(c), f) : ds.image_path(int(c), f);
      if (!std::filesystem::exists(path)) {
        log.warn(fmt::format("frame {}: {} is missing; camera {} sits this frame out", f, path.string(), dc.camera.name));
        continue;
      }
      try {
        const auto td = Clock::now();
        if (dc.masks) {
          masks[c] = carve::read_mask(path, dc.camera.width, dc.camera.height);
          t_decode += since(td);
        } else {
          const cv::Mat image = carve::read_image(path, dc.camera.width, dc.camera.height);
          t_decode += since(td);
          masks[c] = segmenters[c].apply(image);
        }
      } catch (const Error& e) {
        log.warn(fmt::format("frame {}: {}; camera {} sits this frame out", f, e.what(), dc.camera.name));
      }
    }
    auto t1 = Clock::now();
    t_segment += std::chrono::duration<double>(t1 - t0).count();  // decoding included here, taken out below
    const carve::CarveReport rep = carver.carve(masks, grid);
    auto t2 = Clock::now();
    t_carve += std::chrono::duration<double>(t2 - t1).count();
    lik.set_grid(&grid);
    evaluator.set_likelihood(&lik);
    if (f == 0) {
      Eigen::VectorXd q0;
      if (ds.initial_pose) q0 = read_poses_csv(*ds.initial_pose, body, 1)[0];
      else if (truth_angles) q0 = (*truth_angles)[0];
      else q0 = automatic_pose(body, shbm, grid);
      filter.reset(q0);
    }
    // Several steps on one frame (a fit): each its own random streams, frame f * iterations + k.
    Estimate e;
    const std::int64_t evals0 = evaluator.evaluations();
    const double lik0 = evaluator.seconds();
    const auto ts = Clock::now();
    for (int k = 0; k < rc.iterations; ++k) e = filter.step({f * rc.iterations + k, &evaluator});
    t_steps += since(ts);
    steps += rc.iterations;
    step_evals += evaluator.evaluations() - evals0;
    t_step_likelihood += evaluator.seconds() - lik0;
    t_track += since(t2);
    if (e.degenerate || !e.note.empty()) log.warn(fmt::format("frame {}: {}", f, e.note));
    poses.push_back(e.pose);
    joints.push_back(body.joint_positions(e.pose));
    if (truth_joints) {
      double m = 0;
      for (std::size_t j = 0; j < 15; ++j) {
        const double d = (joints.back()[j] - (*truth_joints)[std::size_t(f)][j]).norm() * 1000;
        m += d / 15;
        per_joint[j] += d;
      }
      joint_err.push_back(m);
    }
    if (truth_angles) {
      double m = 0;
      int n = 0;
      for (int d = 0; d < body.dof_count(); ++d) {
        const Dof& dof = body.dofs()[std::size_t(d)];
        if (!dof.rotational() || dof.link == 0) continue;  // joint angles, not the root
        m += wrapped_deg(e.pose[d] - (*truth_angles)[std::size_t(f)][d]);
        ++n;
      }
      angle_err.push_back(m / std::max(n, 1));
    }
    if (rc.overlay_every > 0 && f % rc.overlay_every == 0) {
      std::filesystem::create_directories(out / "overlays");
      const RenderedFrame sil = silhouettes.render(body, e.pose, 0, f);
      for (std::size_t c = 0; c < ds.cameras.size(); ++c) {
        const auto& dc = ds.cameras[c];
        cv::Mat picture;
        if (dc.images && std::filesystem::exists(ds.image_path(int(c), f)))
          picture = carve::read_image(ds.image_path(int(c), f), dc.camera.width, dc.camera.height);
        else if (!masks[c].empty())
          picture = masks[c] / 2;  // the mask, dimmed
        if (picture.empty()) continue;
        // The model's silhouette outlined (green), and its overlap with the mask when there is one.
        cv::Mat colour;
        cv::cvtColor(picture, colour, cv::COLOR_GRAY2BGR);
        const cv::Mat& model = sil.masks[c];
        std::vector<std::vector<cv::Point>> outline;
        cv::findContours(model.clone(), outline, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
        cv::drawContours(colour, outline, -1, {40, 220, 40}, 1, cv::LINE_AA);
        if (!masks[c].empty()) {
          const double both = cv::countNonZero(model & masks[c]), either = cv::countNonZero(model | masks[c]);
          if (either > 0) {
            iou_sum[c] += both / either;
            ++iou_n[c];
          }
        }
        write_overlay(out / "overlays" / fmt::format("{:05d}_{}.png", f, dc.camera.name), colour, dc.camera, body, e.pose);
      }
    }
    result.frames_done = f + 1;
    if ((f + 1) % 10 == 0 || f + 1 == frames)
      std::fprintf(stderr, "\rmocap-run: frame %d/%d, %.1f frames/s%s", f + 1, frames, (f + 1) / since(t_start),
                   rep.warnings.empty() ? "" : " (cameras missing)");
  }
  std::fprintf(stderr, "\n");
  result.interrupted = stop && result.frames_done < frames;
  const auto tw = Clock::now();
  write_poses_csv(out / "poses.csv", body, poses);
  write_joints_csv(out / "joints.csv", joints);
  write_body_bvh(out / "motion.bvh", body, poses, ds.fps, rc.bvh_names);
  write_joints_trc(out / "joints.trc", joints, ds.fps);
  if (!poses.empty()) write_body_gltf(out / "motion.glb", body, poses, ds.fps);
  write_angles_plot(out / "angles.png", body, poses, truth_angles ? &*truth_angles : nullptr, ds.fps);
  auto mean_sd = [](const std::vector<double>& v) {
    double m = 0, s = 0;
    for (double x : v) m += x / double(v.size());
    for (double x : v) s += (x - m) * (x - m) / double(v.size());
    return std::pair{m, std::sqrt(s)};
  };
  const int n = result.frames_done;
  t_segment -= t_decode;
  const double processing = t_segment + t_carve + t_track;  // the whole run but image decoding and writing
  RunMetrics metrics;
  metrics.filter = filter.name();
  metrics.frames = n;
  metrics.interrupted = result.interrupted;
  metrics.fps = n / std::max(t_track, 1e-9);
  metrics.fps_whole_run = n / std::max(processing, 1e-9);
  metrics.evaluations_per_frame = n ? evaluator.evaluations() / n : 0;
  if (!joint_err.empty()) {
    const auto [m, s] = mean_sd(joint_err);
    metrics.mean_joint_error_mm = m;
    metrics.std_joint_error_mm = s;
    for (std::size_t j = 0; j < kJointNames.size(); ++j)
      metrics.per_joint_error_mm.emplace_back(std::string(kJointNames[j]), per_joint[j] / std::max(n, 1));
    metrics.frame_joint_error_mm = joint_err;
  }
  if (!angle_err.empty()) {
    const auto [m, s] = mean_sd(angle_err);
    metrics.mean_angle_error_deg = m;
    metrics.std_angle_error_deg = s;
    metrics.frame_angle_error_deg = angle_err;
  }
  {
    double sum = 0;
    int n_cams = 0;
    for (std::size_t c = 0; c < cams.size(); ++c)
      if (iou_n[c] > 0) {
        metrics.silhouette_iou.emplace_back(cams[c].name, iou_sum[c] / iou_n[c]);
        sum += iou_sum[c] / iou_n[c];
        ++n_cams;
      }
    if (n_cams > 0) metrics.mean_silhouette_iou = sum / n_cams;
  }
  // The filter steps alone (initialisation aside): what a step costs, and how much of it the
  // likelihood (posing and scoring) takes; the rest is the tracker's own work.
  metrics.filter_steps = steps;
  metrics.seconds_per_step = t_steps / double(std::max<std::int64_t>(steps, 1));
  metrics.evaluations_per_step = steps ? step_evals / steps : 0;
  metrics.tracker_evaluations_per_s = double(step_evals) / std::max(t_steps, 1e-9);
  metrics.likelihood_share_of_steps = t_step_likelihood / std::max(t_steps, 1e-9);
  metrics.seconds = {t_decode, t_segment, t_carve, t_track};
  metrics.write(out / "metrics.json");
  t_write = since(tw);
  log.info(fmt::format("{} frames in {}: decode {:.2f} s, segment {:.2f} s, carve {:.2f} s, track {:.2f} s, write {:.2f} s; "
                       "{:.1f} frames/s tracking, {:.1f} frames/s whole run (decoding and writing aside)",
                       n, out.string(), t_decode, t_segment, t_carve, t_track, t_write, n / std::max(t_track, 1e-9),
                       n / std::max(processing, 1e-9)));
  if (!joint_err.empty()) log.info(fmt::format("mean joint error {:.1f} mm", mean_sd(joint_err).first));
  return result;
}

}  // namespace

}  // namespace mocap::tools

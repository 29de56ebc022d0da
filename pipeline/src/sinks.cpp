#include "mocap/pipeline/sinks.h"

#include "mocap/bvh.h"
#include "mocap/carve/reprojection.h"
#include "mocap/error.h"
#include "mocap/pipeline/gltf_writer.h"
#include "mocap/pipeline/outputs.h"
#include "mocap/pipeline/render.h"
#include "mocap/pipeline/run_config.h"
#include "mocap/pipeline/run_metrics.h"
#include "mocap/trc.h"

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <numbers>
#include <optional>

namespace mocap::pipeline {

namespace {

double wrapped_deg(double a) { return std::abs(std::remainder(a, 2 * std::numbers::pi)) * 180 / std::numbers::pi; }

std::pair<double, double> mean_sd(const std::vector<double>& v) {
  double m = 0, s = 0;
  for (double x : v) m += x / double(v.size());
  for (double x : v) s += (x - m) * (x - m) / double(v.size());
  return {m, std::sqrt(s)};
}

// The mean of per-camera values; none when there are none.
std::optional<double> mean_of(const std::vector<std::pair<std::string, double>>& per_camera) {
  if (per_camera.empty()) return std::nullopt;
  double sum = 0;
  for (const auto& [name, v] : per_camera) sum += v;
  return sum / double(per_camera.size());
}

// Camera k's picture at the frame, in colour to draw on: its image (read with the frame or from
// the dataset), else its mask dimmed; empty when it has neither.
cv::Mat colour_picture(const FrameInput& in, const Dataset& ds, std::size_t k) {
  cv::Mat image = !in.images[k].empty() ? in.images[k] : dataset_image(ds, int(k), in.frame);
  if (image.empty() && !in.masks[k].empty()) image = in.masks[k] / 2;
  cv::Mat colour;
  if (image.channels() == 3) colour = image.clone();
  else if (!image.empty()) cv::cvtColor(image, colour, cv::COLOR_GRAY2BGR);
  return colour;
}

// The estimated trajectory in every file format of docs/outputs.md.
class TrajectorySink final : public Sink {
 public:
  void begin(const RunContext& c) override { ctx_.emplace(c); }
  void frame(const FrameRecord& r) override {
    poses_.push_back(r.estimate.pose);
    joints_.push_back(r.joints);
  }
  void finish(RunSummary&) override {
    const RunContext& c = *ctx_;
    const double fps = c.dataset.fps;
    write_poses_csv(c.out / "poses.csv", c.body, poses_);
    write_joints_csv(c.out / "joints.csv", joints_);
    write_body_bvh(c.out / "motion.bvh", c.body, poses_, fps, c.config.bvh_names);
    write_joints_trc(c.out / "joints.trc", joints_, fps);
    if (!poses_.empty()) write_body_gltf(c.out / "motion.glb", c.body, poses_, fps);
    std::optional<std::vector<Eigen::VectorXd>> truth;
    if (c.dataset.angles) truth = read_poses_csv(*c.dataset.angles, c.body, c.dataset.frames);
    write_angles_plot(c.out / "angles.png", c.body, poses_, truth ? &*truth : nullptr, fps);
    std::vector<JointPositions> truth_joints;
    if (truth)
      for (const auto& p : *truth) truth_joints.push_back(c.body.joint_positions(p));
    write_trajectory_plot(c.out / "trajectory.png", joints_, truth ? &truth_joints : nullptr, fps, c.dataset.volume_min,
                          c.dataset.volume_max);
  }

 private:
  std::optional<RunContext> ctx_;
  std::vector<Eigen::VectorXd> poses_;
  std::vector<JointPositions> joints_;
};

// The model's silhouette (rendered with Embree) outlined over each camera's image, with the
// skeleton; its IoU with the mask on the same frames.
class OverlaySink final : public Sink {
 public:
  void begin(const RunContext& c) override {
    ctx_.emplace(c);
    every_ = c.config.overlay_every;
    if (every_ <= 0) return;
    RenderOptions o;
    o.room = false;
    o.noise_sigma = 0;
    o.threads = c.config.threads;
    renderer_ = std::make_unique<SubjectRenderer>(c.cameras, o);
    iou_sum_.assign(c.cameras.size(), 0.0);
    iou_n_.assign(c.cameras.size(), 0);
    hull_sum_.assign(c.cameras.size(), 0.0);
    hull_n_.assign(c.cameras.size(), 0);
  }
  void frame(const FrameRecord& r) override {
    if (every_ <= 0 || r.frame % every_ != 0) return;
    const RunContext& c = *ctx_;
    std::filesystem::create_directories(c.out / "overlays");
    const RenderedFrame sil = renderer_->render(c.body, r.estimate.pose, 0, r.frame);
    double frame_model = 0, frame_hull = 0;
    int frame_n = 0;
    for (std::size_t k = 0; k < c.cameras.size(); ++k) {
      const cv::Mat& mask = r.input.masks[k];
      cv::Mat colour = colour_picture(r.input, c.dataset, k);
      if (colour.empty()) continue;
      const cv::Mat& model = sil.masks[k];
      std::vector<std::vector<cv::Point>> outline;
      cv::findContours(model.clone(), outline, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
      cv::drawContours(colour, outline, -1, {40, 220, 40}, 1, cv::LINE_AA);
      if (!mask.empty()) {
        const auto iou = carve::mask_iou(model, mask);
        const auto hull = carve::mask_iou(carve::hull_silhouette(r.grid, c.cameras[k]), mask);
        if (iou) {
          iou_sum_[k] += *iou;
          ++iou_n_[k];
        }
        if (hull) {
          hull_sum_[k] += *hull;
          ++hull_n_[k];
        }
        if (iou && hull) {
          frame_model += *iou;
          frame_hull += *hull;
          ++frame_n;
        }
      }
      write_overlay(c.out / "overlays" / fmt::format("{:05d}_{}.png", r.frame, c.cameras[k].name), colour, c.cameras[k],
                    c.body, r.estimate.pose, c.config.overlay_scale);
    }
    if (frame_n > 0) frame_iou_.push_back({r.frame, frame_model / frame_n, frame_hull / frame_n});
  }
  void finish(RunSummary& s) override {
    for (std::size_t k = 0; k < iou_n_.size(); ++k)
      if (iou_n_[k] > 0) s.silhouette_iou.emplace_back(ctx_->cameras[k].name, iou_sum_[k] / iou_n_[k]);
    for (std::size_t k = 0; k < hull_n_.size(); ++k)
      if (hull_n_[k] > 0) s.hull_iou.emplace_back(ctx_->cameras[k].name, hull_sum_[k] / hull_n_[k]);
    s.frame_iou = frame_iou_;
  }

 private:
  std::optional<RunContext> ctx_;
  int every_ = 0;
  std::unique_ptr<SubjectRenderer> renderer_;
  std::vector<double> iou_sum_, hull_sum_;
  std::vector<int> iou_n_, hull_n_;
  std::vector<RunMetrics::FrameIou> frame_iou_;
};

// What carving worked from: each camera's mask, and the carved hull (every occupied voxel's
// centre projected) in red over the camera's image, every N frames. Written as the frame is
// carved, so a run that fails on its first frame still leaves them.
class DiagnosticsSink final : public Sink {
 public:
  void begin(const RunContext& c) override { ctx_.emplace(c); }
  void carved(const FrameInput& in, const VoxelGrid& grid) override {
    const RunContext& c = *ctx_;
    const int every = c.config.diagnostics_every;
    if (every <= 0 || in.frame % every != 0) return;
    const auto dir = c.out / "diagnostics";
    std::filesystem::create_directories(dir);
    std::vector<Eigen::Vector3d> hull;
    for (int y = 0; y < grid.ny(); ++y)
      for (int x = 0; x < grid.nx(); ++x)
        for (int z = 0; z < grid.nz(); ++z)
          if (grid.get(x, y, z)) hull.push_back(grid.centre(x, y, z));
    for (std::size_t k = 0; k < c.cameras.size(); ++k) {
      const Camera& cam = c.cameras[k];
      const auto stem = dir / fmt::format("{:05d}_{}", in.frame, cam.name);
      if (!in.masks[k].empty()) write_png(stem.string() + "_mask.png", in.masks[k]);
      cv::Mat colour = colour_picture(in, c.dataset, k);
      if (colour.empty()) colour = cv::Mat(cam.height, cam.width, CV_8UC3, cv::Scalar(0, 0, 0));
      for (const auto& p : hull) {
        const Eigen::Vector2d px = cam.project(p);  // NaN behind the camera
        if (!cam.in_image(px)) continue;
        const int u = int(std::lround(px.x())), v = int(std::lround(px.y()));
        if (u >= 0 && v >= 0 && u < colour.cols && v < colour.rows) colour.at<cv::Vec3b>(v, u) = {40, 40, 230};
      }
      cv::putText(colour, fmt::format("frame {}  {}  {} voxels carved", in.frame, cam.name, hull.size()), {10, 24},
                  cv::FONT_HERSHEY_SIMPLEX, 0.6, {0, 255, 255}, 1, cv::LINE_AA);
      write_png(stem.string() + "_hull.png", colour);
    }
  }
  void frame(const FrameRecord&) override {}
  void finish(RunSummary&) override {}

 private:
  std::optional<RunContext> ctx_;
};

// Errors against the dataset's ground truth, speeds and the IoU: metrics.json (docs/metrics.md).
class MetricsSink final : public Sink {
 public:
  void begin(const RunContext& c) override {
    ctx_.emplace(c);
    if (c.dataset.joints) truth_joints_ = read_joints_csv(*c.dataset.joints, c.dataset.frames);
    if (c.dataset.angles) truth_angles_ = read_poses_csv(*c.dataset.angles, c.body, c.dataset.frames);
    per_joint_.assign(kJointCount, 0.0);
    per_dof_.assign(std::size_t(c.body.dof_count()), 0.0);
  }
  void frame(const FrameRecord& r) override {
    const std::size_t f = std::size_t(r.frame);
    poses_.push_back(r.estimate.pose);
    if (truth_joints_) joint_err_.push_back(joint_error_mm(r.joints, (*truth_joints_)[f], &per_joint_));
    if (truth_angles_) angle_err_.push_back(angle_error_deg(r.estimate.pose, (*truth_angles_)[f], &per_dof_));
  }

  // The mean distance of the 15 joints to the truth, mm (each joint's added to `per_joint`).
  static double joint_error_mm(const JointPositions& joints, const JointPositions& truth,
                               std::vector<double>* per_joint) {
    double m = 0;
    for (std::size_t j = 0; j < kJointCount; ++j) {
      const double d = (joints[j] - truth[j]).norm() * 1000;
      m += d / double(kJointCount);
      if (per_joint) (*per_joint)[j] += d;
    }
    return m;
  }
  // The mean wrapped difference of the joint angles (rotational DoFs below the root) to the
  // truth, deg (each DoF's added to `per_dof`).
  double angle_error_deg(const Eigen::VectorXd& q, const Eigen::VectorXd& truth, std::vector<double>* per_dof) const {
    const BodyModel& body = ctx_->body;
    double m = 0;
    int n = 0;
    for (int d = 0; d < body.dof_count(); ++d) {
      const Dof& dof = body.dofs()[std::size_t(d)];
      if (!dof.rotational() || dof.link == 0) continue;  // joint angles, not the root
      const double e = wrapped_deg(q[d] - truth[d]);
      if (per_dof) (*per_dof)[std::size_t(d)] += e;
      m += e;
      ++n;
    }
    return m / std::max(n, 1);
  }
  void finish(RunSummary& s) override {
    const int n = s.frames;
    RunMetrics m;
    m.filter = s.filter;
    m.frames = n;
    m.interrupted = s.interrupted;
    m.fps = n / std::max(s.track, 1e-9);
    m.fps_whole_run = s.frames_per_second();
    m.evaluations_per_frame = n ? s.evaluations / n : 0;
    if (!joint_err_.empty()) {
      const auto [mu, sd] = mean_sd(joint_err_);
      m.mean_joint_error_mm = mu;
      m.std_joint_error_mm = sd;
      for (std::size_t j = 0; j < kJointCount; ++j)
        m.per_joint_error_mm.emplace_back(std::string(kJointNames[j]), per_joint_[j] / std::max(n, 1));
      m.frame_joint_error_mm = joint_err_;
    }
    if (!angle_err_.empty()) {
      const auto [mu, sd] = mean_sd(angle_err_);
      m.mean_angle_error_deg = mu;
      m.std_angle_error_deg = sd;
      const BodyModel& body = ctx_->body;
      for (int d = 0; d < body.dof_count(); ++d) {
        const Dof& dof = body.dofs()[std::size_t(d)];
        if (dof.rotational() && dof.link != 0)
          m.per_dof_error_deg.emplace_back(dof.name, per_dof_[std::size_t(d)] / double(angle_err_.size()));
      }
      m.frame_angle_error_deg = angle_err_;
    }
    m.silhouette_iou = s.silhouette_iou;
    m.mean_silhouette_iou = mean_of(s.silhouette_iou);
    m.hull_iou = s.hull_iou;
    m.mean_hull_iou = mean_of(s.hull_iou);
    m.frame_silhouette_iou = s.frame_iou;
    // The filter steps alone (initialisation aside): what a step costs, and how much of it the
    // likelihood (posing and scoring) takes; the rest is the tracker's own work.
    m.filter_steps = s.steps;
    m.limb_search_moves = s.limb_search_moves;
    m.seconds_per_step = s.step_seconds / double(std::max<std::int64_t>(s.steps, 1));
    m.evaluations_per_step = s.steps ? s.step_evaluations / s.steps : 0;
    m.tracker_evaluations_per_s = double(s.step_evaluations) / std::max(s.step_seconds, 1e-9);
    m.likelihood_share_of_steps = s.step_likelihood_seconds / std::max(s.step_seconds, 1e-9);
    m.seconds = {s.decode, s.segment, s.carve, s.track};
    if (ctx_->config.smoothing > 0 && !poses_.empty()) m.smoothed = smoothed(ctx_->config.smoothing);
    if (s.refine && s.refine->frames > 0) {
      const double nf = s.refine->frames;
      m.pose_refine = RunMetrics::PoseRefine{ctx_->config.refine.feedback,  s.refine->seconds,
                                             s.refine->iou_before / nf,     s.refine->iou_after / nf,
                                             double(s.refine->scored) / nf, double(s.refine->moves) / nf};
    }
    m.write(ctx_->out / "metrics.json");
  }

  // Fixed-lag smoothing of the estimates: frame t's pose is the Gaussian-weighted mean
  // (sigma = lag / 2) of the estimates of frames t - lag .. t + lag, angles averaged as offsets
  // from frame t's (a wrap at ±180° does not average to 0). It needs lag frames after t: an
  // online system reports frame t lag frames late. Writes poses_smoothed.csv and scores it.
  RunMetrics::Smoothed smoothed(int lag) const {
    const BodyModel& body = ctx_->body;
    const int n = int(poses_.size());
    const double sigma = std::max(0.5, 0.5 * lag);
    std::vector<Eigen::VectorXd> smooth(poses_.size());
    for (int t = 0; t < n; ++t) {
      Eigen::VectorXd acc = Eigen::VectorXd::Zero(body.dof_count());
      double wsum = 0;
      for (int k = std::max(0, t - lag); k <= std::min(n - 1, t + lag); ++k) {
        const double w = std::exp(-0.5 * double((k - t) * (k - t)) / (sigma * sigma));
        for (int d = 0; d < body.dof_count(); ++d) {
          const double diff = poses_[std::size_t(k)][d] - poses_[std::size_t(t)][d];
          acc[d] += w * (body.dofs()[std::size_t(d)].rotational() ? std::remainder(diff, 2 * std::numbers::pi) : diff);
        }
        wsum += w;
      }
      smooth[std::size_t(t)] = body.clamp(poses_[std::size_t(t)] + acc / wsum);
    }
    write_poses_csv(ctx_->out / "poses_smoothed.csv", body, smooth);
    RunMetrics::Smoothed sm;
    sm.lag = lag;
    double joints = 0, angles = 0;
    for (int t = 0; t < n; ++t) {
      const std::size_t f = std::size_t(t);
      if (truth_joints_) joints += joint_error_mm(body.joint_positions(smooth[f]), (*truth_joints_)[f], nullptr);
      if (truth_angles_) angles += angle_error_deg(smooth[f], (*truth_angles_)[f], nullptr);
    }
    if (truth_joints_) sm.mean_joint_error_mm = joints / n;
    if (truth_angles_) sm.mean_angle_error_deg = angles / n;
    return sm;
  }

 private:
  std::optional<RunContext> ctx_;
  std::optional<std::vector<JointPositions>> truth_joints_;
  std::optional<std::vector<Eigen::VectorXd>> truth_angles_;
  std::vector<double> per_joint_, per_dof_, joint_err_, angle_err_;
  std::vector<Eigen::VectorXd> poses_;
};

}  // namespace

std::unique_ptr<Sink> make_trajectory_sink() { return std::make_unique<TrajectorySink>(); }
std::unique_ptr<Sink> make_overlay_sink() { return std::make_unique<OverlaySink>(); }
std::unique_ptr<Sink> make_diagnostics_sink() { return std::make_unique<DiagnosticsSink>(); }
std::unique_ptr<Sink> make_metrics_sink() { return std::make_unique<MetricsSink>(); }

}  // namespace mocap::pipeline

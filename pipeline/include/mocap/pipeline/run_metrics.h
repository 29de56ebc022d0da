// metrics.json, the summary of one mocap-run: written and read by this type alone (mocap-run
// writes it, mocap-eval and mocap-run's own summary read it), through nlohmann::json, so that
// every name in it (filter, cameras) is escaped and every reader sees the same keys.
// The keys and their units: docs/metrics.md.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace mocap::pipeline {

struct RunMetrics {
  std::string filter;
  int frames = 0;
  bool interrupted = false;
  double fps = 0, fps_whole_run = 0;  // frames per second: tracking alone; the whole run but decoding and writing
  std::int64_t evaluations_per_frame = 0;
  // Against ground truth, when the dataset has it (joint positions; joint angles).
  std::optional<double> mean_joint_error_mm, std_joint_error_mm, mean_angle_error_deg, std_angle_error_deg;
  std::vector<std::pair<std::string, double>> per_joint_error_mm;  // in kJointNames order
  std::vector<std::pair<std::string, double>> per_dof_error_deg;   // each joint angle of μθ, by DoF name
  std::vector<double> frame_joint_error_mm, frame_angle_error_deg;
  // The model's silhouette against each camera's mask, on the frames with overlays.
  std::vector<std::pair<std::string, double>> silhouette_iou;
  std::optional<double> mean_silhouette_iou;
  // The carved hull's reprojection against the same masks on the same frames: how far the
  // masks agree with each other (a ceiling on what the model can reach).
  std::vector<std::pair<std::string, double>> hull_iou;
  std::optional<double> mean_hull_iou;
  // Both per frame with an overlay, each the mean over the cameras: where a clip goes wrong.
  struct FrameIou {
    int frame = 0;
    double model = 0, hull = 0;
  };
  std::vector<FrameIou> frame_silhouette_iou;
  // The filter steps alone.
  std::int64_t filter_steps = 0, evaluations_per_step = 0;
  std::int64_t limb_search_moves = 0;  // filter steps on which the limb search moved a limb
  double seconds_per_step = 0, tracker_evaluations_per_s = 0, likelihood_share_of_steps = 0;
  struct Seconds {
    double decode = 0, segment = 0, carve = 0, track = 0;
  } seconds;
  // [body] calibrate: the shapes fitted before the run (not counted in the figures above).
  struct Calibration {
    std::string data;            // "silhouettes" (the masks) or "voxels" (the carved hull)
    int frames = 0, rounds = 0;  // frames tracked for it, and track-then-fit rounds
    int frames_used = 0;         // of them, those the last round fitted to (likelihood::ShapeFitReport)
    double seconds = 0;
    double iou_before = 0, iou_after = 0;  // the body's IoU with the data over the frames, before and after
    std::string body;                      // the fitted body file, relative to the output folder
  };
  std::optional<Calibration> calibration;
  // [segmentation] refine: the clip backgrounds re-estimated before the run (not counted in
  // the figures above), and per camera the share of its pixels never free of the person.
  struct ClipBackgrounds {
    int passes = 0;
    double seconds = 0;
    std::vector<std::pair<std::string, double>> filled;  // camera, share filled from around
  };
  std::optional<ClipBackgrounds> clip_backgrounds;
  // [run] smoothing: the estimates smoothed with that fixed lag (poses_smoothed.csv), scored
  // like the online ones above.
  struct Smoothed {
    int lag = 0;
    std::optional<double> mean_joint_error_mm, mean_angle_error_deg;
  };
  std::optional<Smoothed> smoothed;
  // [refine] pose: each frame's estimate fitted to the masks after the filter's step (its
  // seconds are part of seconds.track, not of the filter steps'); the mean IoU over the frames
  // at the refinement's reduced size, before and after, poses scored and steps kept a frame.
  struct PoseRefine {
    bool feedback = false;
    double seconds = 0, mean_iou_before = 0, mean_iou_after = 0;
    double scored_per_frame = 0, moves_per_frame = 0;
  };
  std::optional<PoseRefine> pose_refine;

  /// The JSON text (figures rounded as documented: mm, deg and frames/s to 0.001, IoU and
  /// shares to 0.0001).
  std::string to_json() const;
  /// Parses metrics.json text; `source` names it in errors.
  static RunMetrics from_json(const std::string& text, const std::string& source);
  /// Written atomically (a reader never sees half a file).
  void write(const std::filesystem::path& file) const;
  /// Throws mocap::Error naming the file when it is missing, not JSON, or lacks a key.
  static RunMetrics read(const std::filesystem::path& file);
};

}  // namespace mocap::pipeline

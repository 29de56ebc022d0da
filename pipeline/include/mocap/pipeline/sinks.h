// The last stage of a run: sinks, each given every tracked frame and writing its files at the
// end (atomically). The standard ones write the outputs of docs/outputs.md; a program that
// links mocap::pipeline adds its own with Pipeline::add_sink().
#pragma once

#include "mocap/body_model.h"
#include "mocap/camera.h"
#include "mocap/dataset.h"
#include "mocap/filter.h"
#include "mocap/pipeline/frames.h"
#include "mocap/pipeline/run_metrics.h"
#include "mocap/voxel_grid.h"

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace mocap::pipeline {

struct RunConfig;

/// What every sink knows of the run before its first frame.
struct RunContext {
  const Dataset& dataset;
  const BodyModel& body;
  const std::vector<Camera>& cameras;
  const RunConfig& config;
  std::filesystem::path out;  // the output folder (exists)
  int frames = 0;             // frames the run will track, if not interrupted
};

/// One frame through the stages.
struct FrameRecord {
  int frame = 0;
  const FrameInput& input;       // images and masks per camera
  const VoxelGrid& grid;         // the carved volume
  const Estimate& estimate;      // the filter's estimate
  const JointPositions& joints;  // the estimate's 15 joints
};

/// Seconds per stage, and the filter steps' own counts.
struct RunSummary {
  std::string filter;
  int frames = 0;  // frames tracked
  bool interrupted = false;
  double decode = 0, segment = 0, carve = 0, track = 0, sinks = 0, total = 0;  // seconds
  std::int64_t evaluations = 0, steps = 0, step_evaluations = 0;
  std::int64_t limb_search_moves = 0;  // frames on which the limb search moved a limb
  double step_seconds = 0, step_likelihood_seconds = 0;
  /// [refine] pose: seconds, poses scored and steps kept, and the IoU (at the reduced size,
  /// summed over the frames) before and after.
  struct Refine {
    int frames = 0;
    double seconds = 0, iou_before = 0, iou_after = 0;
    std::int64_t scored = 0, moves = 0;
  };
  std::optional<Refine> refine;
  /// The model's silhouette against each camera's mask (the overlay sink fills it).
  std::vector<std::pair<std::string, double>> silhouette_iou;
  /// The carved hull's reprojection against each camera's mask, on the same frames.
  std::vector<std::pair<std::string, double>> hull_iou;
  /// Both per frame with an overlay, each the mean over the cameras.
  std::vector<RunMetrics::FrameIou> frame_iou;
  /// The one speed of a run: frames per second over the whole frame loop (decoding,
  /// segmentation, carving, tracking and the sinks' per-frame work).
  double frames_per_second() const { return frames / std::max(total, 1e-9); }
};

class Sink {
 public:
  virtual ~Sink() = default;
  virtual void begin(const RunContext&) {}
  /// After carving, before tracking (diagnostics of the inputs).
  virtual void carved(const FrameInput&, const VoxelGrid&) {}
  virtual void frame(const FrameRecord& record) = 0;
  /// Writes the sink's files; may add to the summary (sinks finish in the order added).
  virtual void finish(RunSummary& summary) = 0;
};

/// poses.csv, joints.csv, motion.bvh, joints.trc, motion.glb and angles.png.
std::unique_ptr<Sink> make_trajectory_sink();
/// Overlays of the model on each camera's image every [output] overlay_every frames, and the
/// model's silhouette IoU with the masks on those frames, beside the carved hull's.
std::unique_ptr<Sink> make_overlay_sink();
/// [output] diagnostics_every: each camera's mask, and the carved hull over its image.
std::unique_ptr<Sink> make_diagnostics_sink();
/// metrics.json: errors against ground truth when the dataset has it, speeds, IoU. Add last.
std::unique_ptr<Sink> make_metrics_sink();

}  // namespace mocap::pipeline

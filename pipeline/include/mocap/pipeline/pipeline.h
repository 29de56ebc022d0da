// A run as stages: frame source (images, masks) -> segmentation -> carving -> tracking ->
// sinks (CSV, BVH, TRC, glTF, overlays, metrics). Each stage is its own small type; the
// pipeline owns the loop, the timing and the progress bar.
#pragma once

#include "mocap/body_model.h"
#include "mocap/dataset.h"
#include "mocap/evaluator.h"
#include "mocap/likelihood/overlap_likelihood.h"
#include "mocap/log.h"
#include "mocap/pipeline/frames.h"
#include "mocap/pipeline/run_config.h"
#include "mocap/pipeline/sinks.h"
#include "mocap/plugin_loader.h"

#include <atomic>
#include <filesystem>
#include <memory>
#include <optional>
#include <vector>

namespace mocap::pipeline {

struct PipelineResult {
  int frames_done = 0;
  bool interrupted = false;
  std::filesystem::path out;
  RunSummary summary;
};

/// Stage 4: the filter on each frame's grid. Frame 0 starts it from the dataset's initial pose,
/// else its ground truth, else a search of the likelihood (likelihood::initial_pose).
class Tracking {
 public:
  Tracking(const RunConfig& rc, const Dataset& dataset, const BodyModel& body, const Shbm& shbm, FilterHandle& filter);
  /// Frame 0's automatic initialisation (no initial pose in the dataset) centres the body on
  /// the largest blob of `centre_grid` when given, else of `grid`, and searches `grid`.
  /// `stop`, when given, is checked before each of the frame's filter steps ([run] iterations):
  /// once it is true the frame is abandoned and nothing is returned.
  std::optional<Estimate> step(int frame, const VoxelGrid& grid, const VoxelGrid* centre_grid = nullptr,
                               const std::atomic<bool>* stop = nullptr);
  /// Adds the tracker's counts and times to `s`.
  /// The last estimate corrected to this pose (the [refine] feedback, Filter::correct).
  void correct(const Eigen::VectorXd& pose);
  void report(RunSummary& s) const;

 private:
  const RunConfig& rc_;
  const Dataset& ds_;
  const BodyModel& body_;
  const Shbm& shbm_;
  FilterHandle& filter_;
  likelihood::OverlapLikelihood lik_;
  ParticleEvaluator evaluator_;
  // Coarse-to-fine ([likelihood] coarse_to_fine), made only then: the frame's grid at twice
  // the voxel size and its scoring.
  struct Coarse {
    Coarse(const BodyModel& body, const Shbm& shbm, const RunConfig& rc);
    VoxelGrid grid;
    likelihood::OverlapLikelihood lik;
    ParticleEvaluator evaluator;
  };
  std::unique_ptr<Coarse> coarse_;
  std::int64_t evaluations() const;
  double likelihood_seconds() const;
  double seconds_ = 0, step_seconds_ = 0, step_likelihood_ = 0;
  std::int64_t steps_ = 0, step_evals_ = 0, limb_moves_ = 0;
};

class Pipeline {
 public:
  /// The dataset's own frames (DatasetFrames) as the source.
  Pipeline(const RunConfig& rc, const Dataset& dataset, const BodyModel& body, const Shbm& shbm, FilterHandle& filter,
           Logger& log);
  /// Another source of the same cameras.
  void set_source(std::unique_ptr<FrameSource> source);
  void add_sink(std::unique_ptr<Sink> sink);
  /// Per camera, a background for the clip segmentation in place of the clip's median (an
  /// empty Mat keeps the median): Session's refined backgrounds.
  void set_clip_backgrounds(std::vector<cv::Mat> backgrounds) { backgrounds_ = std::move(backgrounds); }
  /// The standard outputs: trajectory, overlays, diagnostics, metrics.
  void add_standard_sinks();

  /// Runs every frame (or [run] frames) into `out` (created). Stops cleanly, with valid
  /// outputs for the frames done, when `stop` becomes true (SIGINT/SIGTERM). A run that fails
  /// leaves no half-written folder (diagnostics/, if written, is kept to show why).
  PipelineResult run(const std::filesystem::path& out, const std::atomic<bool>& stop);

 private:
  PipelineResult run_in(const std::filesystem::path& out, const std::atomic<bool>& stop);

  const RunConfig& rc_;
  const Dataset& ds_;
  const BodyModel& body_;
  const Shbm& shbm_;
  FilterHandle& filter_;
  Logger& log_;
  std::unique_ptr<FrameSource> source_;
  std::vector<std::unique_ptr<Sink>> sinks_;
  std::vector<cv::Mat> backgrounds_;
};

/// After a failed run into `out`, a folder the run created: removes what it holds but
/// diagnostics/ (which shows why), or the folder itself when there is none.
void discard_failed_output(const std::filesystem::path& out);

/// A Pipeline with the standard sinks.
PipelineResult run_pipeline(const RunConfig& rc, const Dataset& dataset, const BodyModel& body, const Shbm& shbm,
                            FilterHandle& filter, const std::filesystem::path& out, Logger& log,
                            const std::atomic<bool>& stop, std::vector<cv::Mat> clip_backgrounds = {});

}  // namespace mocap::pipeline

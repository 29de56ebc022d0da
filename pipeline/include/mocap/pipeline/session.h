// One mocap-run, set up from its run config: the dataset (the built-in demo rendered first
// when the config names none), the body at the dataset's frame rate, the hierarchy, and the
// filter plugin; then the pipeline into an output folder.
#pragma once

#include "mocap/body_model.h"
#include "mocap/dataset.h"
#include "mocap/log.h"
#include "mocap/pipeline/pipeline.h"
#include "mocap/pipeline/run_config.h"
#include "mocap/plugin_loader.h"
#include "mocap/shbm.h"

#include <atomic>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

namespace mocap::pipeline {

class Session {
 public:
  /// `config_name` names the config in the banner; `out` is the output folder (empty: under
  /// mocap-out/, named after the dataset; the demo's dataset goes beside it as <out>-dataset).
  Session(RunConfig rc, std::string config_name, const std::filesystem::path& out, Logger& log);
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  /// What will run, as it will run: the body, the hierarchy, the filter with every option it
  /// read (given or default), the seed and threads, the dataset and the output folder.
  std::string banner() const;
  /// The pipeline with the standard sinks.
  PipelineResult run(const std::atomic<bool>& stop);
  /// One paragraph after a run: where the outputs are, the run's speed and where the time went,
  /// and the errors against ground truth when the dataset has it.
  std::string summary(const PipelineResult& r) const;

  /// [body] calibrate: tracks the first calibration_frames with the current body, fits its
  /// shapes to those frames' carved voxels (likelihood::fit_shapes), and repeats with the
  /// fitted body calibration_rounds times; then the body, hierarchy and filter are made again
  /// for the fitted body, which run() writes to <out>/calibration/body.toml with the run's
  /// outputs. run() calls it.
  /// False when `stop` interrupted it (the body is then unchanged).
  bool calibrate(const std::atomic<bool>& stop);
  const std::optional<likelihood::ShapeFitReport>& calibration() const { return calibration_; }

  /// [segmentation] refine: for the cameras that segment from their own clip (no masks, no
  /// background plates), tracks the whole clip `refine` times before the run; after each
  /// pass, such a camera's background is the median of the clip's sample frames over the
  /// frames where the tracked model's silhouette and the pass's mask, widened by refine_widen
  /// of the image's larger side, leave the pixel free, and of the largest group of those that
  /// agrees within refine_agree levels (carve::refined_background). A pixel with fewer than
  /// refine_min_share of the frames there falls back to the unwidened silhouette and mask
  /// (refine_fallback_share of the frames), and is otherwise filled from the background
  /// around it. The later passes and the run segment against it; run() writes it to
  /// <out>/segmentation/<camera>_background.png. run() calls it after the subject
  /// calibration (with the calibrated body), then calibrates again on the refined masks.
  /// False when `stop` interrupted it.
  bool refine_backgrounds(const std::atomic<bool>& stop);
  /// Per camera, the refined background (empty: none).
  const std::vector<cv::Mat>& clip_backgrounds() const { return backgrounds_; }

  const Dataset& dataset() const { return *dataset_; }
  const BodyModel& body() const { return *body_; }
  const std::filesystem::path& out() const { return out_; }

 private:
  // run() after its folder check: `created` when run() made the output folder.
  PipelineResult run_calibrated(const std::atomic<bool>& stop, bool created);

  RunConfig rc_;
  std::string config_name_;
  Logger& log_;
  std::filesystem::path out_;
  std::unique_ptr<Dataset> dataset_;
  std::unique_ptr<BodyModel> body_;
  std::unique_ptr<Shbm> shbm_;
  PluginLoader loader_;
  std::unique_ptr<FilterHandle> filter_;
  std::optional<likelihood::ShapeFitReport> calibration_;
  double calibration_seconds_ = 0;
  int calibration_frames_ = 0;
  std::vector<cv::Mat> backgrounds_;  // refine_backgrounds()'s, per camera
  std::vector<cv::Mat> medians_;      // per camera segmented from its clip, its plain median (once)
  bool refined_ = false;
  double refine_seconds_ = 0;
  std::vector<std::pair<std::string, double>> refine_filled_;  // per camera, the last pass's share filled

  std::unique_ptr<FilterHandle> make_filter(const BodyModel& body, const Shbm& shbm);
  // Per camera, the clip background every pipeline of the session segments against: the
  // refined one where there is one, else the clip's median, computed once for all of them.
  std::vector<cv::Mat> clip_backgrounds_now();
};

}  // namespace mocap::pipeline

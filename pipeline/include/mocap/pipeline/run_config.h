// The run config of mocap-run (TOML), read once, checked whole: docs/run-config.md.
#pragma once

#include "mocap/bvh.h"

#include "mocap/config.h"
#include "mocap/carve/carver.h"
#include "mocap/carve/segmentation.h"
#include "mocap/likelihood/overlap_likelihood.h"
#include "mocap/likelihood/shape_fit.h"
#include "mocap/pipeline/silhouette_fit.h"

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace mocap::pipeline {

struct RunConfig {
  Config file = Config::empty();
  std::filesystem::path body_file;                 // [body] file
  bool body_given = false;                         // [body] file was set (else a dataset's own body is used)
  std::optional<std::filesystem::path> shbm_file;  // [body] shbm: another hierarchy
  // [body] calibrate: fit the body's shapes to the masks of the first frames first
  // (docs/calibration.md), with calibration_frames, calibration_rounds, calibrate_exponents
  // and calibration_max_change. On by default (off when [body] file names the body): it lowers
  // every tracker's error on the CMU motions in ../shared/data taken together, and raises the
  // silhouette IoU on both real clips (docs/RESULTS.md, "Subject calibration").
  bool calibrate = true;
  int calibration_frames = 30;
  int calibration_rounds = 3;
  bool calibrate_on_silhouettes = true;  // [body] calibration_data: "silhouettes" (the masks) or "voxels" (the hull)
  likelihood::ShapeFitOptions shape_fit;
  std::string filter;                            // [filter] type
  Config filter_options = Config::empty();       // the [filter] table (the plugin reads it)
  std::optional<std::filesystem::path> dataset;  // [dataset] path
  int frames = 0;                                // [run] frames (0: all)
  std::uint64_t seed = 1;                        // [run] seed
  int threads = 0;                               // [run] threads (0: all cores)
  int iterations = 1;                            // [run] iterations: filter steps per frame (a fit of a few frames)
  int smoothing = 0;                         // [run] smoothing: fixed lag in frames of the smoothed estimates (0: none)
  likelihood::LikelihoodOptions likelihood;  // [likelihood]
  carve::CarveOptions carve;                 // [carve]
  carve::SegmentationOptions segmentation;   // [segmentation]
  PoseRefineOptions refine;                  // [refine]: each estimate fitted to the masks
  int overlay_every = 25;                    // [output] overlay_every (0: no overlays)
  double overlay_scale = 1.0;                // [output] overlay_scale: overlays resized by it (0.05 ..= 1)
  int diagnostics_every = 0;                 // [output] diagnostics_every: masks and the carved hull (0: none)
  BvhNames bvh_names = BvhNames::Mocap;      // [output] bvh_names: "mocap" or "cmu" (motion.bvh's joint names)
  double voxel_size = 0.02;                  // [demo] voxel_size
};

/// Reads the run config; relative paths are taken from the config file's folder, and a body
/// file path without a folder is looked up in the shipped configs/body/ too.
/// `sets` are "section.key=value" overrides (mocap-run --set), applied before anything is read.
RunConfig read_run_config(const std::filesystem::path& file, const std::vector<std::string>& sets = {});
/// The shortcut `--dataset DIR --filter NAME`: defaults for everything else, but `sets`.
RunConfig shortcut_run_config(const std::filesystem::path& dataset, const std::string& filter,
                              const std::vector<std::string>& sets = {});

}  // namespace mocap::pipeline

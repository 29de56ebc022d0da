// The whole run on a dataset: masks (read, or segmented from images), carving, tracking,
// and the output folder (poses.csv, joints.csv, metrics.json when there is ground truth).
#pragma once

#include "common/run_config.h"
#include "mocap/body_model.h"
#include "mocap/dataset.h"
#include "mocap/log.h"
#include "mocap/plugin_loader.h"

#include <atomic>
#include <filesystem>

namespace mocap::tools {

struct PipelineResult {
  int frames_done = 0;
  bool interrupted = false;
  std::filesystem::path out;
};

/// Runs `filter` over the dataset and writes the outputs into `out` (created; each file
/// written atomically). Stops cleanly, with valid outputs for the frames done, when `stop`
/// becomes true (SIGINT/SIGTERM).
PipelineResult run_pipeline(const RunConfig& rc, const Dataset& dataset, const BodyModel& body, const Shbm& shbm,
                            FilterHandle& filter, const std::filesystem::path& out, Logger& log,
                            const std::atomic<bool>& stop);

}  // namespace mocap::tools

// mocap-synth: real motion capture (BVH) or the built-in walk in, a multi-camera dataset in
// mocap's format out (docs/dataset-format.md, docs/synth.md).
//
// The BVH is retargeted onto the tracker's body model (limb proportions fitted to the subject,
// angles per frame); the subject rendered is that fitted body with other shapes (sizes and
// exponents varied by up to `variation`), so a tracker is never scored on data made by its own
// model; the ground truth is the BVH's own joint positions and the fitted angles.
#pragma once

#include "mocap/pipeline/mask_noise.h"
#include "mocap/pipeline/render.h"
#include "mocap/camera.h"

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace mocap {
class Config;
}

namespace mocap::pipeline {

struct SynthOptions {
  std::filesystem::path bvh;  // the motion; empty with `demo`
  bool demo = false;          // the built-in procedural walk instead
  std::filesystem::path out;
  int frames = 0;                            // frames written (0: all the motion has; demo: 100)
  int first = 0;                             // the first BVH frame used (after a skipped T-pose)
  double bvh_fps = 0;                        // the BVH's true frame rate (0: its Frame Time)
  double unit_scale = 0.056444;              // BVH length unit in metres (CMU ASF units by default)
  double fps = 0;                            // output rate: every round(bvh_fps / fps)-th frame (0: all)
  std::optional<std::filesystem::path> rig;  // rig TOML or a dataset folder (default: the room rig)
  std::filesystem::path body_file;           // the tracker's body model (default configs/body/default.toml)
  std::uint64_t seed = 1;
  double variation = 0.15;  // subject shapes differ from the model by up to this
  MaskNoise noise;          // applied to the masks; calibration error to the written cameras
  RenderOptions render;
  bool images = true;         // greyscale images besides masks
  int background_frames = 5;  // empty-room frames per camera
  double voxel_size = 0.02;
  bool force = false;  // replace an existing output folder

  /// From a TOML file: [synth] keys (the fields above) and a [noise] table; paths relative to it.
  static SynthOptions from_config(const Config& c);
  void validate() const;
};

struct SynthSummary {
  int frames = 0, cameras = 0, width = 0, height = 0;
  double fps = 0;
  double retarget_s = 0, render_s = 0, write_s = 0;
  std::optional<std::array<double, 15>> residual_mm;  // per joint, when retargeted
  double mean_residual_mm = 0;
  int dropped = 0;
  std::string source;
};

/// A rig file (TOML [[camera]] tables: a calibration file, or position/target/focal/size/
/// distortion) or a dataset folder (its cameras).
std::vector<Camera> load_rig(const std::filesystem::path& path);

/// Writes the dataset into options.out (built in a temporary folder beside it, then renamed).
/// `progress(done, total)` is called after each frame (none: a Progress bar on stderr).
SynthSummary make_dataset(const SynthOptions& options, const std::function<void(int, int)>& progress = {});

}  // namespace mocap::pipeline

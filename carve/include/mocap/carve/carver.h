// Shape from silhouette with Embree ray casting.
//
// Every camera's silhouette is turned into a cone: the mask is contoured (at twice its
// resolution, polygons simplified to within a quarter pixel), each contour vertex becomes the
// world ray through it (lens distortion is undone exactly, vertex by vertex, by Camera::
// pixel_ray; so the cone is carved through the true, distorted projection), and the cone is a
// fan of triangles from the camera centre. The image border becomes a cone the same way (the
// camera's field of view), and each static occluder becomes its shadow volume from the camera
// (its camera-facing triangles and its extruded silhouette edges). Then each voxel column, a
// vertical line, is cast once per camera against that camera's Embree scene, collecting every
// crossing: from a start point known to lie outside all three solids, the crossings toggle
// "in view", "in silhouette" and "hidden by an occluder", which gives the column's occupied
// spans for that camera directly as bits of the grid's z-rows. A voxel is kept when at least
// `min_views` cameras see it (in view, not hidden) and at most `tolerance` of those see
// background there; a camera that does not see a voxel does not vote against it. Columns that
// enough cameras see whole and that lie outside their silhouettes' bounding boxes are skipped.
#pragma once

#include "mocap/camera.h"
#include "mocap/carve/mesh.h"
#include "mocap/voxel_grid.h"

#include <opencv2/core.hpp>

#include <memory>
#include <string>
#include <vector>

namespace mocap {
class Config;
}

namespace mocap::carve {

struct CarveOptions {
  int tolerance = 0;  // cameras that may see background at a kept voxel (masks with holes)
  int min_views = 2;  // cameras that must see a voxel for it to be kept
  int threads = 0;    // 0: all cores
  // The tolerance frame 0 is carved with for the automatic initialisation's centre (mocap-run:
  // when 0 ..= 15 and below `tolerance`, frame 0 is carved a second time with it; -1: the run's
  // own hull; the carver itself ignores it).
  int init_tolerance = -1;
  /// From a [carve] table: tolerance, min_views, init_tolerance.
  static CarveOptions from_config(const Config& table);
  void validate(int cameras) const;
};

/// What a carve did besides the grid: cameras left out, and why.
struct CarveReport {
  std::vector<std::string> warnings;
  int cameras_used = 0;
  std::int64_t columns_cast = 0;  // columns that needed rays (the rest were skipped)
};

class SilhouetteCarver {
 public:
  /// The static part of the setup: cameras, the volume, occluders (closed meshes). Throws
  /// mocap::Error for an unusable camera (bad calibration or unknown image size).
  SilhouetteCarver(std::vector<Camera> cameras, const VoxelGrid& volume, std::vector<Mesh> occluders = {},
                   CarveOptions options = {});
  ~SilhouetteCarver();
  SilhouetteCarver(const SilhouetteCarver&) = delete;
  SilhouetteCarver& operator=(const SilhouetteCarver&) = delete;

  /// Carves one frame into `out` (reshaped to the volume). masks[c] is camera c's foreground
  /// mask (CV_8U, non-zero = foreground) or empty when the camera has no image this frame: it
  /// is left out with a warning. A mask of the wrong size is an error.
  CarveReport carve(const std::vector<cv::Mat>& masks, VoxelGrid& out);

  const std::vector<Camera>& cameras() const;
  const CarveOptions& options() const;
  /// What the setup found worth saying (a camera that sees none of the volume, ...).
  const std::vector<std::string>& notes() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Silhouette polygons of a mask in pixel coordinates (outer boundaries and holes).
std::vector<std::vector<cv::Point2d>> silhouette_polygons(const cv::Mat& mask);

}  // namespace mocap::carve

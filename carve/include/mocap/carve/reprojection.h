// The carved hull seen from a camera: how well carving agrees with the masks it came from.
#pragma once

#include "mocap/camera.h"
#include "mocap/voxel_grid.h"

#include <opencv2/core.hpp>

#include <optional>

namespace mocap::carve {

/// The hull's image in `camera` (CV_8U, 0 or 255, the camera's size): a pixel is set when its
/// centre lies in the convex hull of the 8 projected corners of an occupied voxel that has an
/// empty face neighbour (the others cannot show). Voxels with a corner behind the camera are
/// skipped.
cv::Mat hull_silhouette(const VoxelGrid& grid, const Camera& camera);

/// |a ∩ b| / |a ∪ b| of two masks (non-zero is foreground) of one size; nullopt when both are
/// empty.
std::optional<double> mask_iou(const cv::Mat& a, const cv::Mat& b);

}  // namespace mocap::carve

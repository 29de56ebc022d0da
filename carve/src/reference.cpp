#include "mocap/carve/reference.h"

#include "occluder_scene.h"

#include "mocap/error.h"

#include <embree3/rtcore.h>
#include <fmt/format.h>
#include <opencv2/imgproc.hpp>
#include <tbb/info.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <cmath>

namespace mocap::carve {

namespace {

// -1: the camera does not see the point; otherwise the pixel (row-major index).
long pixel_of(const Camera& c, const Eigen::Vector3d& p) {
  if (c.to_camera(p).z() <= 0) return -1;
  const Eigen::Vector2d px = c.project(p);
  const double u = std::floor(px.x() + 0.5), v = std::floor(px.y() + 0.5);
  if (!(u >= 0 && v >= 0 && u < c.width && v < c.height)) return -1;
  return long(v) * c.width + long(u);
}

}  // namespace

void reference_carve(const std::vector<Camera>& cams, const std::vector<cv::Mat>& masks,
                     const std::vector<Mesh>& occluders, const CarveOptions& o, VoxelGrid& out) {
  o.validate(int(cams.size()));
  if (masks.size() != cams.size()) throw Error("reference carve: one mask per camera is needed");
  const OccluderScene occ(occluders);
  VoxelGrid g(out.origin(), out.voxel_size(), out.dims());
  // Slices in parallel write different bits of shared words: collect per slice, then merge.
  tbb::task_arena arena(o.threads > 0 ? o.threads : tbb::info::default_concurrency());
  std::vector<std::vector<Eigen::Vector2i>> kept(std::size_t(g.nz()));
  arena.execute([&] {
    tbb::parallel_for(0, g.nz(), [&](int z) {
      for (int y = 0; y < g.ny(); ++y)
        for (int x = 0; x < g.nx(); ++x) {
          const Eigen::Vector3d p = g.centre(x, y, z);
          int seeing = 0, against = 0;
          for (std::size_t c = 0; c < cams.size(); ++c) {
            if (masks[c].empty()) continue;
            const long px = pixel_of(cams[c], p);
            if (px < 0 || occ.blocked(p, cams[c].centre())) continue;
            ++seeing;
            against += masks[c].data[px] == 0;
          }
          if (seeing >= o.min_views && against <= o.tolerance) kept[std::size_t(z)].emplace_back(x, y);
        }
    });
  });
  for (int z = 0; z < g.nz(); ++z)
    for (const auto& xy : kept[std::size_t(z)]) g.set(xy.x(), xy.y(), z);
  out = std::move(g);
}

VoxelGrid boundary_voxels(const std::vector<Camera>& cams, const std::vector<cv::Mat>& masks, const VoxelGrid& volume,
                          double pixels) {
  // Per camera: distance of every pixel to the nearest pixel of the other label, and to the
  // image border.
  std::vector<cv::Mat> dist(cams.size());
  for (std::size_t c = 0; c < cams.size(); ++c) {
    if (masks[c].empty()) continue;
    cv::Mat fg = masks[c] != 0, bg = masks[c] == 0, dfg, dbg;
    cv::distanceTransform(fg, dfg, cv::DIST_L2, cv::DIST_MASK_PRECISE);
    cv::distanceTransform(bg, dbg, cv::DIST_L2, cv::DIST_MASK_PRECISE);
    dist[c] = cv::max(dfg, dbg);  // one of them is 0 at every pixel
  }
  VoxelGrid b(volume.origin(), volume.voxel_size(), volume.dims());
  for (int z = 0; z < b.nz(); ++z)
    for (int y = 0; y < b.ny(); ++y)
      for (int x = 0; x < b.nx(); ++x) {
        const Eigen::Vector3d p = b.centre(x, y, z);
        for (std::size_t c = 0; c < cams.size(); ++c) {
          if (masks[c].empty() || cams[c].to_camera(p).z() <= 0) continue;
          const Eigen::Vector2d px = cams[c].project(p);
          const double border =
              std::min({px.x() + 0.5, px.y() + 0.5, cams[c].width - 0.5 - px.x(), cams[c].height - 0.5 - px.y()});
          if (border < -pixels) continue;  // well outside: not seen
          bool near = std::abs(border) <= pixels;
          if (!near) {
            const int u = int(std::floor(px.x() + 0.5)), v = int(std::floor(px.y() + 0.5));
            near = dist[c].at<float>(v, u) <= float(pixels + 0.5);
          }
          if (near) {
            b.set(x, y, z);
            break;
          }
        }
      }
  return b;
}

}  // namespace mocap::carve

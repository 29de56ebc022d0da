#include "mocap/carve/reprojection.h"

#include "mocap/error.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <bit>
#include <cmath>

namespace mocap::carve {

namespace {

bool occupied(const VoxelGrid& g, int x, int y, int z) {
  return x >= 0 && y >= 0 && z >= 0 && x < g.nx() && y < g.ny() && z < g.nz() && g.get(x, y, z);
}

bool on_surface(const VoxelGrid& g, int x, int y, int z) {
  return !occupied(g, x - 1, y, z) || !occupied(g, x + 1, y, z) || !occupied(g, x, y - 1, z) ||
         !occupied(g, x, y + 1, z) || !occupied(g, x, y, z - 1) || !occupied(g, x, y, z + 1);
}

// Sets the pixels of `out` whose centres lie in the convex polygon `poly` (in order, pixel
// units, integer coordinates at pixel centres): per pixel row, the span between the edges.
void fill_convex(cv::Mat& out, const std::vector<cv::Point2d>& poly) {
  double ylo = 1e300, yhi = -1e300;
  for (const auto& p : poly) {
    ylo = std::min(ylo, p.y);
    yhi = std::max(yhi, p.y);
  }
  const int v0 = std::max(0, int(std::ceil(ylo))), v1 = std::min(out.rows - 1, int(std::floor(yhi)));
  const std::size_t n = poly.size();
  for (int v = v0; v <= v1; ++v) {
    double xl = 1e300, xr = -1e300;
    for (std::size_t i = 0; i < n; ++i) {
      const cv::Point2d& p = poly[i];
      const cv::Point2d& q = poly[(i + 1) % n];
      if ((p.y - v) * (q.y - v) > 0) continue;  // the edge does not reach this row
      if (p.y == q.y) {
        xl = std::min({xl, p.x, q.x});
        xr = std::max({xr, p.x, q.x});
        continue;
      }
      const double x = p.x + (v - p.y) * (q.x - p.x) / (q.y - p.y);
      xl = std::min(xl, x);
      xr = std::max(xr, x);
    }
    const int u0 = std::max(0, int(std::ceil(xl))), u1 = std::min(out.cols - 1, int(std::floor(xr)));
    if (u0 <= u1) out.row(v).colRange(u0, u1 + 1).setTo(255);
  }
}

}  // namespace

cv::Mat hull_silhouette(const VoxelGrid& grid, const Camera& camera) {
  cv::Mat out(camera.height, camera.width, CV_8UC1, cv::Scalar(0));
  const double h = grid.voxel_size() / 2;
  std::vector<cv::Point2f> corners(8), hull;
  std::vector<cv::Point2d> poly;
  for (int y = 0; y < grid.ny(); ++y)
    for (int x = 0; x < grid.nx(); ++x) {
      const std::uint64_t* row = grid.row(x, y);
      for (int w = 0; w < grid.words_per_row(); ++w)
        for (std::uint64_t bits = row[w]; bits; bits &= bits - 1) {
          const int z = w * 64 + std::countr_zero(bits);
          if (z >= grid.nz() || !on_surface(grid, x, y, z)) continue;
          const Eigen::Vector3d c = grid.centre(x, y, z);
          bool ok = true;
          double ulo = 1e300, uhi = -1e300, vlo = 1e300, vhi = -1e300;
          for (int k = 0; k < 8 && ok; ++k) {
            const Eigen::Vector3d p = c + Eigen::Vector3d(k & 1 ? h : -h, k & 2 ? h : -h, k & 4 ? h : -h);
            const Eigen::Vector2d px = camera.project(p);
            if (!px.allFinite() || std::abs(px.x()) > 1e6 || std::abs(px.y()) > 1e6) ok = false;
            else {
              corners[std::size_t(k)] = cv::Point2f(float(px.x()), float(px.y()));
              ulo = std::min(ulo, px.x());
              uhi = std::max(uhi, px.x());
              vlo = std::min(vlo, px.y());
              vhi = std::max(vhi, px.y());
            }
          }
          if (!ok || uhi < -0.5 || vhi < -0.5 || ulo > out.cols - 0.5 || vlo > out.rows - 0.5) continue;
          cv::convexHull(corners, hull);
          poly.assign(hull.begin(), hull.end());
          fill_convex(out, poly);
        }
    }
  return out;
}

std::optional<double> mask_iou(const cv::Mat& a, const cv::Mat& b) {
  if (a.size() != b.size()) throw Error("mask_iou: the masks differ in size");
  const cv::Mat fa = a != 0, fb = b != 0;
  const double either = cv::countNonZero(fa | fb);
  if (either == 0) return std::nullopt;
  return cv::countNonZero(fa & fb) / either;
}

}  // namespace mocap::carve

// Silhouette polygons: contours of the mask traced at twice its resolution, simplified.
#include "mocap/carve/carver.h"

#include <opencv2/imgproc.hpp>

#include <cmath>

namespace mocap::carve {

std::vector<std::vector<cv::Point2d>> silhouette_polygons(const cv::Mat& mask) {
  // At 2x (nearest neighbour) the traced boundary runs through sub-pixel centres a quarter
  // pixel inside the pixels' edges; simplifying within a quarter pixel keeps it within half a
  // pixel of the true boundary of the foreground pixels.
  // Only the foreground's bounding box (with a pixel of margin) is traced.
  const cv::Mat binary = mask != 0;
  const cv::Rect fg = cv::boundingRect(binary);
  if (fg.area() == 0) return {};
  const cv::Rect roi = (fg + cv::Size(2, 2) - cv::Point(1, 1)) & cv::Rect(0, 0, mask.cols, mask.rows);
  cv::Mat up;
  cv::resize(binary(roi), up, cv::Size(roi.width * 2, roi.height * 2), 0, 0, cv::INTER_NEAREST);
  std::vector<std::vector<cv::Point>> contours;
  std::vector<cv::Vec4i> hierarchy;
  cv::findContours(up, contours, hierarchy, cv::RETR_CCOMP, cv::CHAIN_APPROX_SIMPLE);
  std::vector<std::vector<cv::Point2d>> out;
  for (std::size_t ci = 0; ci < contours.size(); ++ci) {
    const auto& c = contours[ci];
    std::vector<cv::Point> simple;
    cv::approxPolyDP(c, simple, 0.5, true);
    if (simple.size() < 3) {
      // A one- or two-pixel blob: keep it as the small square it covers.
      cv::Rect r = cv::boundingRect(c);
      simple = {
          {r.x, r.y}, {r.x + r.width - 1, r.y}, {r.x + r.width - 1, r.y + r.height - 1}, {r.x, r.y + r.height - 1}};
      if (r.width == 1 && r.height == 1) simple = {{r.x, r.y}, {r.x + 1, r.y}, {r.x + 1, r.y + 1}, {r.x, r.y + 1}};
    }
    std::vector<cv::Point2d> poly;
    poly.reserve(simple.size());
    for (const auto& p : simple)  // sub-pixel centre -> pixel units
      poly.emplace_back(roi.x + p.x * 0.5 - 0.25, roi.y + p.y * 0.5 - 0.25);
    // The traced sub-pixel centres lie a quarter pixel inside the foreground's edge: move each
    // vertex that far out, away from the foreground (out of an outer boundary, into a hole).
    double area = 0;
    for (std::size_t i = 0; i < poly.size(); ++i) {
      const auto& a = poly[i];
      const auto& b = poly[(i + 1) % poly.size()];
      area += a.x * b.y - b.x * a.y;
    }
    const bool hole = hierarchy[ci][3] >= 0;
    const double away = (area > 0 ? 1.0 : -1.0) * (hole ? -1.0 : 1.0);
    std::vector<cv::Point2d> moved(poly.size());
    for (std::size_t i = 0; i < poly.size(); ++i) {
      const auto& prev = poly[(i + poly.size() - 1) % poly.size()];
      const auto& cur = poly[i];
      const auto& next = poly[(i + 1) % poly.size()];
      auto normal = [&](const cv::Point2d& a, const cv::Point2d& b) {
        const cv::Point2d d = b - a;
        const double len = std::hypot(d.x, d.y);
        return len > 0 ? cv::Point2d(d.y / len, -d.x / len) * away : cv::Point2d(0, 0);
      };
      const cv::Point2d n1 = normal(prev, cur), n2 = normal(cur, next), sum = n1 + n2;
      const double len = std::hypot(sum.x, sum.y);
      if (len < 1e-9) {
        moved[i] = cur;
        continue;
      }
      // Miter: a quarter pixel from both edges, at most half a pixel at sharp corners.
      const cv::Point2d dir = sum / len;
      const double cos_half = std::max(0.5, dir.dot(n1));
      moved[i] = cur + dir * (0.25 / cos_half);
    }
    poly.swap(moved);
    out.push_back(std::move(poly));
  }
  return out;
}

}  // namespace mocap::carve

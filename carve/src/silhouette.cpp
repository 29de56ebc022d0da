// Silhouette polygons: contours of the mask traced at twice its resolution, simplified.
#include "mocap/carve/carver.h"

#include <opencv2/imgproc.hpp>

namespace mocap::carve {

std::vector<std::vector<cv::Point2d>> silhouette_polygons(const cv::Mat& mask) {
  // At 2x (nearest neighbour) the traced boundary runs through sub-pixel centres a quarter
  // pixel inside the pixels' edges; simplifying within a quarter pixel keeps it within half a
  // pixel of the true boundary of the foreground pixels.
  cv::Mat binary = mask != 0, up;
  cv::resize(binary, up, cv::Size(mask.cols * 2, mask.rows * 2), 0, 0, cv::INTER_NEAREST);
  std::vector<std::vector<cv::Point>> contours;
  std::vector<cv::Vec4i> hierarchy;
  cv::findContours(up, contours, hierarchy, cv::RETR_CCOMP, cv::CHAIN_APPROX_SIMPLE);
  std::vector<std::vector<cv::Point2d>> out;
  for (const auto& c : contours) {
    std::vector<cv::Point> simple;
    cv::approxPolyDP(c, simple, 0.5, true);
    if (simple.size() < 3) {
      // A one- or two-pixel blob: keep it as the small square it covers.
      cv::Rect r = cv::boundingRect(c);
      simple = {{r.x, r.y}, {r.x + r.width - 1, r.y}, {r.x + r.width - 1, r.y + r.height - 1}, {r.x, r.y + r.height - 1}};
      if (r.width == 1 && r.height == 1) simple = {{r.x, r.y}, {r.x + 1, r.y}, {r.x + 1, r.y + 1}, {r.x, r.y + 1}};
    }
    std::vector<cv::Point2d> poly;
    poly.reserve(simple.size());
    for (const auto& p : simple) poly.emplace_back(p.x * 0.5 - 0.25, p.y * 0.5 - 0.25);  // sub-pixel centre -> pixel units
    out.push_back(std::move(poly));
  }
  return out;
}

}  // namespace mocap::carve

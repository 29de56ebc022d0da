#include "mocap/pipeline/outputs.h"

#include "mocap/atomic_file.h"
#include "mocap/error.h"

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <numbers>

namespace mocap::pipeline {

void write_png(const std::filesystem::path& file, const cv::Mat& image) {
  std::vector<unsigned char> buf;
  if (!cv::imencode(".png", image, buf)) throw Error(fmt::format("{}: cannot encode the picture", file.string()));
  write_text_atomically(file, std::string_view(reinterpret_cast<const char*>(buf.data()), buf.size()));
}

void write_angles_plot(const std::filesystem::path& file, const BodyModel& body,
                       const std::vector<Eigen::VectorXd>& est, const std::vector<Eigen::VectorXd>* truth, double fps) {
  const char* names[4] = {"lelbow_flex", "relbow_flex", "lknee_flex", "rknee_flex"};
  const char* titles[4] = {"left elbow", "right elbow", "left knee", "right knee"};
  const int W = 1200, H = 800, pw = W / 2, ph = H / 2, m = 50;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  const double deg = 180 / std::numbers::pi;
  for (int k = 0; k < 4; ++k) {
    const int d = body.dof_index(names[k]);
    const cv::Rect box((k % 2) * pw + m, (k / 2) * ph + m / 2, pw - m - 20, ph - m - 30);
    cv::rectangle(img, box, {0, 0, 0}, 1);
    cv::putText(img, fmt::format("{} (deg)", titles[k]), {box.x + 5, box.y + 18}, cv::FONT_HERSHEY_SIMPLEX, 0.5,
                {0, 0, 0}, 1, cv::LINE_AA);
    if (d < 0 || est.empty()) continue;
    const Dof& dof = body.dofs()[std::size_t(d)];
    const double lo = dof.min * deg, hi = dof.max * deg;
    const int n = int(est.size());
    auto pt = [&](int f, double v) {
      const double x = n > 1 ? double(f) / (n - 1) : 0.5, y = (v * deg - lo) / std::max(hi - lo, 1e-9);
      return cv::Point(box.x + int(x * box.width), box.y + box.height - int(y * box.height));
    };
    for (double tick = std::ceil(lo / 30) * 30; tick <= hi; tick += 30) {
      const int y = box.y + box.height - int((tick - lo) / std::max(hi - lo, 1e-9) * box.height);
      cv::line(img, {box.x, y}, {box.x + box.width, y}, {225, 225, 225}, 1);
      cv::putText(img, fmt::format("{:.0f}", tick), {box.x - 38, y + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4, {80, 80, 80}, 1,
                  cv::LINE_AA);
    }
    for (int f = 1; f < n; ++f) {
      if (truth && int(truth->size()) == n)
        cv::line(img, pt(f - 1, (*truth)[std::size_t(f - 1)][d]), pt(f, (*truth)[std::size_t(f)][d]), {60, 170, 60}, 2,
                 cv::LINE_AA);
      cv::line(img, pt(f - 1, est[std::size_t(f - 1)][d]), pt(f, est[std::size_t(f)][d]), {200, 80, 30}, 2,
               cv::LINE_AA);
    }
    cv::putText(img, fmt::format("{:.1f} s", n / fps), {box.x + box.width - 50, box.y + box.height + 18},
                cv::FONT_HERSHEY_SIMPLEX, 0.4, {80, 80, 80}, 1, cv::LINE_AA);
  }
  cv::putText(img, truth ? "blue: estimate   green: ground truth" : "blue: estimate", {m, H - 8},
              cv::FONT_HERSHEY_SIMPLEX, 0.5, {0, 0, 0}, 1, cv::LINE_AA);
  write_png(file, img);
}

void write_trajectory_plot(const std::filesystem::path& file, const std::vector<JointPositions>& est,
                           const std::vector<JointPositions>* truth, double fps, const Eigen::Vector3d& vmin,
                           const Eigen::Vector3d& vmax) {
  const int W = 1200, H = 800, m = 50;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  const cv::Scalar black(0, 0, 0), grey(80, 80, 80), light(225, 225, 225), blue(200, 80, 30), green(60, 170, 60);
  auto text = [&](const std::string& t, cv::Point at, double size = 0.45, cv::Scalar c = {0, 0, 0}) {
    cv::putText(img, t, at, cv::FONT_HERSHEY_SIMPLEX, size, c, 1, cv::LINE_AA);
  };
  const bool with_truth = truth && truth->size() == est.size() && !est.empty();
  // The range each axis needs: the volume and every root position (finite ones).
  Eigen::Vector3d lo = vmin, hi = vmax;
  auto widen = [&](const std::vector<JointPositions>& v) {
    for (const auto& j : v)
      if (j[0].allFinite()) {
        lo = lo.cwiseMin(j[0]);
        hi = hi.cwiseMax(j[0]);
      }
  };
  widen(est);
  if (with_truth) widen(*truth);
  // The time plots span the positions alone (at least 0.2 m), so that small motions show.
  Eigen::Vector3d tlo = Eigen::Vector3d::Constant(1e300), thi = Eigen::Vector3d::Constant(-1e300);
  for (const auto* v : {&est, with_truth ? truth : nullptr})
    if (v)
      for (const auto& j : *v)
        if (j[0].allFinite()) {
          tlo = tlo.cwiseMin(j[0]);
          thi = thi.cwiseMax(j[0]);
        }
  // Top view, equal scale on x and y.
  const cv::Rect top(m, m, H - 2 * m - 20, H - 2 * m - 20);
  cv::rectangle(img, top, black, 1);
  text("root, seen from above (m)", {top.x + 5, top.y - 8}, 0.5);
  const double span = std::max({hi.x() - lo.x(), hi.y() - lo.y(), 1e-6}) * 1.05;
  const Eigen::Vector2d mid = (lo + hi).head<2>() / 2;
  auto plan = [&](const Eigen::Vector3d& p) {
    return cv::Point(top.x + int((p.x() - mid.x()) / span * top.width + top.width / 2.0),
                     top.y + int(top.height / 2.0 - (p.y() - mid.y()) / span * top.height));
  };
  const double step = span > 4 ? 1.0 : span > 1.5 ? 0.5 : span > 0.6 ? 0.2 : 0.1;
  for (double g = std::ceil((mid.x() - span / 2) / step) * step; g <= mid.x() + span / 2; g += step) {
    const int x = plan({g, 0, 0}).x;
    cv::line(img, {x, top.y}, {x, top.y + top.height}, light, 1);
    text(fmt::format("{:.1f}", g), {x - 12, top.y + top.height + 16}, 0.4, grey);
  }
  for (double g = std::ceil((mid.y() - span / 2) / step) * step; g <= mid.y() + span / 2; g += step) {
    const int y = plan({0, g, 0}).y;
    cv::line(img, {top.x, y}, {top.x + top.width, y}, light, 1);
    text(fmt::format("{:.1f}", g), {top.x - 40, y + 4}, 0.4, grey);
  }
  cv::rectangle(img, plan({vmin.x(), vmax.y(), 0}), plan({vmax.x(), vmin.y(), 0}), {0, 140, 255}, 1);
  auto path = [&](const std::vector<JointPositions>& v, const cv::Scalar& colour) {
    for (std::size_t f = 1; f < v.size(); ++f)
      if (v[f - 1][0].allFinite() && v[f][0].allFinite())
        cv::line(img, plan(v[f - 1][0]), plan(v[f][0]), colour, 2, cv::LINE_AA);
    if (!v.empty() && v.front()[0].allFinite()) cv::circle(img, plan(v.front()[0]), 5, colour, 2, cv::LINE_AA);
  };
  if (with_truth) path(*truth, green);
  path(est, blue);
  // x, y, z against time.
  const int n = int(est.size());
  const char* axis[3] = {"x", "y", "z"};
  const int px = top.x + top.width + 80, pw = W - px - 20, ph = (H - 2 * m) / 3 - 20;
  for (int a = 0; a < 3; ++a) {
    const cv::Rect box(px, m + a * (ph + 30), pw, ph);
    cv::rectangle(img, box, black, 1);
    text(fmt::format("root {} (m)", axis[a]), {box.x + 5, box.y + 16});
    double l = tlo[a] <= thi[a] ? tlo[a] : lo[a], h = tlo[a] <= thi[a] ? thi[a] : hi[a];
    const double pad = 0.05 * (h - l);
    l -= pad;
    h += pad;
    if (h - l < 0.2) {
      l = (l + h) / 2 - 0.1;
      h = l + 0.2;
    }
    auto pt = [&](int f, double v) {
      const double x = n > 1 ? double(f) / (n - 1) : 0.5;
      return cv::Point(box.x + int(x * box.width), box.y + box.height - int((v - l) / (h - l) * box.height));
    };
    text(fmt::format("{:.2f}", h), {box.x - 48, box.y + 10}, 0.4, grey);
    text(fmt::format("{:.2f}", l), {box.x - 48, box.y + box.height}, 0.4, grey);
    for (int f = 1; f < n; ++f) {
      const auto& e0 = est[std::size_t(f - 1)][0];
      const auto& e1 = est[std::size_t(f)][0];
      if (with_truth) {
        const auto& t0 = (*truth)[std::size_t(f - 1)][0];
        const auto& t1 = (*truth)[std::size_t(f)][0];
        if (t0.allFinite() && t1.allFinite()) cv::line(img, pt(f - 1, t0[a]), pt(f, t1[a]), green, 2, cv::LINE_AA);
      }
      if (e0.allFinite() && e1.allFinite()) cv::line(img, pt(f - 1, e0[a]), pt(f, e1[a]), blue, 2, cv::LINE_AA);
    }
    text(fmt::format("{:.1f} s", n / fps), {box.x + box.width - 50, box.y + box.height + 16}, 0.4, grey);
  }
  text(with_truth ? "blue: estimate   green: ground truth   orange: the capture volume   circle: the first frame"
                  : "blue: estimate   orange: the capture volume   circle: the first frame",
       {m, H - 8}, 0.5);
  write_png(file, img);
}

void write_overlay(const std::filesystem::path& file, const cv::Mat& image, const Camera& cam, const BodyModel& body,
                   const Eigen::VectorXd& pose, double scale) {
  cv::Mat img;
  if (image.channels() == 1) cv::cvtColor(image, img, cv::COLOR_GRAY2BGR);
  else img = image.clone();
  const JointPositions j = body.joint_positions(pose);
  // Bones between the HumanEva joints (indices into kJointNames).
  const int bones[][2] = {{0, 1}, {1, 2}, {1, 3},  {3, 4},   {4, 5},  {1, 6},   {6, 7},
                          {7, 8}, {0, 9}, {9, 10}, {10, 11}, {0, 12}, {12, 13}, {13, 14}};
  auto px = [&](int k) {
    const Eigen::Vector2d p = cam.project(j[std::size_t(k)]);
    return std::isfinite(p.x()) ? cv::Point(int(std::lround(p.x())), int(std::lround(p.y()))) : cv::Point(-1000, -1000);
  };
  for (const auto& b : bones) cv::line(img, px(b[0]), px(b[1]), {0, 200, 255}, 2, cv::LINE_AA);
  for (int k = 0; k < 15; ++k) cv::circle(img, px(k), 3, {0, 0, 255}, cv::FILLED, cv::LINE_AA);
  if (scale > 0 && scale < 1) cv::resize(img, img, {}, scale, scale, cv::INTER_AREA);
  write_png(file, img);
}

}  // namespace mocap::pipeline

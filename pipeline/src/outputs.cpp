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

void write_overlay(const std::filesystem::path& file, const cv::Mat& image, const Camera& cam, const BodyModel& body,
                   const Eigen::VectorXd& pose) {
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
  write_png(file, img);
}

}  // namespace mocap::pipeline

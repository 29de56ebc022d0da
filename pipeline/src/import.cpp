#include "mocap/pipeline/import.h"

#include "mocap/calibration.h"
#include "mocap/error.h"
#include "mocap/pipeline/frames.h"
#include "mocap/pipeline/video.h"

#include <fmt/format.h>
#include <fmt/printf.h>
#include <fmt/ranges.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <unistd.h>

namespace mocap::pipeline {

namespace {

bool sees(const Camera& c, const Eigen::Vector3d& p) {
  if (!(c.to_camera(p).z() > 0.05)) return false;
  const Eigen::Vector2d uv = c.project(p);
  return uv.allFinite() && c.in_image(uv);
}

// A source's camera name: the file's stem, or a pattern's folder when the files are numbers.
std::string source_name(const std::string& source) {
  const std::filesystem::path p(source);
  if (source.find('%') == std::string::npos) return p.stem().string();
  const std::string stem = p.stem().string();
  const std::string before = stem.substr(0, stem.find('%'));
  return before.empty() || std::all_of(before.begin(), before.end(), [](char ch) { return ch == '_' || ch == '-'; })
             ? p.parent_path().filename().string()
             : before;
}

// Frames of an image pattern from 0 on, and the first image.
std::pair<int, cv::Mat> probe_pattern(const std::string& pattern) {
  auto file = [&](int f) { return std::filesystem::path(fmt::sprintf(pattern, f)); };
  if (!std::filesystem::exists(file(0)))
    throw Error(fmt::format("{}: no image for frame 0 ({})", pattern, file(0).string()));
  int n = 0;
  while (std::filesystem::exists(file(n))) ++n;
  return {n, read_image(file(0), 0, 0, true)};
}

// The volume's 12 edges drawn in camera c's picture.
void draw_volume(cv::Mat& picture, const Camera& c, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  auto corner = [&](int k) {
    return Eigen::Vector3d(k & 1 ? hi.x() : lo.x(), k & 2 ? hi.y() : lo.y(), k & 4 ? hi.z() : lo.z());
  };
  for (int a = 0; a < 8; ++a)
    for (int b = a + 1; b < 8; ++b) {
      const int diff = a ^ b;
      if (diff != 1 && diff != 2 && diff != 4) continue;
      std::vector<cv::Point> line;
      for (int s = 0; s <= 24; ++s) {
        const Eigen::Vector3d p = corner(a) + (corner(b) - corner(a)) * (double(s) / 24);
        if (!(c.to_camera(p).z() > 0.05)) continue;
        const Eigen::Vector2d uv = c.project(p);
        if (uv.allFinite() && uv.cwiseAbs().maxCoeff() < 1e5) line.emplace_back(int(uv.x()), int(uv.y()));
      }
      if (line.size() > 1)
        cv::polylines(picture, line, false, (a & 4) && (b & 4) ? cv::Scalar(0, 200, 255) : cv::Scalar(0, 255, 0),
                      std::max(2, picture.cols / 300), cv::LINE_AA);
    }
}

}  // namespace

std::pair<Eigen::Vector3d, Eigen::Vector3d> estimate_volume(const std::vector<Camera>& cams) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = Eigen::Vector3d::Constant(-1e9);
  for (const auto& c : cams) {
    lo = lo.cwiseMin(c.centre());
    hi = hi.cwiseMax(c.centre());
  }
  lo -= Eigen::Vector3d(3, 3, 0);  // cameras look inwards from the room's edge, or out from one spot
  hi += Eigen::Vector3d(3, 3, 0);
  constexpr double kStep = 0.1, kHeight = 2.2, kMaxSide = 4.0;
  auto region = [&](int need) {
    Eigen::Vector3d a = Eigen::Vector3d::Constant(1e9), b = Eigen::Vector3d::Constant(-1e9);
    for (double x = lo.x(); x <= hi.x(); x += kStep)
      for (double y = lo.y(); y <= hi.y(); y += kStep) {
        // A column counts when its foot and its top (a person in it) are both seen.
        int n = 0;
        for (const auto& c : cams) n += sees(c, {x, y, 0.0}) && sees(c, {x, y, 1.8});
        if (n >= need) {
          a = a.cwiseMin(Eigen::Vector3d(x, y, 0));
          b = b.cwiseMax(Eigen::Vector3d(x, y, kHeight));
        }
      }
    return std::pair{a, b};
  };
  auto [a, b] = region(int(cams.size()));
  if (!(b.x() - a.x() >= 1.0 && b.y() - a.y() >= 1.0)) std::tie(a, b) = region(std::min<int>(2, int(cams.size())));
  if (!(b.x() >= a.x()))
    throw Error("no floor region is seen by two cameras (is the world z up? --up y, or give --volume)");
  const Eigen::Vector3d centre = (a + b) / 2;
  for (int k = 0; k < 2; ++k) {
    a[k] = std::max(a[k] - kStep / 2, centre[k] - kMaxSide / 2);
    b[k] = std::min(b[k] + kStep / 2, centre[k] + kMaxSide / 2);
  }
  a.z() = 0;
  b.z() = kHeight;
  return {a, b};
}

ImportSummary import_rig(const ImportOptions& o) {
  if (o.out.empty()) throw Error("give the dataset folder to write (--out)");
  if (o.videos.empty()) throw Error("give each camera's video or image pattern (--video)");
  if (!std::filesystem::exists(o.calibration))
    throw Error(fmt::format("{}: calibration not found", o.calibration.string()));
  if (!is_rig_calibration(o.calibration))
    throw Error(fmt::format("{}: not a rig's calibration (a Qualisys .qca.txt or a Pose2Sim/anipose Calib.toml)",
                            o.calibration.string()));
  if (std::filesystem::exists(o.out) && !o.force)
    throw Error(fmt::format("{}: exists (--force replaces it)", o.out.string()));
  if (!o.frame_offsets.empty() && o.frame_offsets.size() != o.videos.size())
    throw Error(fmt::format("{} frame offsets for {} videos", o.frame_offsets.size(), o.videos.size()));
  std::vector<Camera> rig = read_rig_calibration(o.calibration);
  // The world turned z up: from y up, a quarter turn about x.
  const bool rotated = o.up == 'y';
  if (rotated) {
    Eigen::Matrix3d M;
    M << 1, 0, 0, 0, 0, -1, 0, 1, 0;
    for (auto& c : rig) c.R = c.R * M.transpose();
  } else if (o.up != 'z') {
    throw Error(fmt::format("up axis '{}': give z or y", o.up));
  }
  // Sources to cameras: by name where every source's name is a camera's, else in order.
  std::vector<std::string> names;
  for (const auto& s : o.videos) names.push_back(source_name(s));
  std::vector<int> pick(o.videos.size(), -1);
  bool by_name = true;
  for (std::size_t k = 0; k < names.size(); ++k) {
    for (std::size_t c = 0; c < rig.size(); ++c)
      if (rig[c].name == names[k]) pick[k] = int(c);
    by_name = by_name && pick[k] >= 0;
  }
  if (!by_name) {
    if (o.videos.size() != rig.size()) {
      std::vector<std::string> have;
      for (const auto& c : rig) have.push_back(c.name);
      throw Error(
          fmt::format("{}: {} cameras ({}) for {} videos, whose names match none of them; give one video per "
                      "camera, in the file's order, or name them as the cameras",
                      o.calibration.string(), rig.size(), fmt::join(have, ", "), o.videos.size()));
    }
    for (std::size_t k = 0; k < pick.size(); ++k) pick[k] = int(k);
  }
  ImportSummary sum;
  Dataset ds;
  const std::filesystem::path out = std::filesystem::absolute(o.out).lexically_normal();
  const std::filesystem::path tmp = out.string() + fmt::format(".importing-{}", ::getpid());
  std::filesystem::remove_all(tmp);
  std::filesystem::create_directories(tmp);
  try {
    std::vector<cv::Mat> firsts;
    std::vector<Camera> used;
    int frames = std::numeric_limits<int>::max(), longest = 0;
    for (std::size_t k = 0; k < o.videos.size(); ++k) {
      const std::string& src = o.videos[k];
      const Camera& cal = rig[std::size_t(pick[k])];
      ImportedCamera ic;
      ic.name = by_name ? cal.name : names[k];
      ic.calibration_camera = cal.name;
      ic.source = src;
      DatasetCamera dc;
      dc.camera = cal;
      dc.camera.name = ic.name;
      dc.calibration = rotated ? tmp / "calib" / "Calib.toml" : std::filesystem::absolute(o.calibration);
      if (ic.calibration_camera != ic.name) dc.calibration_camera = ic.calibration_camera;
      dc.frame_offset = o.frame_offsets.empty() ? 0 : o.frame_offsets[k];
      cv::Mat first;
      if (src.find('%') == std::string::npos) {
        VideoReader v(src);
        ic.video = true;
        ic.width = v.width();
        ic.height = v.height();
        ic.fps = v.fps();
        ic.frames = v.frames();
        first = v.read(std::min(dc.frame_offset, v.frames() - 1), true);
        dc.video = std::filesystem::absolute(src);
      } else {
        auto [n, img] = probe_pattern(src);
        ic.frames = n;
        ic.width = img.cols;
        ic.height = img.rows;
        first = img;
        dc.images = std::filesystem::absolute(src).string();
        if (dc.frame_offset != 0) throw Error(fmt::format("{}: frame offsets are for videos", src));
      }
      if (ic.fps > 0) {
        if (sum.fps == 0) sum.fps = ic.fps;
        else if (std::abs(ic.fps - sum.fps) > 1e-3 * sum.fps)
          throw Error(fmt::format("{} runs at {:g} fps, {} at {:g}: the videos must share one rate", src, ic.fps,
                                  o.videos[0], sum.fps));
      }
      Camera seen = dc.camera;
      const std::string warning = fit_camera_to_video(seen, ic.width, ic.height, src);
      if (!warning.empty()) sum.warnings.push_back(warning);
      if (dc.frame_offset >= ic.frames)
        throw Error(fmt::format("{}: frame offset {} is past its {} frames", src, dc.frame_offset, ic.frames));
      frames = std::min(frames, ic.frames - dc.frame_offset);
      longest = std::max(longest, ic.frames - dc.frame_offset);
      used.push_back(seen);
      firsts.push_back(first);
      ds.cameras.push_back(std::move(dc));
      sum.cameras.push_back(ic);
    }
    if (sum.fps == 0) sum.fps = 25;  // image files only: no container says it
    if (longest != frames)
      sum.warnings.push_back(fmt::format("the cameras have {} to {} frames: the dataset takes the {} they all have",
                                         frames, longest, frames));
    if (o.frames > 0) {
      if (o.frames > frames) throw Error(fmt::format("{} frames asked for, the cameras have {}", o.frames, frames));
      frames = o.frames;
    }
    sum.frames = frames;
    if (o.volume_min && o.volume_max) {
      sum.volume_min = *o.volume_min;
      sum.volume_max = *o.volume_max;
      if (!((sum.volume_max - sum.volume_min).minCoeff() > 0))
        throw Error("--volume: the maximum must exceed the minimum on every axis");
    } else {
      std::tie(sum.volume_min, sum.volume_max) = estimate_volume(used);
      sum.volume_estimated = true;
    }
    for (const auto& c : used) {
      int seen = 0, total = 0;
      for (int i = 0; i <= 10; ++i)
        for (int j = 0; j <= 10; ++j)
          for (int k = 0; k <= 10; ++k, ++total)
            seen +=
                sees(c, sum.volume_min + (sum.volume_max - sum.volume_min).cwiseProduct(Eigen::Vector3d(i, j, k) / 10));
      sum.cameras_seeing_volume.push_back(int(std::lround(100.0 * seen / total)));
    }
    if (rotated) {
      std::filesystem::create_directories(tmp / "calib");
      write_pose2sim_calibration(rig, tmp / "calib" / "Calib.toml");
    }
    ds.name = out.filename().string();
    ds.fps = sum.fps;
    ds.frames = frames;
    ds.volume_min = sum.volume_min;
    ds.volume_max = sum.volume_max;
    ds.voxel_size = o.voxel_size;
    ds.save(tmp, fmt::format("Written by mocap-import from {}.\nThe volume {}; edit it here, or "
                             "mocap-import --volume.",
                             o.calibration.string(),
                             sum.volume_estimated ? "was estimated from the cameras (what they see above the floor)"
                                                  : "was given"));
    // rig.png: each camera's first frame, the volume in it, side by side.
    std::vector<cv::Mat> tiles;
    for (std::size_t k = 0; k < used.size(); ++k) {
      cv::Mat pic = firsts[k].clone();
      if (pic.channels() == 1) cv::cvtColor(pic, pic, cv::COLOR_GRAY2BGR);
      draw_volume(pic, used[k], sum.volume_min, sum.volume_max);
      const double s = 480.0 / pic.rows;
      cv::resize(pic, pic, {}, s, s, cv::INTER_AREA);
      cv::putText(pic, fmt::format("{} ({}%)", sum.cameras[k].name, sum.cameras_seeing_volume[k]), {8, 24},
                  cv::FONT_HERSHEY_SIMPLEX, 0.7, cv::Scalar(255, 255, 255), 2, cv::LINE_AA);
      tiles.push_back(pic);
    }
    cv::Mat rig_png;
    cv::hconcat(tiles, rig_png);
    if (!cv::imwrite((tmp / "rig.png").string(), rig_png))
      throw Error(fmt::format("{}: cannot write", (tmp / "rig.png").string()));
    if (std::filesystem::exists(out)) std::filesystem::remove_all(out);
    std::filesystem::rename(tmp, out);
  } catch (...) {
    std::error_code ignored;
    std::filesystem::remove_all(tmp, ignored);
    throw;
  }
  (void)Dataset::load(out);  // what mocap-run will read
  return sum;
}

}  // namespace mocap::pipeline

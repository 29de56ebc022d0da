#include "mocap/dataset.h"

#include "mocap/atomic_file.h"
#include "mocap/bodytrack.h"
#include "mocap/calibration.h"
#include "mocap/config.h"
#include "mocap/error.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <numbers>
#include <sstream>

namespace mocap {

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

void check_pattern(const Config& c, std::string_view key, const std::string& p) {
  int fields = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p[i] != '%') continue;
    if (i + 1 < p.size() && p[i + 1] == '%') {
      ++i;
      continue;
    }
    std::size_t j = i + 1;
    while (j < p.size() && (std::isdigit(static_cast<unsigned char>(p[j])) || p[j] == '0')) ++j;
    if (j >= p.size() || p[j] != 'd') c.fail(key, fmt::format("'{}': only %d fields (like %04d) are allowed", p));
    ++fields;
    i = j;
  }
  if (fields != 1) c.fail(key, fmt::format("'{}' must hold exactly one %d field for the frame number", p));
}

std::vector<std::vector<std::string>> read_csv(const std::filesystem::path& file, std::vector<int>* lines) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw Error(fmt::format("{}: cannot open the CSV file (missing or unreadable)", file.string()));
  std::vector<std::vector<std::string>> rows;
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) {
      const auto b = cell.find_first_not_of(" \t"), e = cell.find_last_not_of(" \t");
      cells.push_back(b == std::string::npos ? "" : cell.substr(b, e - b + 1));
    }
    rows.push_back(std::move(cells));
    if (lines) lines->push_back(n);
  }
  if (rows.empty()) throw Error(fmt::format("{}: the CSV file is empty", file.string()));
  return rows;
}

double cell_number(const std::filesystem::path& f, int line, const std::string& col, const std::string& s) {
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (s.empty() || end != s.c_str() + s.size())
    throw Error(fmt::format("{}:{}: column '{}': '{}' is not a number", f.string(), line, col, s));
  if (!std::isfinite(v)) throw Error(fmt::format("{}:{}: column '{}': '{}' is not finite", f.string(), line, col, s));
  return v;
}

}  // namespace

std::string frame_file(const std::string& pattern, int index) {
  const auto pos = pattern.find('%');
  if (pos == std::string::npos) return pattern;
  std::size_t end = pos + 1;
  while (end < pattern.size() && pattern[end] != 'd') ++end;
  const std::string spec = pattern.substr(pos, end - pos + 1);
  char buf[64];
  std::snprintf(buf, sizeof buf, spec.c_str(), index);
  return pattern.substr(0, pos) + buf + pattern.substr(end + 1);
}

Dataset Dataset::load(const std::filesystem::path& dir) {
  const auto file = dir / "dataset.toml";
  if (!std::filesystem::is_directory(dir)) throw Error(fmt::format("{}: dataset folder not found", dir.string()));
  if (!std::filesystem::exists(file) && std::filesystem::is_directory(dir / "CALIB") &&
      std::filesystem::is_directory(dir / "CAM1"))
    return read_bodytrack(dir);
  const Config c = Config::load(file);
  Dataset d;
  d.dir = dir;
  d.name = c.get<std::string>("name", dir.filename().string());
  d.fps = c.get_in_range("fps", 25.0, 0.1, 10000.0);
  if (!c.has("frames")) c.fail("frames", "is required (the number of frames)");
  d.frames = int(c.get_in_range("frames", std::int64_t(1), 1, 10'000'000));
  d.first_frame = int(c.get_in_range("first_frame", std::int64_t(0), 0, 1'000'000'000));
  const Config vol = c.table("volume");
  d.volume_min = vol.require<Eigen::Vector3d>("min");
  d.volume_max = vol.require<Eigen::Vector3d>("max");
  if (!((d.volume_max - d.volume_min).minCoeff() > 0))
    vol.fail("max", "the volume must have positive size on every axis");
  d.voxel_size = vol.get_in_range("voxel_size", 0.02, 0.001, 1.0);
  const auto cams = c.tables("camera");
  if (cams.empty()) c.fail("camera", "a dataset needs at least one [[camera]]");
  for (const auto& cc : cams) {
    DatasetCamera dc;
    const auto cal = cc.require_path("calibration");
    dc.calibration = cal;
    dc.cal_unit_scale = cc.get_in_range("cal_unit_scale", 0.001, 1e-6, 1e3);
    // A rig's calibration file (Qualisys, Pose2Sim): the camera of that name, or of
    // calibration_camera where the names differ.
    const std::string own = cc.get<std::string>("name", "");
    dc.calibration_camera = cc.get<std::string>("calibration_camera", "");
    if (cc.has("extrinsics")) {
      // cv::calibrateCamera's intrinsics, and the camera's pose in a second file.
      dc.extrinsics = cc.require_path("extrinsics");
      if (!dc.calibration_camera.empty()) cc.fail("calibration_camera", "the calibration file holds one camera only");
      bool rig = false;
      try {
        rig = is_rig_calibration(cal);
        if (!rig) dc.camera = read_opencv_camera(cal, dc.extrinsics);
      } catch (const Error& e) {
        // The message names the file at fault, intrinsics or extrinsics.
        cc.fail("extrinsics", e.what());
      }
      if (rig) cc.fail("extrinsics", "is for a single camera's OpenCV intrinsics file, not a rig's calibration");
    } else {
      try {
        if (is_rig_calibration(cal)) {
          const std::string pick = dc.calibration_camera.empty() ? own : dc.calibration_camera;
          if (pick.empty())
            throw Error("a calibration of several cameras: give the camera a name or calibration_camera");
          dc.camera = read_rig_camera(cal, pick);
        } else {
          if (!dc.calibration_camera.empty())
            cc.fail("calibration_camera", "the calibration file holds one camera only");
          dc.camera = read_camera(cal, dc.cal_unit_scale);
        }
      } catch (const Error& e) {
        cc.fail("calibration", e.what());
      }
    }
    dc.camera.name = cc.get<std::string>("name", cal.stem().string());
    dc.size_given = cc.has("width") || cc.has("height");
    const int w = int(cc.get_in_range("width", std::int64_t(dc.camera.width), 1, 100000));
    const int h = int(cc.get_in_range("height", std::int64_t(dc.camera.height), 1, 100000));
    if ((dc.camera.width && dc.camera.width != w) || (dc.camera.height && dc.camera.height != h))
      cc.fail("width", fmt::format("image size {}x{} differs from the calibration's {}x{}", w, h, dc.camera.width,
                                   dc.camera.height));
    dc.camera.width = w;
    dc.camera.height = h;
    if (cc.has("images")) {
      dc.images = cc.require<std::string>("images");
      check_pattern(cc, "images", *dc.images);
    }
    if (cc.has("masks")) {
      dc.masks = cc.require<std::string>("masks");
      check_pattern(cc, "masks", *dc.masks);
    }
    if (cc.has("video")) {
      if (dc.images) cc.fail("video", "give a camera images or a video, not both");
      dc.video = cc.require_path("video");
      if (!std::filesystem::is_regular_file(*dc.video))
        cc.fail("video", fmt::format("'{}' not found", dc.video->string()));
    }
    dc.frame_offset = int(cc.get_in_range("frame_offset", std::int64_t(0), 0, 100'000'000));
    if (dc.frame_offset > 0 && !dc.video) cc.fail("frame_offset", "is for a camera with a video");
    if (!dc.images && !dc.masks && !dc.video) cc.fail("masks", "a camera needs images, a video or masks");
    for (const auto& b : cc.get<std::vector<std::string>>("background", {})) {
      const auto p = dir / b;
      if (!std::filesystem::exists(p))
        cc.fail("background", fmt::format("background frame '{}' not found", p.string()));
      dc.background.push_back(p);
    }
    d.cameras.push_back(std::move(dc));
  }
  for (const auto& oc : c.tables("occluder")) {
    DatasetOccluder o;
    o.mesh = oc.require_path("mesh");
    if (!std::filesystem::exists(o.mesh)) oc.fail("mesh", fmt::format("'{}' not found", o.mesh.string()));
    o.unit_scale = oc.get_in_range("unit_scale", 1.0, 1e-6, 1e3);
    d.occluders.push_back(o);
  }
  auto optional_file = [&](const Config& t, std::string_view key) -> std::optional<std::filesystem::path> {
    if (!t.has(key)) return std::nullopt;
    const auto p = t.require_path(key);
    if (!std::filesystem::exists(p)) t.fail(key, fmt::format("'{}' not found", p.string()));
    return p;
  };
  d.body = optional_file(c, "body");
  d.initial_pose = optional_file(c, "initial_pose");
  const Config gt = c.table("ground_truth");
  d.joints = optional_file(gt, "joints");
  d.angles = optional_file(gt, "angles");
  c.check_unused();
  return d;
}

namespace {

// A TOML basic string: quotes, backslashes and control characters escaped.
std::string toml_string(std::string_view s) {
  std::string out = "\"";
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (c == '"' || c == '\\') {
      out += '\\';
      out += ch;
    } else if (c < 0x20 || c == 0x7f) {
      out += fmt::format("\\u{:04X}", unsigned(c));
    } else {
      out += ch;
    }
  }
  return out + "\"";
}

// A number as TOML reads it back exactly: the shortest form that round-trips, always a float.
std::string toml_float(double v) {
  std::string s = fmt::format("{}", v);
  if (s.find_first_of(".eE") == std::string::npos && s.find_first_of("in") == std::string::npos) s += ".0";
  return s;
}

std::string toml_vec(const Eigen::Vector3d& v) {
  return fmt::format("[{}, {}, {}]", toml_float(v.x()), toml_float(v.y()), toml_float(v.z()));
}

}  // namespace

void Dataset::save(const std::filesystem::path& to, const std::string& comment) const {
  // A path as dataset.toml holds it: relative to the folder where it lies inside it.
  const std::filesystem::path base = std::filesystem::absolute(to).lexically_normal();
  auto rel = [&](const std::filesystem::path& p) {
    const std::filesystem::path a = std::filesystem::absolute(p).lexically_normal();
    const std::filesystem::path r = a.lexically_relative(base);
    return toml_string((r.empty() || *r.begin() == "..") ? a.string() : r.generic_string());
  };
  std::string t;
  std::istringstream lines(comment);
  for (std::string line; std::getline(lines, line);) t += "# " + line + "\n";
  t += fmt::format("name = {}\nfps = {}\nframes = {}\n", toml_string(name), toml_float(fps), frames);
  if (first_frame != 0) t += fmt::format("first_frame = {}\n", first_frame);
  if (body) t += fmt::format("body = {}\n", rel(*body));
  if (initial_pose) t += fmt::format("initial_pose = {}\n", rel(*initial_pose));
  t += fmt::format("\n[volume]\nmin = {}\nmax = {}\nvoxel_size = {}\n", toml_vec(volume_min), toml_vec(volume_max),
                   toml_float(voxel_size));
  if (joints || angles) {
    t += "\n[ground_truth]\n";
    if (joints) t += fmt::format("joints = {}\n", rel(*joints));
    if (angles) t += fmt::format("angles = {}\n", rel(*angles));
  }
  for (const auto& c : cameras) {
    if (c.calibration.empty())
      throw Error(fmt::format("{}: camera '{}' has no calibration file to name", (to / "dataset.toml").string(),
                              c.camera.name));
    t += fmt::format("\n[[camera]]\nname = {}\ncalibration = {}\n", toml_string(c.camera.name), rel(c.calibration));
    if (!c.calibration_camera.empty()) t += fmt::format("calibration_camera = {}\n", toml_string(c.calibration_camera));
    if (!c.extrinsics.empty()) t += fmt::format("extrinsics = {}\n", rel(c.extrinsics));
    if (c.cal_unit_scale != 0.001) t += fmt::format("cal_unit_scale = {}\n", toml_float(c.cal_unit_scale));
    if (c.size_given) t += fmt::format("width = {}\nheight = {}\n", c.camera.width, c.camera.height);
    if (c.masks) t += fmt::format("masks = {}\n", toml_string(*c.masks));
    if (c.images) t += fmt::format("images = {}\n", toml_string(*c.images));
    if (c.video) t += fmt::format("video = {}\n", rel(*c.video));
    if (c.frame_offset != 0) t += fmt::format("frame_offset = {}\n", c.frame_offset);
    if (!c.background.empty()) {
      std::vector<std::string> files;
      for (const auto& b : c.background) files.push_back(rel(b));
      t += fmt::format("background = [{}]\n", fmt::join(files, ", "));
    }
  }
  for (const auto& o : occluders)
    t += fmt::format("\n[[occluder]]\nmesh = {}\nunit_scale = {}\n", rel(o.mesh), toml_float(o.unit_scale));
  std::error_code ec;
  std::filesystem::create_directories(to, ec);
  if (ec) throw Error(fmt::format("{}: cannot create the dataset folder: {}", to.string(), ec.message()));
  write_text_atomically(to / "dataset.toml", t);
}

std::vector<Camera> Dataset::camera_models() const {
  std::vector<Camera> out;
  for (const auto& c : cameras) out.push_back(c.camera);
  return out;
}

std::filesystem::path Dataset::image_path(int camera, int frame) const {
  const auto& c = cameras.at(std::size_t(camera));
  return c.images ? dir / frame_file(*c.images, first_frame + frame) : std::filesystem::path();
}

std::filesystem::path Dataset::mask_path(int camera, int frame) const {
  const auto& c = cameras.at(std::size_t(camera));
  return c.masks ? dir / frame_file(*c.masks, first_frame + frame) : std::filesystem::path();
}

std::vector<JointPositions> read_joints_csv(const std::filesystem::path& file, int expected_frames) {
  std::vector<int> lines;
  const auto rows = read_csv(file, &lines);
  const auto& header = rows[0];
  std::vector<int> col(45, -1);
  for (std::size_t h = 0; h < header.size(); ++h)
    for (std::size_t j = 0; j < kJointNames.size(); ++j)
      for (int a = 0; a < 3; ++a)
        if (header[h] == fmt::format("{}_{}", kJointNames[j], "xyz"[a])) col[j * 3 + std::size_t(a)] = int(h);
  for (std::size_t k = 0; k < col.size(); ++k)
    if (col[k] < 0)
      throw Error(fmt::format("{}:{}: the header lacks column '{}_{}'", file.string(), lines[0], kJointNames[k / 3],
                              "xyz"[k % 3]));
  std::vector<JointPositions> out;
  for (std::size_t r = 1; r < rows.size(); ++r) {
    if (rows[r].size() != header.size())
      throw Error(
          fmt::format("{}:{}: {} values, the header has {}", file.string(), lines[r], rows[r].size(), header.size()));
    JointPositions p;
    for (std::size_t j = 0; j < 15; ++j)
      for (int a = 0; a < 3; ++a) {
        const int h = col[j * 3 + std::size_t(a)];
        p[j][a] = cell_number(file, lines[r], header[std::size_t(h)], rows[r][std::size_t(h)]) / 1000.0;
      }
    out.push_back(p);
  }
  if (expected_frames >= 0 && int(out.size()) != expected_frames)
    throw Error(fmt::format("{}: {} frames of joints, the dataset has {}", file.string(), out.size(), expected_frames));
  return out;
}

void write_joints_csv(const std::filesystem::path& file, const std::vector<JointPositions>& joints) {
  std::string s = "frame";
  for (const auto n : kJointNames) s += fmt::format(",{0}_x,{0}_y,{0}_z", n);
  s += '\n';
  for (std::size_t f = 0; f < joints.size(); ++f) {
    s += std::to_string(f);
    for (const auto& p : joints[f]) s += fmt::format(",{:.3f},{:.3f},{:.3f}", p.x() * 1000, p.y() * 1000, p.z() * 1000);
    s += '\n';
  }
  write_text_atomically(file, s);
}

std::vector<Eigen::VectorXd> read_poses_csv(const std::filesystem::path& file, const BodyModel& body,
                                            int expected_rows) {
  std::vector<int> lines;
  const auto rows = read_csv(file, &lines);
  const auto& header = rows[0];
  std::vector<int> col(std::size_t(body.dof_count()), -1);
  for (std::size_t h = 0; h < header.size(); ++h) {
    const int d = body.dof_index(header[h]);
    if (d >= 0) col[std::size_t(d)] = int(h);
    else if (header[h] != "frame")
      throw Error(
          fmt::format("{}:{}: column '{}' is not a DoF of body '{}'", file.string(), lines[0], header[h], body.name()));
  }
  for (int d = 0; d < body.dof_count(); ++d)
    if (col[std::size_t(d)] < 0)
      throw Error(
          fmt::format("{}:{}: the header lacks DoF '{}'", file.string(), lines[0], body.dofs()[std::size_t(d)].name));
  std::vector<Eigen::VectorXd> out;
  for (std::size_t r = 1; r < rows.size(); ++r) {
    if (rows[r].size() != header.size())
      throw Error(
          fmt::format("{}:{}: {} values, the header has {}", file.string(), lines[r], rows[r].size(), header.size()));
    Eigen::VectorXd q(body.dof_count());
    for (int d = 0; d < body.dof_count(); ++d) {
      const int h = col[std::size_t(d)];
      const double unit = body.dofs()[std::size_t(d)].rotational() ? kDeg : 1.0;
      q[d] = cell_number(file, lines[r], header[std::size_t(h)], rows[r][std::size_t(h)]) * unit;
    }
    out.push_back(q);
  }
  if (expected_rows >= 0 && int(out.size()) != expected_rows)
    throw Error(fmt::format("{}: {} rows of poses, expected {}", file.string(), out.size(), expected_rows));
  return out;
}

void write_poses_csv(const std::filesystem::path& file, const BodyModel& body,
                     const std::vector<Eigen::VectorXd>& poses) {
  std::string s = "frame";
  for (const auto& d : body.dofs()) s += "," + d.name;
  s += '\n';
  for (std::size_t f = 0; f < poses.size(); ++f) {
    s += std::to_string(f);
    for (int d = 0; d < body.dof_count(); ++d) {
      const double unit = body.dofs()[std::size_t(d)].rotational() ? 1.0 / kDeg : 1.0;
      s += fmt::format(",{:.6f}", poses[f][d] * unit);
    }
    s += '\n';
  }
  write_text_atomically(file, s);
}

}  // namespace mocap

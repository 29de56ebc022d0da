#include "mocap/dataset.h"

#include "mocap/atomic_file.h"
#include "mocap/config.h"
#include "mocap/error.h"

#include <fmt/format.h>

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

namespace {

// Width and height from a BMP's BITMAPINFOHEADER.
std::pair<int, int> bmp_size(const std::filesystem::path& f) {
  std::ifstream in(f, std::ios::binary);
  unsigned char h[26] = {};
  if (!in.read(reinterpret_cast<char*>(h), 26) || h[0] != 'B' || h[1] != 'M')
    throw Error(fmt::format("{}: not a BMP image", f.string()));
  auto i32 = [&](int at) { return std::int32_t(h[at] | (h[at + 1] << 8) | (h[at + 2] << 16) | (std::uint32_t(h[at + 3]) << 24)); };
  const int w = i32(18), hgt = std::abs(i32(22));
  if (w <= 0 || hgt <= 0 || w > 100000 || hgt > 100000) throw Error(fmt::format("{}: bad BMP size {} x {}", f.string(), w, hgt));
  return {w, hgt};
}

}  // namespace

Dataset Dataset::load_bodytrack(const std::filesystem::path& dir) {
  Dataset d;
  d.dir = dir;
  d.layout = "bodytrack";
  d.name = dir.filename().string();
  d.fps = 25;
  for (int c = 1;; ++c) {
    const auto cal = dir / "CALIB" / fmt::format("Camera{}.cal", c);
    if (!std::filesystem::exists(cal)) break;
    DatasetCamera dc;
    const auto first = dir / fmt::format("CAM{}", c) / "image0000.bmp";
    if (!std::filesystem::exists(first))
      throw Error(fmt::format("{}: camera {} has a calibration but no first image {}", dir.string(), c, first.string()));
    const auto [w, h] = bmp_size(first);
    dc.camera = read_bouguet_cal(cal, 0.001, w, h);
    dc.camera.name = fmt::format("CAM{}", c);
    dc.images = fmt::format("CAM{}/image%04d.bmp", c);
    if (std::filesystem::is_directory(dir / fmt::format("FG{}", c))) dc.masks = fmt::format("FG{}/image%04d.bmp", c);
    d.cameras.push_back(std::move(dc));
  }
  if (d.cameras.empty()) throw Error(fmt::format("{}: no CALIB/Camera1.cal (not a bodytrack folder)", dir.string()));
  while (std::filesystem::exists(dir / "CAM1" / fmt::format("image{:04d}.bmp", d.frames))) ++d.frames;
  Eigen::Vector3d lo = d.cameras[0].camera.centre(), hi = lo;
  for (const auto& c : d.cameras) {
    lo = lo.cwiseMin(c.camera.centre());
    hi = hi.cwiseMax(c.camera.centre());
  }
  d.volume_min = {lo.x() + 0.5, lo.y() + 0.5, 0.0};
  d.volume_max = {hi.x() - 0.5, hi.y() - 0.5, 2.1};
  if (!((d.volume_max - d.volume_min).minCoeff() > 0))
    throw Error(fmt::format("{}: the cameras are too close together to bound a capture volume", dir.string()));
  if (std::filesystem::exists(dir / "BodyShapeParameters.txt")) d.body_shape = dir / "BodyShapeParameters.txt";
  return d;
}

BodyScales bodytrack_body_scales(const std::filesystem::path& f, const BodyModel& body) {
  std::ifstream in(f);
  if (!in) throw Error(fmt::format("{}: cannot read the body shape file", f.string()));
  std::vector<double> v;
  std::string tok;
  int line = 0;
  for (std::string l; std::getline(in, l);) {
    ++line;
    std::istringstream ls(l);
    while (ls >> tok) {
      char* end = nullptr;
      const double x = std::strtod(tok.c_str(), &end);
      if (end != tok.c_str() + tok.size() || !std::isfinite(x))
        throw Error(fmt::format("{}:{}: '{}' is not a number", f.string(), line, tok));
      v.push_back(x);
    }
  }
  if (v.size() != 58)
    throw Error(fmt::format("{}: {} numbers, a bodytrack body shape file has 58 (40 radii and scales, 18 lengths)",
                            f.string(), v.size()));
  const double* L = v.data() + 40;  // lengths, mm
  for (const int i : {0, 1, 2, 3, 5, 6, 7, 9, 10, 11, 13, 14, 15, 17})
    if (!(L[i] > 0)) throw Error(fmt::format("{}: length {} is {} (must be positive)", f.string(), i, L[i]));
  BodyScales s = BodyScales::ones(body.link_count());
  auto link = [&](const char* n) { return body.link_index(n); };
  auto site = [&](const char* n) {
    for (std::size_t j = 0; j < kJointNames.size(); ++j)
      if (kJointNames[j] == n) return int(j);
    return -1;
  };
  auto scale_offset = [&](const char* n, int axis, double target_m) {
    const int l = link(n);
    if (l < 0) return;
    const double now = std::abs(body.links()[std::size_t(l)].offset[axis]);
    if (now > 1e-9) s.offset[std::size_t(l)][axis] = target_m / now;
  };
  auto scale_site = [&](const char* n, double target_m) {
    const int j = site(n);
    const double now = body.joints()[std::size_t(j)].at.norm();
    if (now > 1e-9) s.site[std::size_t(j)] *= target_m / now;
  };
  const double mm = 0.001;
  // The torso from the hips' line to the neck: the hips' drop, the torso's offset and the thorax.
  const int thigh = link("l_thigh"), torso = link("torso");
  if (thigh >= 0 && torso >= 0) {
    const double hips = -body.links()[std::size_t(thigh)].offset.z(), base = body.links()[std::size_t(torso)].offset.z();
    const double now = hips + base + body.joints()[1].at.z();
    const double k = L[0] * mm / now;
    for (const char* n : {"head", "l_upperarm", "r_upperarm"})
      if (link(n) >= 0) s.offset[std::size_t(link(n))].z() = k;
    s.offset[std::size_t(torso)].z() = k;
    s.site[1].z() = k;
    for (const char* n : {"l_thigh", "r_thigh"})
      if (link(n) >= 0) s.offset[std::size_t(link(n))].z() = k;
  }
  const double hip = (L[1] + L[5]) / 2 * mm, thigh_len = (L[2] + L[6]) / 2 * mm, shin = (L[3] + L[7]) / 2 * mm;
  const double shoulder = (L[9] + L[13]) / 2 * mm, upper = (L[10] + L[14]) / 2 * mm, fore = (L[11] + L[15]) / 2 * mm;
  for (const char* n : {"l_thigh", "r_thigh"}) scale_offset(n, 0, hip);
  for (const char* n : {"l_shin", "r_shin"}) scale_offset(n, 2, thigh_len);
  for (const char* n : {"lankle", "rankle"}) scale_site(n, shin);
  for (const char* n : {"l_upperarm", "r_upperarm"}) scale_offset(n, 0, shoulder);
  for (const char* n : {"l_forearm", "r_forearm"}) scale_offset(n, 2, upper);
  for (const char* n : {"lwrist", "rwrist"}) scale_site(n, fore);
  scale_site("head", L[17] * mm);
  // Girth: each part's mean radius (the mean of its two end radii times its cross-section
  // scales) over the mean cross semi-axis of the link's shape.
  const double* R = v.data();
  auto girth = [&](const char* n, std::initializer_list<int> parts) {
    const int l = link(n);
    if (l < 0 || !body.links()[std::size_t(l)].shape) return;
    double r = 0;
    for (const int p : parts) r += (R[4 * p] + R[4 * p + 1]) / 2 * (R[4 * p + 2] + R[4 * p + 3]) / 2 * mm / double(parts.size());
    const auto& a = body.links()[std::size_t(l)].shape->semi_axes;
    if (r > 0) s.girth[std::size_t(l)] = r / ((a.x() + a.y()) / 2);
  };
  girth("pelvis", {0});
  girth("torso", {0});
  girth("l_thigh", {1, 3});
  girth("r_thigh", {1, 3});
  girth("l_shin", {2, 4});
  girth("r_shin", {2, 4});
  girth("l_upperarm", {5, 7});
  girth("r_upperarm", {5, 7});
  girth("l_forearm", {6, 8});
  girth("r_forearm", {6, 8});
  girth("head", {9});
  return s;
}

BodyModel bodytrack_body(const std::filesystem::path& shape_file, const BodyModel& body) {
  BodyModel b = body.with_scales(bodytrack_body_scales(shape_file, body),
                                 fmt::format("{} with the proportions of {}", body.name(), shape_file.string()));
  for (const char* n : {"pelvis", "torso", "head", "l_upperarm", "r_upperarm", "l_forearm", "r_forearm", "l_thigh", "r_thigh",
                        "l_shin", "r_shin"})
    if (const int l = b.link_index(n); l >= 0 && b.links()[std::size_t(l)].shape)
      b = b.with_shape_exponents(l, 0.4, b.links()[std::size_t(l)].shape->e2);
  return b;
}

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
    return load_bodytrack(dir);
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
  if (!((d.volume_max - d.volume_min).minCoeff() > 0)) vol.fail("max", "the volume must have positive size on every axis");
  d.voxel_size = vol.get_in_range("voxel_size", 0.02, 0.001, 1.0);
  const auto cams = c.tables("camera");
  if (cams.empty()) c.fail("camera", "a dataset needs at least one [[camera]]");
  for (const auto& cc : cams) {
    DatasetCamera dc;
    const auto cal = cc.require_path("calibration");
    try {
      dc.camera = read_camera(cal, cc.get_in_range("cal_unit_scale", 0.001, 1e-6, 1e3));
    } catch (const Error& e) {
      cc.fail("calibration", e.what());
    }
    dc.camera.name = cc.get<std::string>("name", cal.stem().string());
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
    if (!dc.images && !dc.masks) cc.fail("masks", "a camera needs images or masks (or both)");
    for (const auto& b : cc.get<std::vector<std::string>>("background", {})) {
      const auto p = dir / b;
      if (!std::filesystem::exists(p)) cc.fail("background", fmt::format("background frame '{}' not found", p.string()));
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
      throw Error(fmt::format("{}:{}: the header lacks column '{}_{}'", file.string(), lines[0], kJointNames[k / 3], "xyz"[k % 3]));
  std::vector<JointPositions> out;
  for (std::size_t r = 1; r < rows.size(); ++r) {
    if (rows[r].size() != header.size())
      throw Error(fmt::format("{}:{}: {} values, the header has {}", file.string(), lines[r], rows[r].size(), header.size()));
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

std::vector<Eigen::VectorXd> read_poses_csv(const std::filesystem::path& file, const BodyModel& body, int expected_rows) {
  std::vector<int> lines;
  const auto rows = read_csv(file, &lines);
  const auto& header = rows[0];
  std::vector<int> col(std::size_t(body.dof_count()), -1);
  for (std::size_t h = 0; h < header.size(); ++h) {
    const int d = body.dof_index(header[h]);
    if (d >= 0) col[std::size_t(d)] = int(h);
    else if (header[h] != "frame")
      throw Error(fmt::format("{}:{}: column '{}' is not a DoF of body '{}'", file.string(), lines[0], header[h], body.name()));
  }
  for (int d = 0; d < body.dof_count(); ++d)
    if (col[std::size_t(d)] < 0)
      throw Error(fmt::format("{}:{}: the header lacks DoF '{}'", file.string(), lines[0], body.dofs()[std::size_t(d)].name));
  std::vector<Eigen::VectorXd> out;
  for (std::size_t r = 1; r < rows.size(); ++r) {
    if (rows[r].size() != header.size())
      throw Error(fmt::format("{}:{}: {} values, the header has {}", file.string(), lines[r], rows[r].size(), header.size()));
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

void write_poses_csv(const std::filesystem::path& file, const BodyModel& body, const std::vector<Eigen::VectorXd>& poses) {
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

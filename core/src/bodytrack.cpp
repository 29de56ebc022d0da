// PARSEC bodytrack's layout, read as a mocap Dataset, and its body shape file.
#include "mocap/bodytrack.h"

#include "mocap/error.h"

#include <fmt/format.h>

#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>

namespace mocap {

namespace {

// Width and height from a BMP's BITMAPINFOHEADER.
std::pair<int, int> bmp_size(const std::filesystem::path& f) {
  std::ifstream in(f, std::ios::binary);
  unsigned char h[26] = {};
  if (!in.read(reinterpret_cast<char*>(h), 26) || h[0] != 'B' || h[1] != 'M')
    throw Error(fmt::format("{}: not a BMP image", f.string()));
  auto i32 = [&](int at) {
    return std::int32_t(h[at] | (h[at + 1] << 8) | (h[at + 2] << 16) | (std::uint32_t(h[at + 3]) << 24));
  };
  const int w = i32(18), hgt = std::abs(i32(22));
  if (w <= 0 || hgt <= 0 || w > 100000 || hgt > 100000)
    throw Error(fmt::format("{}: bad BMP size {} x {}", f.string(), w, hgt));
  return {w, hgt};
}

}  // namespace

Dataset read_bodytrack(const std::filesystem::path& dir) {
  Dataset d;
  d.dir = dir;
  d.name = dir.filename().string();
  d.fps = 25;
  for (int c = 1;; ++c) {
    const auto cal = dir / "CALIB" / fmt::format("Camera{}.cal", c);
    if (!std::filesystem::exists(cal)) break;
    DatasetCamera dc;
    const auto first = dir / fmt::format("CAM{}", c) / "image0000.bmp";
    if (!std::filesystem::exists(first))
      throw Error(
          fmt::format("{}: camera {} has a calibration but no first image {}", dir.string(), c, first.string()));
    const auto [w, h] = bmp_size(first);
    dc.calibration = cal;
    dc.size_given = true;  // a .cal holds no image size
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
    const double hips = -body.links()[std::size_t(thigh)].offset.z(),
                 base = body.links()[std::size_t(torso)].offset.z();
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
    for (const int p : parts)
      r += (R[4 * p] + R[4 * p + 1]) / 2 * (R[4 * p + 2] + R[4 * p + 3]) / 2 * mm / double(parts.size());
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
  for (const char* n : {"pelvis", "torso", "head", "l_upperarm", "r_upperarm", "l_forearm", "r_forearm", "l_thigh",
                        "r_thigh", "l_shin", "r_shin"})
    if (const int l = b.link_index(n); l >= 0 && b.links()[std::size_t(l)].shape)
      b = b.with_shape_exponents(l, 0.4, b.links()[std::size_t(l)].shape->e2);
  return b;
}

}  // namespace mocap

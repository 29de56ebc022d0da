#include "mocap/calibration.h"

#include "mocap/atomic_file.h"
#include "mocap/error.h"

#include <Eigen/Geometry>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <toml++/toml.h>

#include <charconv>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

namespace mocap {

namespace {

std::string slurp(const std::filesystem::path& file, std::size_t limit = std::size_t(64) << 20) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw Error(fmt::format("{}: cannot open the calibration file (missing or unreadable)", file.string()));
  std::string s;
  char buf[65536];
  while (in.read(buf, sizeof buf) || in.gcount() > 0) {
    s.append(buf, std::size_t(in.gcount()));
    if (s.size() > limit) throw Error(fmt::format("{}: larger than 64 MiB, not a calibration", file.string()));
  }
  return s;
}

// ---- Qualisys .qca.txt ------------------------------------------------------------------------

// The attributes of one XML start tag (name="value" or name='value'), no entities needed here.
using Attributes = std::map<std::string, std::string, std::less<>>;

Attributes attributes(std::string_view tag) {
  Attributes out;
  std::size_t i = tag.find_first_of(" \t\r\n");
  while (i != std::string_view::npos && i < tag.size()) {
    while (i < tag.size() && std::isspace(static_cast<unsigned char>(tag[i]))) ++i;
    const std::size_t eq = tag.find('=', i);
    if (eq == std::string_view::npos) break;
    std::string key(tag.substr(i, eq - i));
    while (!key.empty() && std::isspace(static_cast<unsigned char>(key.back()))) key.pop_back();
    std::size_t q = eq + 1;
    while (q < tag.size() && std::isspace(static_cast<unsigned char>(tag[q]))) ++q;
    if (q >= tag.size() || (tag[q] != '"' && tag[q] != '\'')) break;
    const std::size_t end = tag.find(tag[q], q + 1);
    if (end == std::string_view::npos) break;
    out[key] = std::string(tag.substr(q + 1, end - q - 1));
    i = end + 1;
  }
  return out;
}

// The first start tag <name ...> in [from, to), or npos.
std::string_view find_tag(std::string_view text, std::string_view name) {
  for (std::size_t at = text.find('<'); at != std::string_view::npos; at = text.find('<', at + 1)) {
    if (text.compare(at + 1, name.size(), name) != 0) continue;
    const std::size_t after = at + 1 + name.size();
    if (after < text.size() && !std::isspace(static_cast<unsigned char>(text[after])) && text[after] != '/' &&
        text[after] != '>')
      continue;
    const std::size_t close = text.find('>', at);
    if (close == std::string_view::npos) return {};
    return text.substr(at, close - at + 1);
  }
  return {};
}

double number(const Attributes& a, std::string_view key, const std::string& where) {
  const auto it = a.find(key);
  if (it == a.end()) throw Error(fmt::format("{}: attribute '{}' is missing", where, key));
  const std::string& s = it->second;
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (s.empty() || end != s.c_str() + s.size() || !std::isfinite(v))
    throw Error(fmt::format("{}: attribute '{}' is '{}', not a number", where, key, s));
  return v;
}

std::vector<Camera> read_qca(const std::filesystem::path& file, const std::string& text) {
  std::vector<Camera> out;
  std::string_view rest(text);
  for (;;) {
    const std::size_t at = rest.find("<camera ");
    if (at == std::string_view::npos) break;
    std::size_t end = rest.find("</camera>", at);
    if (end == std::string_view::npos) throw Error(fmt::format("{}: a <camera> element is not closed", file.string()));
    const std::string_view element = rest.substr(at, end - at);
    rest = rest.substr(end + 9);
    const Attributes cam = attributes(element.substr(0, element.find('>') + 1));
    Camera c;
    c.name = cam.count("serial") ? cam.at("serial") : fmt::format("camera{}", out.size() + 1);
    const std::string where = fmt::format("{}: camera '{}'", file.string(), c.name);
    const std::string_view tr = find_tag(element, "transform"), in = find_tag(element, "intrinsic"),
                           fov = find_tag(element, "fov_video");
    if (tr.empty() || in.empty() || fov.empty())
      throw Error(fmt::format("{}: needs <transform>, <intrinsic> and <fov_video>", where));
    const Attributes t = attributes(tr), k = attributes(in), f = attributes(fov);
    Eigen::Matrix3d r;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) r(i, j) = number(t, fmt::format("r{}{}", i + 1, j + 1), where + " <transform>");
    const Eigen::Vector3d centre(number(t, "x", where) / 1000, number(t, "y", where) / 1000,
                                 number(t, "z", where) / 1000);
    c.R = Eigen::Vector3d(1, -1, -1).asDiagonal() * r;
    c.T = -c.R * centre;
    const double left = number(f, "left", where + " <fov_video>"), top = number(f, "top", where + " <fov_video>");
    const double right = number(f, "right", where + " <fov_video>"),
                 bottom = number(f, "bottom", where + " <fov_video>");
    if (!(right > left && bottom > top && right - left < 100000 && bottom - top < 100000))
      throw Error(fmt::format("{} <fov_video>: {}..{} x {}..{} is not an image", where, left, right, top, bottom));
    c.width = int(right - left) + 1;
    c.height = int(bottom - top) + 1;
    const std::string wi = where + " <intrinsic>";
    c.fx = number(k, "focalLengthU", wi) / 64;
    c.fy = number(k, "focalLengthV", wi) / 64;
    c.cx = number(k, "centerPointU", wi) / 64 - left;
    c.cy = number(k, "centerPointV", wi) / 64 - top;
    c.skew = k.count("skew") ? number(k, "skew", wi) / 64 / std::max(c.fx, 1e-300) : 0.0;
    c.kc = {number(k, "radialDistortion1", wi), number(k, "radialDistortion2", wi),
            number(k, "tangentalDistortion1", wi), number(k, "tangentalDistortion2", wi),
            k.count("radialDistortion3") ? number(k, "radialDistortion3", wi) : 0.0};
    c.validate(where);
    out.push_back(std::move(c));
  }
  if (out.empty()) throw Error(fmt::format("{}: a Qualisys calibration without any <camera>", file.string()));
  return out;
}

// ---- Pose2Sim / anipose Calib.toml ------------------------------------------------------------

std::vector<double> numbers(const toml::node* n, const std::string& where, std::string_view key) {
  std::vector<double> out;
  const auto* a = n ? n->as_array() : nullptr;
  if (!a) throw Error(fmt::format("{}: '{}' is missing or not an array", where, key));
  for (const auto& e : *a) {
    if (const auto* sub = e.as_array()) {
      for (const auto& x : *sub) {
        const auto v = x.value<double>();
        if (!v || !std::isfinite(*v))
          throw Error(fmt::format("{}: '{}' holds a value that is not a number", where, key));
        out.push_back(*v);
      }
    } else {
      const auto v = e.value<double>();
      if (!v || !std::isfinite(*v)) throw Error(fmt::format("{}: '{}' holds a value that is not a number", where, key));
      out.push_back(*v);
    }
  }
  return out;
}

std::vector<Camera> read_pose2sim(const std::filesystem::path& file, const std::string& text) {
  toml::table root;
  try {
    root = toml::parse(text, file.string());
  } catch (const toml::parse_error& e) {
    const auto& b = e.source().begin;
    throw Error(fmt::format("{}:{}:{}: {}", file.string(), b.line, b.column, e.description()));
  }
  std::vector<Camera> out;
  for (const auto& [key, node] : root) {
    const auto* t = node.as_table();
    if (!t || key.str() == "metadata") continue;
    Camera c;
    c.name = t->get("name") && t->get("name")->value<std::string>() ? *t->get("name")->value<std::string>()
                                                                    : std::string(key.str());
    const std::string where = fmt::format("{}: [{}]", file.string(), key.str());
    c.fisheye = false;
    if (const auto* fe = t->get("fisheye")) {
      if (!fe->is_boolean()) throw Error(fmt::format("{}: 'fisheye' must be true or false", where));
      c.fisheye = fe->value<bool>().value_or(false);
    }
    const auto size = numbers(t->get("size"), where, "size");
    const auto m = numbers(t->get("matrix"), where, "matrix");
    const auto d = numbers(t->get("distortions"), where, "distortions");
    const auto rv = numbers(t->get("rotation"), where, "rotation");
    const auto tv = numbers(t->get("translation"), where, "translation");
    if (size.size() != 2 || !(size[0] >= 1 && size[1] >= 1 && size[0] < 100000 && size[1] < 100000))
      throw Error(fmt::format("{}: 'size' must be [width, height] in pixels", where));
    if (m.size() != 9) throw Error(fmt::format("{}: 'matrix' must be 3x3, has {} numbers", where, m.size()));
    if (c.fisheye && d.size() != 4)
      throw Error(
          fmt::format("{}: a fisheye camera's 'distortions' must have 4 terms (k1 k2 k3 k4), has {}", where, d.size()));
    if (d.size() != 4 && d.size() != 5 && d.size() != 8 && d.size() != 12 && d.size() != 14)
      throw Error(
          fmt::format("{}: 'distortions' must have 4, 5, 8, 12 or 14 terms (OpenCV's k1 k2 p1 p2 [k3 [k4 k5 "
                      "k6 [s1 s2 s3 s4 [tx ty]]]]), has {}",
                      where, d.size()));
    if (rv.size() != 3) throw Error(fmt::format("{}: 'rotation' must be a Rodrigues vector of 3 numbers", where));
    if (tv.size() != 3) throw Error(fmt::format("{}: 'translation' must have 3 numbers (metres)", where));
    c.width = int(std::lround(size[0]));
    c.height = int(std::lround(size[1]));
    c.fx = m[0];
    c.fy = m[4];
    c.cx = m[2];
    c.cy = m[5];
    c.skew = m[0] != 0 ? m[1] / m[0] : 0;
    c.kc = {};
    for (std::size_t i = 0; i < d.size(); ++i) c.kc[i] = d[i];
    const Eigen::Vector3d w(rv[0], rv[1], rv[2]);
    c.R = w.norm() > 0 ? Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix() : Eigen::Matrix3d::Identity();
    c.T = Eigen::Vector3d(tv[0], tv[1], tv[2]);
    c.validate(where);
    out.push_back(std::move(c));
  }
  if (out.empty()) throw Error(fmt::format("{}: a Calib.toml without any camera table", file.string()));
  return out;
}

enum class Kind { None, Qualisys, Pose2Sim, EasyMocapIntri, EasyMocapExtri };

// A top-level YAML key of the form `prefix<name>:` at the start of a line.
bool has_yaml_key(const std::string& text, const std::string& prefix) {
  for (std::size_t at = text.find(prefix); at != std::string::npos; at = text.find(prefix, at + 1))
    if (at == 0 || text[at - 1] == '\n') return true;
  return false;
}

Kind kind_of(const std::string& text) {
  const std::size_t start = text.find_first_not_of(" \t\r\n\xEF\xBB\xBF");
  if (start != std::string::npos && text.compare(start, 1, "<") == 0 &&
      text.find("<calibration") != std::string::npos && text.find("<camera") != std::string::npos)
    return Kind::Qualisys;
  if (text.find("matrix") != std::string::npos && text.find("rotation") != std::string::npos &&
      text.find("translation") != std::string::npos && text.find("distortions") != std::string::npos &&
      text.find('[') != std::string::npos && text.find('<') == std::string::npos)
    return Kind::Pose2Sim;
  if (text.rfind("%YAML", 0) == 0 && has_yaml_key(text, "names:")) {
    if (has_yaml_key(text, "K_") && has_yaml_key(text, "dist_")) return Kind::EasyMocapIntri;
    if (has_yaml_key(text, "T_") && (has_yaml_key(text, "Rot_") || has_yaml_key(text, "R_")))
      return Kind::EasyMocapExtri;
  }
  return Kind::None;
}

}  // namespace

bool is_rig_calibration(const std::filesystem::path& file) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec)) return false;
  try {
    return kind_of(slurp(file)) != Kind::None;
  } catch (const Error&) {
    return false;
  }
}

std::vector<Camera> read_rig_calibration(const std::filesystem::path& file) {
  const std::string text = slurp(file);
  switch (kind_of(text)) {
    case Kind::Qualisys:
      return read_qca(file, text);
    case Kind::Pose2Sim:
      return read_pose2sim(file, text);
    case Kind::EasyMocapIntri:
    case Kind::EasyMocapExtri: {
      // The other file of the pair is beside this one: intri <-> extri in its name.
      const bool intri = kind_of(text) == Kind::EasyMocapIntri;
      std::string other = file.filename().string();
      const std::string from = intri ? "intri" : "extri", to = intri ? "extri" : "intri";
      const std::size_t at = other.find(from);
      if (at == std::string::npos)
        throw Error(fmt::format("{}: an EasyMocap {}.yml, but its name has no '{}' to find its {}.yml by",
                                file.string(), from, from, to));
      other.replace(at, from.size(), to);
      const auto pair = file.parent_path() / other;
      if (!std::filesystem::exists(pair))
        throw Error(fmt::format("{}: its EasyMocap partner {} is missing", file.string(), pair.string()));
      return intri ? read_easymocap_calibration(file, pair) : read_easymocap_calibration(pair, file);
    }
    case Kind::None:
      break;
  }
  throw Error(
      fmt::format("{}: not a multi-camera calibration mocap knows (Qualisys .qca.txt, Pose2Sim/anipose Calib.toml, "
                  "EasyMocap intri.yml/extri.yml)",
                  file.string()));
}

Camera read_rig_camera(const std::filesystem::path& file, const std::string& name) {
  const auto all = read_rig_calibration(file);
  std::vector<std::string> names;
  for (const auto& c : all) {
    if (c.name == name) return c;
    names.push_back(c.name);
  }
  throw Error(fmt::format("{}: no camera '{}' in it (it has: {}); name one with calibration_camera", file.string(),
                          name, fmt::join(names, ", ")));
}

namespace {

// The camera's distortion terms as Pose2Sim writes them: 4 for fisheye, else at least 5.
toml::array distortions(const Camera& c) {
  toml::array a;
  const int terms = c.fisheye ? 4 : std::max(5, c.distortion_terms());
  for (int i = 0; i < terms; ++i) a.push_back(c.kc[std::size_t(i)]);
  return a;
}

}  // namespace

void write_pose2sim_calibration(const std::vector<Camera>& cameras, const std::filesystem::path& file) {
  toml::table root;
  int k = 0;
  for (const auto& c : cameras) {
    const Eigen::AngleAxisd aa(c.R);
    const Eigen::Vector3d w = aa.angle() * aa.axis();
    toml::table t{{"name", c.name},
                  {"size", toml::array{c.width, c.height}},
                  {"matrix", toml::array{toml::array{c.fx, c.fx * c.skew, c.cx}, toml::array{0.0, c.fy, c.cy},
                                         toml::array{0.0, 0.0, 1.0}}},
                  {"distortions", distortions(c)},
                  {"rotation", toml::array{w.x(), w.y(), w.z()}},
                  {"translation", toml::array{c.T.x(), c.T.y(), c.T.z()}},
                  {"fisheye", c.fisheye}};
    root.insert(fmt::format("cam_{}", ++k), std::move(t));
  }
  root.insert("metadata", toml::table{{"adjusted", false}, {"error", 0.0}});
  std::ostringstream s;
  s << root << "\n";
  write_text_atomically(file, s.str());
}

}  // namespace mocap

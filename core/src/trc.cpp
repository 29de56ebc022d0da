#include "mocap/trc.h"

#include "mocap/atomic_file.h"
#include "mocap/error.h"

#include <fmt/format.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

namespace mocap {

namespace {

std::vector<std::string> split_tabs(const std::string& line) {
  std::vector<std::string> f;
  std::string cur;
  for (const char c : line) {
    if (c == '\t') {
      f.push_back(cur);
      cur.clear();
    } else if (c != '\r') {
      cur += c;
    }
  }
  f.push_back(cur);
  return f;
}

std::string trim(const std::string& s) {
  const auto a = s.find_first_not_of(" \t\r"), b = s.find_last_not_of(" \t\r");
  return a == std::string::npos ? std::string() : s.substr(a, b - a + 1);
}

double number(const std::string& field, const std::string& source, int line, const char* what) {
  const std::string t = trim(field);
  char* end = nullptr;
  const double v = std::strtod(t.c_str(), &end);
  if (t.empty() || end != t.c_str() + t.size() || !std::isfinite(v))
    throw Error(fmt::format("{}:{}: {} '{}' is not a number", source, line, what, t.substr(0, 40)));
  return v;
}

// A count or index: a whole number in [0, limit].
int whole(const std::string& field, const std::string& source, int line, const char* what, double limit) {
  const double v = number(field, source, line, what);
  if (!(v >= 0 && v <= limit) || v != std::floor(v))
    throw Error(fmt::format("{}:{}: {} {} is not a whole number from 0 to {}", source, line, what, v, limit));
  return int(v);
}

}  // namespace

int TrcData::marker_index(const std::string& name) const {
  for (std::size_t i = 0; i < markers.size(); ++i)
    if (markers[i] == name) return int(i);
  return -1;
}

TrcData parse_trc(const std::string& text, const std::string& source) {
  std::istringstream in(text);
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  if (lines.size() < 5 || lines[0].rfind("PathFileType", 0) != 0)
    throw Error(
        fmt::format("{}: not a TRC file (it must start with a PathFileType line and four more header lines)", source));
  const auto keys = split_tabs(lines[1]), vals = split_tabs(lines[2]);
  TrcData d;
  int frames = -1, markers = -1;
  for (std::size_t i = 0; i < keys.size() && i < vals.size(); ++i) {
    const std::string k = trim(keys[i]);
    if (k == "DataRate") d.data_rate = number(vals[i], source, 3, "DataRate");
    if (k == "NumFrames") frames = whole(vals[i], source, 3, "NumFrames", 1e7);
    if (k == "NumMarkers") markers = whole(vals[i], source, 3, "NumMarkers", 1e5);
    if (k == "Units") d.units = trim(vals[i]);
  }
  if (frames < 0 || markers < 0 || !(d.data_rate > 0))
    throw Error(fmt::format("{}:2: the header needs DataRate, NumFrames and NumMarkers", source));
  // Line 4: Frame#, Time, then each marker's name followed by two empty cells.
  const auto names = split_tabs(lines[3]);
  for (std::size_t i = 2; i < names.size(); ++i)
    if (!trim(names[i]).empty()) d.markers.push_back(trim(names[i]));
  if (int(d.markers.size()) != markers)
    throw Error(fmt::format("{}:4: {} marker names, the header says NumMarkers {}", source, d.markers.size(), markers));
  // Data from the first non-empty line after the X1 Y1 Z1 line.
  std::size_t first = 5;
  while (first < lines.size() && trim(lines[first]).empty()) ++first;
  std::vector<std::vector<double>> rows;
  for (std::size_t li = first; li < lines.size(); ++li) {
    if (trim(lines[li]).empty()) continue;
    const auto f = split_tabs(lines[li]);
    const int line = int(li) + 1;
    if (f.size() < 2) throw Error(fmt::format("{}:{}: a data row needs a frame number and a time", source, line));
    d.frame_numbers.push_back(whole(f[0], source, line, "frame number", 1e9));
    d.times.push_back(number(f[1], source, line, "time"));
    std::vector<double> r(std::size_t(3 * markers), NAN);
    for (std::size_t c = std::size_t(2 + 3 * markers); c < f.size(); ++c)  // trailing empty cells are common
      if (!trim(f[c]).empty())
        throw Error(fmt::format("{}:{}: more than the {} values of {} markers", source, line, 3 * markers, markers));
    for (std::size_t c = 2; c < f.size() && c < std::size_t(2 + 3 * markers); ++c)
      if (!trim(f[c]).empty()) r[c - 2] = number(f[c], source, line, "coordinate");  // empty: marker missing
    rows.push_back(std::move(r));
  }
  if (int(rows.size()) != frames)
    throw Error(
        fmt::format("{}: {} data rows, the header says NumFrames {} (truncated?)", source, rows.size(), frames));
  d.values.resize(Eigen::Index(rows.size()), 3 * markers);
  for (std::size_t i = 0; i < rows.size(); ++i)
    for (int c = 0; c < 3 * markers; ++c) d.values(Eigen::Index(i), c) = rows[i][std::size_t(c)];
  return d;
}

TrcData read_trc(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw Error(fmt::format("{}: cannot be read", file.string()));
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_trc(ss.str(), file.string());
}

void write_joints_trc(const std::filesystem::path& file, const std::vector<JointPositions>& joints, double fps) {
  if (!(fps > 0)) throw Error(fmt::format("{}: frame rate must be positive", file.string()));
  const std::size_t n = joints.size(), m = kJointNames.size();
  std::string out = fmt::format("PathFileType\t4\t(X/Y/Z)\t{}\n", file.filename().string());
  out += "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n";
  out += fmt::format("{:.2f}\t{:.2f}\t{}\t{}\tmm\t{:.2f}\t1\t{}\n", fps, fps, n, m, fps, n);
  out += "Frame#\tTime";
  for (const auto name : kJointNames) out += fmt::format("\t{}\t\t", name);
  out += "\n\t";
  for (std::size_t j = 1; j <= m; ++j) out += fmt::format("\tX{0}\tY{0}\tZ{0}", j);
  out += "\n\n";
  for (std::size_t f = 0; f < n; ++f) {
    out += fmt::format("{}\t{:.6f}", f + 1, double(f) / fps);
    for (const Eigen::Vector3d& p : joints[f])
      out += fmt::format("\t{:.4f}\t{:.4f}\t{:.4f}", 1000 * p.x(), 1000 * p.z(), -1000 * p.y());
    out += '\n';
  }
  write_text_atomically(file, out);
}

}  // namespace mocap

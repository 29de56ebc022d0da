#include "mocap/bvh.h"

#include "mocap/error.h"

#include <Eigen/Geometry>
#include <fmt/format.h>

#include <cctype>
#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>

namespace mocap {

namespace {

struct Token {
  std::string text;
  int line;
};

class Lexer {
 public:
  Lexer(const std::string& text, std::string source) : text_(text), source_(std::move(source)) {}
  bool done() {
    skip();
    return pos_ >= text_.size();
  }
  Token next(const char* expecting) {
    skip();
    if (pos_ >= text_.size()) fail(line_, fmt::format("the file ends where {} was expected (truncated?)", expecting));
    const std::size_t start = pos_;
    while (pos_ < text_.size() && !std::isspace(static_cast<unsigned char>(text_[pos_]))) ++pos_;
    return {text_.substr(start, pos_ - start), line_};
  }
  void expect(const char* word) {
    const Token t = next(fmt::format("'{}'", word).c_str());
    if (t.text != word) fail(t.line, fmt::format("expected '{}', found '{}'", word, t.text));
  }
  double number(const char* what) {
    const Token t = next(what);
    char* end = nullptr;
    const double v = std::strtod(t.text.c_str(), &end);
    if (end != t.text.c_str() + t.text.size()) fail(t.line, fmt::format("expected {}, found '{}'", what, t.text));
    if (!std::isfinite(v)) fail(t.line, fmt::format("{} is not finite ('{}')", what, t.text));
    return v;
  }
  int line() const { return line_; }
  [[noreturn]] void fail(int line, const std::string& what) const {
    throw Error(fmt::format("{}:{}: {}", source_, line, what));
  }
  // The rest of the current line (for "Frame Time:" and names with spaces).
  std::string rest_of_line() {
    while (pos_ < text_.size() && (text_[pos_] == ' ' || text_[pos_] == '\t')) ++pos_;
    const std::size_t start = pos_;
    while (pos_ < text_.size() && text_[pos_] != '\n' && text_[pos_] != '\r') ++pos_;
    return text_.substr(start, pos_ - start);
  }

 private:
  void skip() {
    while (pos_ < text_.size() && std::isspace(static_cast<unsigned char>(text_[pos_]))) {
      if (text_[pos_] == '\n') ++line_;
      ++pos_;
    }
  }
  const std::string& text_;
  std::string source_;
  std::size_t pos_ = 0;
  int line_ = 1;
};

BvhChannel channel_of(const Lexer& lx, const Token& t) {
  static const std::pair<const char*, BvhChannel> names[] = {
      {"Xposition", BvhChannel::Xposition}, {"Yposition", BvhChannel::Yposition}, {"Zposition", BvhChannel::Zposition},
      {"Xrotation", BvhChannel::Xrotation}, {"Yrotation", BvhChannel::Yrotation}, {"Zrotation", BvhChannel::Zrotation}};
  for (const auto& [n, c] : names)
    if (t.text == n) return c;
  lx.fail(t.line, fmt::format("unknown channel name '{}' (expected X/Y/Z position or rotation)", t.text));
}

void parse_joint(Lexer& lx, BvhMotion& m, int parent, const std::string& name, int line, double scale) {
  BvhJoint j;
  j.name = name;
  j.parent = parent;
  const int self = int(m.joints.size());
  lx.expect("{");
  lx.expect("OFFSET");
  for (int a = 0; a < 3; ++a) j.offset[a] = lx.number("an OFFSET value") * scale;
  Token t = lx.next("CHANNELS, JOINT, End Site or '}'");
  if (t.text == "CHANNELS") {
    const Token count = lx.next("a channel count");
    char* end = nullptr;
    const long n = std::strtol(count.text.c_str(), &end, 10);
    if (end != count.text.c_str() + count.text.size() || n < 0 || n > 6)
      lx.fail(count.line, fmt::format("channel count must be 0 to 6, found '{}'", count.text));
    for (long k = 0; k < n; ++k) {
      const Token c = lx.next("a channel name");
      if (c.text == "JOINT" || c.text == "End" || c.text == "}")
        lx.fail(count.line, fmt::format("joint '{}' declares {} channels but lists {}", name, n, k));
      j.channels.push_back(channel_of(lx, c));
    }
    t = lx.next("JOINT, End Site or '}'");
  }
  j.first_channel = m.channel_count;
  m.channel_count += int(j.channels.size());
  m.joints.push_back(j);
  (void)line;
  while (t.text != "}") {
    if (t.text == "JOINT") {
      const std::string child = lx.rest_of_line();
      if (child.empty()) lx.fail(t.line, "JOINT without a name");
      parse_joint(lx, m, self, child, t.line, scale);
    } else if (t.text == "End") {
      lx.expect("Site");
      BvhJoint e;
      e.name = name + "_end";
      e.parent = self;
      e.end_site = true;
      e.first_channel = m.channel_count;
      lx.expect("{");
      lx.expect("OFFSET");
      for (int a = 0; a < 3; ++a) e.offset[a] = lx.number("an End Site OFFSET value") * scale;
      lx.expect("}");
      m.joints.push_back(e);
    } else {
      lx.fail(t.line, fmt::format("unexpected '{}' in joint '{}'", t.text, name));
    }
    t = lx.next("JOINT, End Site or '}'");
  }
}

Eigen::Matrix3d axis(BvhChannel c, double degrees) {
  const double a = degrees * std::numbers::pi / 180.0;
  const Eigen::Vector3d ax = c == BvhChannel::Xrotation   ? Eigen::Vector3d::UnitX()
                             : c == BvhChannel::Yrotation ? Eigen::Vector3d::UnitY()
                                                          : Eigen::Vector3d::UnitZ();
  return Eigen::AngleAxisd(a, ax).toRotationMatrix();
}

}  // namespace

BvhMotion parse_bvh(const std::string& text, const std::string& source, const BvhReadOptions& o) {
  if (!(o.unit_scale > 0)) throw Error(fmt::format("{}: unit scale must be positive", source));
  BvhMotion m;
  m.source = source;
  Lexer lx(text, source);
  lx.expect("HIERARCHY");
  const Token root = lx.next("ROOT");
  if (root.text != "ROOT") lx.fail(root.line, fmt::format("expected 'ROOT', found '{}'", root.text));
  const std::string name = lx.rest_of_line();
  if (name.empty()) lx.fail(root.line, "ROOT without a name");
  parse_joint(lx, m, -1, name, root.line, o.unit_scale);
  lx.expect("MOTION");
  lx.expect("Frames:");
  const Token fc = lx.next("the frame count");
  char* end = nullptr;
  const long frames = std::strtol(fc.text.c_str(), &end, 10);
  if (end != fc.text.c_str() + fc.text.size())
    lx.fail(fc.line, fmt::format("frame count '{}' is not a whole number", fc.text));
  if (frames < 0) lx.fail(fc.line, fmt::format("negative frame count {}", frames));
  if (frames > 10'000'000) lx.fail(fc.line, fmt::format("frame count {} is implausibly large", frames));
  lx.expect("Frame");
  lx.expect("Time:");
  const double ft = lx.number("the frame time");
  if (!(ft > 0)) lx.fail(lx.line(), fmt::format("frame time must be positive, found {}", ft));
  m.frame_time = o.frame_time ? *o.frame_time : ft;
  if (!(m.frame_time > 0)) throw Error(fmt::format("{}: frame time override must be positive", source));
  Eigen::MatrixXd values(frames, m.channel_count);
  for (long f = 0; f < frames; ++f)
    for (int c = 0; c < m.channel_count; ++c) {
      if (lx.done())
        lx.fail(lx.line(), fmt::format("the motion ends in frame {} of {} (value {} of {}): truncated", f + 1, frames,
                                       c + 1, m.channel_count));
      values(f, c) = lx.number("a channel value");
    }
  if (!lx.done()) {
    const Token extra = lx.next("the end");
    lx.fail(extra.line,
            fmt::format("more values than {} frames of {} channels (found '{}')", frames, m.channel_count, extra.text));
  }
  // Position channels carry lengths: scale them like the offsets.
  for (const auto& j : m.joints)
    for (std::size_t k = 0; k < j.channels.size(); ++k)
      if (j.channels[k] == BvhChannel::Xposition || j.channels[k] == BvhChannel::Yposition ||
          j.channels[k] == BvhChannel::Zposition)
        values.col(j.first_channel + int(k)) *= o.unit_scale;
  if (o.skip_tpose && frames > 1) {
    // A converter's synthetic T-pose: whole-number angles, and far from the frame after it.
    bool whole = true;
    double jump = 0;
    for (const auto& j : m.joints)
      for (std::size_t k = 0; k < j.channels.size(); ++k)
        if (j.channels[k] >= BvhChannel::Xrotation) {
          const double a = values(0, j.first_channel + int(k)), b = values(1, j.first_channel + int(k));
          whole = whole && a == std::round(a);
          jump = std::max(jump, std::abs(a - b));
        }
    if (whole && jump > 10.0) {
      values = values.bottomRows(frames - 1).eval();
      m.skipped_tpose = true;
    }
  }
  m.values = std::move(values);
  return m;
}

BvhMotion read_bvh(const std::filesystem::path& file, const BvhReadOptions& options) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw Error(fmt::format("{}: cannot open the BVH file (missing or unreadable)", file.string()));
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_bvh(ss.str(), file.string(), options);
}

int BvhMotion::joint_index(const std::string& name) const {
  for (std::size_t i = 0; i < joints.size(); ++i)
    if (joints[i].name == name) return int(i);
  return -1;
}

std::vector<Eigen::Matrix3d> BvhMotion::rotations(int frame) const {
  if (frame < 0 || frame >= frames()) throw Error(fmt::format("{}: frame {} of {}", source, frame, frames()));
  std::vector<Eigen::Matrix3d> R(joints.size());
  for (std::size_t i = 0; i < joints.size(); ++i) {
    const BvhJoint& j = joints[i];
    Eigen::Matrix3d local = Eigen::Matrix3d::Identity();
    for (std::size_t k = 0; k < j.channels.size(); ++k)
      if (j.channels[k] >= BvhChannel::Xrotation)
        local = local * axis(j.channels[k], values(frame, j.first_channel + int(k)));
    R[i] = j.parent < 0 ? local : R[std::size_t(j.parent)] * local;
  }
  return R;
}

std::vector<Eigen::Vector3d> BvhMotion::positions(int frame) const {
  const auto R = rotations(frame);
  std::vector<Eigen::Vector3d> p(joints.size());
  for (std::size_t i = 0; i < joints.size(); ++i) {
    const BvhJoint& j = joints[i];
    Eigen::Vector3d t = j.offset;
    for (std::size_t k = 0; k < j.channels.size(); ++k) {
      const double v = values(frame, j.first_channel + int(k));
      if (j.channels[k] == BvhChannel::Xposition) t.x() += v;
      if (j.channels[k] == BvhChannel::Yposition) t.y() += v;
      if (j.channels[k] == BvhChannel::Zposition) t.z() += v;
    }
    p[i] = j.parent < 0 ? t : p[std::size_t(j.parent)] + R[std::size_t(j.parent)] * t;
  }
  return p;
}

}  // namespace mocap

// Calibration file readers: Bouguet .cal (HumanEva-I, PARSEC bodytrack) and OpenCV FileStorage.
#include "mocap/camera.h"
#include "mocap/calibration.h"
#include "mocap/error.h"

#include <Eigen/Geometry>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <opencv2/core.hpp>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <fstream>
#include <string>
#include <vector>

namespace mocap {

namespace {

struct Number {
  double value;
  int line;
};

std::vector<Number> read_numbers(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw Error(fmt::format("{}: cannot open the calibration file (missing or unreadable)", file.string()));
  std::vector<Number> out;
  std::string line;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    std::size_t i = 0;
    while (i < line.size()) {
      while (i < line.size() && (std::isspace(static_cast<unsigned char>(line[i])) || line[i] == ',')) ++i;
      if (i >= line.size()) break;
      std::size_t j = i;
      while (j < line.size() && !std::isspace(static_cast<unsigned char>(line[j])) && line[j] != ',') ++j;
      std::string tok = line.substr(i, j - i);
      double v = 0;
      // strtod accepts what Bouguet's toolbox writes (e.g. "1.2e+003").
      char* end = nullptr;
      v = std::strtod(tok.c_str(), &end);
      if (end != tok.c_str() + tok.size() || tok.empty())
        throw Error(fmt::format("{}:{}: '{}' is not a number", file.string(), lineno, tok));
      if (!std::isfinite(v)) throw Error(fmt::format("{}:{}: '{}' is not a finite number", file.string(), lineno, tok));
      out.push_back({v, lineno});
      i = j;
    }
  }
  if (in.bad()) throw Error(fmt::format("{}: read error", file.string()));
  return out;
}

}  // namespace

Camera read_bouguet_cal(const std::filesystem::path& file, double unit_scale, int width, int height) {
  const auto nums = read_numbers(file);
  if (nums.size() != 22 && nums.size() != 25)
    throw Error(fmt::format(
        "{}: a Bouguet .cal file holds 22 numbers (HumanEva-I) or 25 (bodytrack, with the Rodrigues vector); "
        "this one holds {}",
        file.string(), nums.size()));
  auto v = [&](int i) { return nums[static_cast<std::size_t>(i)].value; };
  Camera c;
  c.name = file.stem().string();
  c.width = width;
  c.height = height;
  c.fx = v(0);
  c.fy = v(1);
  c.cx = v(2);
  c.cy = v(3);
  c.skew = v(4);
  for (int k = 0; k < 5; ++k) c.kc[static_cast<std::size_t>(k)] = v(5 + k);
  for (int r = 0; r < 3; ++r)
    for (int col = 0; col < 3; ++col) c.R(r, col) = v(10 + 3 * r + col);
  c.T = Eigen::Vector3d(v(19), v(20), v(21)) * unit_scale;
  c.validate(file.string());
  if (nums.size() == 25) {
    const Eigen::Vector3d om(v(22), v(23), v(24));
    const double angle = om.norm();
    const Eigen::Matrix3d Rom =
        angle > 0 ? Eigen::AngleAxisd(angle, om / angle).toRotationMatrix() : Eigen::Matrix3d::Identity();
    const double diff = (Rom - c.R).cwiseAbs().maxCoeff();
    if (diff > 1e-4)
      throw Error(fmt::format("{}:{}: the Rodrigues vector (numbers 23-25) disagrees with R (numbers 11-19) by {:.3g}",
                              file.string(), nums[22].line, diff));
  }
  return c;
}

namespace {

cv::Mat read_mat(const cv::FileStorage& fs, const std::string& key, const std::filesystem::path& file) {
  cv::Mat m;
  cv::FileNode n = fs[key];
  if (n.empty()) return m;
  try {
    if (n.isSeq()) {
      std::vector<double> v;
      n >> v;
      m = cv::Mat(v, true).reshape(1, 1);
    } else {
      // Check the matrix node before OpenCV reads it: a malformed one (rows or cols not small
      // whole numbers, data of another length) made it allocate tens of gigabytes (found by
      // fuzzing, tests/fuzz/regressions/opencv_yml/).
      const cv::FileNode rows = n["rows"], cols = n["cols"], data = n["data"], dt = n["dt"];
      const bool ok = n.isMap() && rows.isInt() && cols.isInt() && int(rows) >= 1 && int(rows) <= 16 &&
                      int(cols) >= 1 && int(cols) <= 16 && data.isSeq() &&
                      data.size() == std::size_t(int(rows) * int(cols)) && dt.isString() &&
                      (std::string(dt) == "d" || std::string(dt) == "f" || std::string(dt) == "i");
      if (!ok)
        throw Error(
            fmt::format("{}: key '{}' is not a matrix (an opencv-matrix with rows and cols from 1 to 16, dt d, f or i, "
                        "and rows x cols numbers of data)",
                        file.string(), key));
      n >> m;
    }
  } catch (const cv::Exception& e) {
    throw Error(fmt::format("{}: key '{}' is not a matrix ({})", file.string(), key, e.msg));
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    throw Error(fmt::format("{}: key '{}' is not a matrix ({})", file.string(), key, e.what()));
  }
  if (!m.empty()) m.convertTo(m, CV_64F);
  return m;
}

// OpenCV 4.6's YAML parser can loop for ever on some malformed files (tests/fuzz/known-hangs/).
// So a YAML calibration reaches it only once every line has one of the shapes OpenCV's own
// calibration files have: the %YAML header, "---", comments, top-level "key: value" with a
// number, a plain or quoted word, or "!!opencv-matrix", and a matrix's indented rows, cols, dt
// and data: [numbers, ...] (continued on indented lines of numbers up to "]"), and a top-level
// "key:" followed by indented "- item" lines of numbers or words (EasyMocap's camera names).
void check_yaml_subset(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw Error(fmt::format("{}: cannot open the calibration file (missing or unreadable)", file.string()));
  auto is_key = [](std::string_view k) {
    if (k.empty() || !(std::isalpha(static_cast<unsigned char>(k[0])) || k[0] == '_')) return false;
    return std::all_of(k.begin(), k.end(),
                       [](char ch) { return std::isalnum(static_cast<unsigned char>(ch)) || ch == '_'; });
  };
  auto is_number = [](std::string_view t) {
    if (t.empty()) return false;
    double v = 0;
    const char* b = t.data() + (t[0] == '+' ? 1 : 0);
    const auto r = std::from_chars(b, t.data() + t.size(), v);
    return r.ec == std::errc() && r.ptr == t.data() + t.size();
  };
  auto is_word = [](std::string_view t) {
    return !t.empty() && std::all_of(t.begin(), t.end(), [](char ch) {
      return std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == '.' || ch == '-' || ch == '+';
    });
  };
  auto trim = [](std::string_view t) {
    while (!t.empty() && (t.front() == ' ' || t.front() == '\t')) t.remove_prefix(1);
    while (!t.empty() && (t.back() == ' ' || t.back() == '\t' || t.back() == '\r')) t.remove_suffix(1);
    return t;
  };
  // The numbers of a data list (between commas), up to an optional closing bracket.
  auto numbers_until_bracket = [&](std::string_view t, bool& closed) {
    closed = false;
    if (const auto b = t.find(']'); b != std::string_view::npos) {
      if (!trim(t.substr(b + 1)).empty()) return false;
      t = t.substr(0, b);
      closed = true;
    }
    std::size_t start = 0;
    while (start <= t.size()) {
      const std::size_t comma = t.find(',', start);
      const std::string_view item = trim(t.substr(start, comma == std::string_view::npos ? t.npos : comma - start));
      if (!item.empty() && !is_number(item)) return false;
      if (comma == std::string_view::npos) break;
      start = comma + 1;
    }
    return true;
  };
  std::string line;
  int n = 0;
  bool header = false, started = false, in_data = false, in_list = false;
  while (std::getline(in, line)) {
    ++n;
    const std::string_view raw(line);
    const std::string_view t = trim(raw);
    const bool indented = !raw.empty() && (raw[0] == ' ' || raw[0] == '\t');
    bool ok = false;
    auto scalar = [&](std::string_view v) {
      const bool quoted = v.size() >= 2 && v.front() == '"' && v.back() == '"' &&
                          v.substr(1, v.size() - 2).find_first_of("\"\\") == std::string_view::npos;
      return is_number(v) || is_word(v) || quoted;
    };
    if (in_list && indented && t.size() >= 2 && t[0] == '-' && t[1] == ' ') {
      ok = scalar(trim(t.substr(2)));
    } else if (in_data) {
      bool closed = false;
      ok = indented && numbers_until_bracket(t, closed);
      in_data = !closed;
    } else if (t.empty() || t[0] == '#') {
      ok = true;
    } else if (!header && !started && (t == "%YAML:1.0" || t == "%YAML 1.0" || t == "%YAML:1.2" || t == "%YAML 1.2")) {
      ok = header = true;
    } else if (t == "---" && !started) {
      ok = started = true;
    } else if (const auto colon = t.find(':'); colon != std::string_view::npos) {
      const std::string_view key = trim(t.substr(0, colon)), value = trim(t.substr(colon + 1));
      started = true;
      in_list = false;
      if (!indented && is_key(key) && value.empty()) {
        ok = in_list = true;  // a list of scalars follows
      } else if (indented && (key == "rows" || key == "cols")) {
        ok = is_number(value);
      } else if (indented && key == "dt") {
        ok = value.size() == 1 && std::isalpha(static_cast<unsigned char>(value[0]));
      } else if (indented && key == "data") {
        bool closed = false;
        ok = !value.empty() && value[0] == '[' && numbers_until_bracket(value.substr(1), closed);
        in_data = !closed;
      } else if (!indented && is_key(key) && !value.empty() && value[0] == '[') {
        bool closed = false;  // a plain sequence of numbers: rvec: [ 0., 0., 0. ]
        ok = numbers_until_bracket(value.substr(1), closed);
        in_data = !closed;
      } else if (!indented && is_key(key)) {
        ok = value == "!!opencv-matrix" || scalar(value);
      }
    }
    if (!ok)
      throw Error(
          fmt::format("{}:{}: '{}' is not a line of an OpenCV calibration file (keys, numbers, "
                      "[number lists], !!opencv-matrix with rows, cols, dt and data)",
                      file.string(), n, std::string(t.substr(0, 60))));
  }
  if (in_data) throw Error(fmt::format("{}: a matrix's data list is not closed with ']'", file.string()));
}

// Opens an OpenCV FileStorage file; YAML only after check_yaml_subset().
cv::FileStorage open_storage(const std::filesystem::path& file) {
  if (!std::filesystem::exists(file))
    throw Error(fmt::format("{}: cannot open the calibration file (missing)", file.string()));
  std::string ext = file.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char ch) { return std::tolower(ch); });
  if (ext == ".yml" || ext == ".yaml") check_yaml_subset(file);
  cv::FileStorage fs;
  try {
    if (!fs.open(file.string(), cv::FileStorage::READ))
      throw Error(fmt::format("{}: cannot open the calibration file (unreadable)", file.string()));
  } catch (const cv::Exception& e) {
    throw Error(fmt::format("{}: not a valid OpenCV calibration file: {}", file.string(), e.msg));
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {  // OpenCV's parser lets some errors out as std::length_error (found by fuzzing)
    throw Error(fmt::format("{}: not a valid OpenCV calibration file ({})", file.string(), e.what()));
  }
  return fs;
}

// fx, fy, cx, cy and skew from a 3x3 camera matrix.
void set_intrinsics(Camera& c, const cv::Mat& K) {
  c.fx = K.at<double>(0, 0);
  c.fy = K.at<double>(1, 1);
  c.cx = K.at<double>(0, 2);
  c.cy = K.at<double>(1, 2);
  c.skew = c.fx != 0 ? K.at<double>(0, 1) / c.fx : 0;
}

}  // namespace

namespace {

// The pose keys of an OpenCV FileStorage: R (3x3) or rvec (3, Rodrigues), and T or tvec (3),
// times translation_unit_m. With `required` false, a file with none of them leaves `c` alone
// and returns false.
bool read_opencv_pose(cv::FileStorage& fs, const std::filesystem::path& file, Camera& c, bool required) {
  cv::Mat R = read_mat(fs, "R", file);
  cv::Mat rvec = read_mat(fs, "rvec", file);
  cv::Mat T = read_mat(fs, "T", file);
  if (T.empty()) T = read_mat(fs, "tvec", file);
  if (!required && R.empty() && rvec.empty() && T.empty()) return false;
  if (R.rows == 3 && R.cols == 3) {
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) c.R(i, j) = R.at<double>(i, j);
  } else if (rvec.total() == 3) {
    Eigen::Vector3d om(rvec.at<double>(0), rvec.at<double>(1), rvec.at<double>(2));
    const double a = om.norm();
    c.R = a > 0 ? Eigen::AngleAxisd(a, om / a).toRotationMatrix() : Eigen::Matrix3d::Identity();
  } else {
    throw Error(fmt::format("{}: needs 'R' (3x3) or 'rvec' (3 numbers){}", file.string(),
                            required ? "" : ", and 'T' or 'tvec' (3 numbers)"));
  }
  if (T.total() != 3) throw Error(fmt::format("{}: key 'T' (or 'tvec') must hold 3 numbers", file.string()));
  double unit = 1.0;
  try {
    if (!fs["translation_unit_m"].empty()) unit = static_cast<double>(fs["translation_unit_m"]);
  } catch (const cv::Exception& e) {
    throw Error(fmt::format("{}: translation_unit_m: {}", file.string(), e.msg));
  }
  if (!(unit > 0) || !std::isfinite(unit))
    throw Error(fmt::format("{}: translation_unit_m must be a positive number", file.string()));
  c.T = Eigen::Vector3d(T.at<double>(0), T.at<double>(1), T.at<double>(2)) * unit;
  return true;
}

}  // namespace

Camera read_opencv_camera(const std::filesystem::path& file, const std::filesystem::path& extrinsics) {
  cv::FileStorage fs = open_storage(file);
  Camera c;
  c.name = file.stem().string();
  try {
    c.width = static_cast<int>(fs["image_width"].empty() ? 0 : static_cast<int>(fs["image_width"]));
    c.height = static_cast<int>(fs["image_height"].empty() ? 0 : static_cast<int>(fs["image_height"]));
  } catch (const cv::Exception& e) {
    throw Error(fmt::format("{}: image_width/image_height: {}", file.string(), e.msg));
  }
  cv::Mat K = read_mat(fs, "camera_matrix", file);
  if (K.rows != 3 || K.cols != 3)
    throw Error(fmt::format("{}: key 'camera_matrix' must be a 3x3 matrix", file.string()));
  set_intrinsics(c, K);
  cv::Mat D = read_mat(fs, "distortion_coefficients", file);
  std::string model;
  try {
    if (!fs["distortion_model"].empty()) model = static_cast<std::string>(fs["distortion_model"]);
  } catch (const cv::Exception& e) {
    throw Error(fmt::format("{}: distortion_model: {}", file.string(), e.msg));
  }
  if (model == "fisheye" || model == "equidistant") c.fisheye = true;
  else if (!model.empty() && model != "pinhole" && model != "plumb_bob" && model != "rational_polynomial")
    throw Error(
        fmt::format("{}: distortion_model '{}' is not one of pinhole, plumb_bob, rational_polynomial, "
                    "fisheye, equidistant",
                    file.string(), model));
  if (!D.empty()) {
    const int n = static_cast<int>(D.total());
    if (c.fisheye && n != 4)
      throw Error(
          fmt::format("{}: a fisheye camera's 'distortion_coefficients' must hold 4 numbers (k1 k2 k3 k4), "
                      "it holds {}",
                      file.string(), n));
    if (n != 4 && n != 5 && n != 8 && n != 12 && n != 14)
      throw Error(
          fmt::format("{}: key 'distortion_coefficients' must hold 4, 5, 8, 12 or 14 numbers (OpenCV's "
                      "k1 k2 p1 p2 [k3 [k4 k5 k6 [s1 s2 s3 s4 [tx ty]]]]), it holds {}",
                      file.string(), n));
    for (int i = 0; i < n; ++i) c.kc[static_cast<std::size_t>(i)] = D.at<double>(i);
  }
  if (extrinsics.empty()) {
    read_opencv_pose(fs, file, c, true);
  } else {
    // calibrateCamera's intrinsics, the pose in its own file (solvePnP's rvec and tvec, ...).
    if (read_opencv_pose(fs, file, c, false))
      throw Error(fmt::format("{}: holds a pose (R or rvec, T) and the camera also names extrinsics {}: give one",
                              file.string(), extrinsics.string()));
    cv::FileStorage ext = open_storage(extrinsics);
    read_opencv_pose(ext, extrinsics, c, true);
  }
  c.validate(file.string());
  return c;
}

void write_opencv_camera(const Camera& c, const std::filesystem::path& file) {
  // OpenCV picks the format from the extension, so the temporary keeps it.
  std::filesystem::path tmp = file.parent_path() / (".tmp." + file.filename().string());
  try {
    cv::FileStorage fs(tmp.string(), cv::FileStorage::WRITE);
    if (!fs.isOpened()) throw Error(fmt::format("{}: cannot create the file", file.string()));
    fs << "image_width" << c.width << "image_height" << c.height;
    cv::Mat K = (cv::Mat_<double>(3, 3) << c.fx, c.skew * c.fx, c.cx, 0, c.fy, c.cy, 0, 0, 1);
    fs << "camera_matrix" << K;
    const int terms = c.fisheye ? 4 : std::max(5, c.distortion_terms());
    cv::Mat D(1, terms, CV_64F);
    for (int i = 0; i < terms; ++i) D.at<double>(i) = c.kc[static_cast<std::size_t>(i)];
    fs << "distortion_model" << (c.fisheye ? "fisheye" : "pinhole");
    fs << "distortion_coefficients" << D;
    cv::Mat R(3, 3, CV_64F);
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) R.at<double>(i, j) = c.R(i, j);
    fs << "R" << R;
    fs << "T" << (cv::Mat_<double>(3, 1) << c.T.x(), c.T.y(), c.T.z());
    fs.release();
  } catch (const cv::Exception& e) {
    std::filesystem::remove(tmp);
    throw Error(fmt::format("{}: write failed: {}", file.string(), e.msg));
  }
  std::error_code ec;
  std::filesystem::rename(tmp, file, ec);
  if (ec) throw Error(fmt::format("{}: cannot move the finished file into place: {}", file.string(), ec.message()));
}

namespace {

std::vector<std::string> storage_names(const cv::FileStorage& fs, const std::filesystem::path& file) {
  std::vector<std::string> names;
  const cv::FileNode n = fs["names"];
  if (!n.isSeq() || n.size() == 0)
    throw Error(fmt::format("{}: needs 'names', the list of the rig's cameras", file.string()));
  for (const auto& item : n) {
    if (item.isString()) names.push_back(static_cast<std::string>(item));
    else if (item.isInt()) names.push_back(std::to_string(static_cast<int>(item)));
    else throw Error(fmt::format("{}: 'names' must list words or numbers", file.string()));
  }
  return names;
}

}  // namespace

std::vector<Camera> read_easymocap_calibration(const std::filesystem::path& intri, const std::filesystem::path& extri) {
  cv::FileStorage in = open_storage(intri), ex = open_storage(extri);
  const std::vector<std::string> names = storage_names(in, intri);
  std::vector<Camera> out;
  for (const auto& name : names) {
    Camera c;
    c.name = name;
    const std::string where = fmt::format("{} and {}: camera '{}'", intri.string(), extri.string(), name);
    const cv::Mat K = read_mat(in, "K_" + name, intri);
    if (K.rows != 3 || K.cols != 3)
      throw Error(fmt::format("{}: camera '{}' needs 'K_{}', a 3x3 matrix", intri.string(), name, name));
    set_intrinsics(c, K);
    const cv::Mat D = read_mat(in, "dist_" + name, intri);
    const int n = static_cast<int>(D.total());
    if (n != 0 && n != 4 && n != 5 && n != 8 && n != 12 && n != 14)
      throw Error(fmt::format("{}: camera '{}': 'dist_{}' must hold 4, 5, 8, 12 or 14 numbers, it holds {}",
                              intri.string(), name, name, n));
    for (int i = 0; i < n; ++i) c.kc[static_cast<std::size_t>(i)] = D.at<double>(i);
    try {
      if (!in["W_" + name].empty()) c.width = static_cast<int>(in["W_" + name]);
      if (!in["H_" + name].empty()) c.height = static_cast<int>(in["H_" + name]);
    } catch (const cv::Exception& e) {
      throw Error(fmt::format("{}: camera '{}': W_/H_: {}", intri.string(), name, e.msg));
    }
    const cv::Mat Rot = read_mat(ex, "Rot_" + name, extri), Rv = read_mat(ex, "R_" + name, extri);
    if (Rot.rows == 3 && Rot.cols == 3) {
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) c.R(i, j) = Rot.at<double>(i, j);
    } else if (Rv.total() == 3) {
      const Eigen::Vector3d om(Rv.at<double>(0), Rv.at<double>(1), Rv.at<double>(2));
      const double a = om.norm();
      c.R = a > 0 ? Eigen::AngleAxisd(a, om / a).toRotationMatrix() : Eigen::Matrix3d::Identity();
    } else {
      throw Error(fmt::format("{}: camera '{}' needs 'Rot_{}' (3x3) or 'R_{}' (a Rodrigues vector)", extri.string(),
                              name, name, name));
    }
    const cv::Mat T = read_mat(ex, "T_" + name, extri);
    if (T.total() != 3)
      throw Error(fmt::format("{}: camera '{}' needs 'T_{}', 3 numbers in metres", extri.string(), name, name));
    c.T = Eigen::Vector3d(T.at<double>(0), T.at<double>(1), T.at<double>(2));
    c.validate(where);
    out.push_back(std::move(c));
  }
  return out;
}

Camera read_camera(const std::filesystem::path& file, double cal_unit_scale) {
  // A rig's file (Qualisys .qca.txt, Pose2Sim Calib.toml), recognised by its content.
  if (is_rig_calibration(file)) {
    auto all = read_rig_calibration(file);
    if (all.size() == 1) return all[0];
    std::vector<std::string> names;
    for (const auto& c : all) names.push_back(c.name);
    throw Error(fmt::format("{}: holds {} cameras ({}); name the one meant (calibration_camera in dataset.toml)",
                            file.string(), all.size(), fmt::join(names, ", ")));
  }
  std::string ext = file.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char ch) { return std::tolower(ch); });
  if (ext == ".cal") return read_bouguet_cal(file, cal_unit_scale);
  if (ext == ".yml" || ext == ".yaml" || ext == ".json" || ext == ".xml") return read_opencv_camera(file);
  throw Error(
      fmt::format("{}: unknown calibration format '{}' (expected .cal, .yml, .yaml, .json or .xml, or a Qualisys "
                  ".qca.txt or Pose2Sim Calib.toml)",
                  file.string(), ext));
}

}  // namespace mocap

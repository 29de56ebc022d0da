// Pinhole camera with OpenCV's lens distortion models and skew.
//
//   X_c = R X_w + T                          world -> camera (metres inside mocap)
//   x = X_c/Z_c, y = Y_c/Z_c, r^2 = x^2 + y^2
// OpenCV's pinhole model, kc = (k1 k2 p1 p2 k3 k4 k5 k6 s1 s2 s3 s4 tx ty); a file's 4, 5, 8, 12
// or 14 terms fill it from the front, the rest are 0 (and 5 terms are Bouguet's model):
//   radial = (1 + k1 r^2 + k2 r^4 + k3 r^6) / (1 + k4 r^2 + k5 r^4 + k6 r^6)
//   x_d = x radial + 2 p1 x y + p2 (r^2 + 2 x^2) + s1 r^2 + s2 r^4
//   y_d = y radial + p1 (r^2 + 2 y^2) + 2 p2 x y + s3 r^2 + s4 r^4
//   then the tilted sensor (tx, ty): (x_d, y_d) <- the projection of OpenCV's
//   computeTiltProjectionMatrix(tx, ty) applied to (x_d, y_d, 1).
// The fisheye model (`fisheye`, OpenCV's cv::fisheye, kc = k1 k2 k3 k4, the rest 0):
//   theta = atan(r), theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8),
//   (x_d, y_d) = (theta_d / r) (x, y).
// Both:
//   u = fx (x_d + skew y_d) + cx,  v = fy y_d + cy      (pixel (0,0) = centre of top-left pixel)
//
// `skew` is Bouguet's alpha_c (OpenCV's K(0,1) = fx * alpha_c; cv::fisheye's alpha).
#pragma once

#include <Eigen/Core>

#include <array>
#include <filesystem>
#include <string>

namespace mocap {

struct Ray {
  Eigen::Vector3d origin;
  Eigen::Vector3d direction;  // unit length
};

struct Camera {
  std::string name;
  int width = 0, height = 0;  // image size in pixels (0 = not known yet)
  double fx = 0, fy = 0, cx = 0, cy = 0, skew = 0;
  std::array<double, 14> kc{};  // k1 k2 p1 p2 k3 k4 k5 k6 s1 s2 s3 s4 tx ty, or fisheye k1..k4
  bool fisheye = false;         // cv::fisheye's equidistant model instead of the pinhole one
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d T = Eigen::Vector3d::Zero();

  Eigen::Vector3d to_camera(const Eigen::Vector3d& world) const { return R * world + T; }
  /// Camera centre in world coordinates, -R^T T.
  Eigen::Vector3d centre() const { return -R.transpose() * T; }

  /// Normalised (x, y) -> distorted normalised (x_d, y_d).
  Eigen::Vector2d distort(const Eigen::Vector2d& n) const;
  /// Inverse of distort() by Newton's method, to ~1e-15 in normalised units.
  Eigen::Vector2d undistort(const Eigen::Vector2d& d) const;
  /// World point -> pixel. Points behind the camera (Z_c <= 0) give NaN.
  Eigen::Vector2d project(const Eigen::Vector3d& world) const;
  /// Pixel -> world ray through it from the camera centre.
  Ray pixel_ray(const Eigen::Vector2d& pixel) const;
  bool in_image(const Eigen::Vector2d& pixel) const {
    return pixel.x() >= -0.5 && pixel.y() >= -0.5 && pixel.x() < width - 0.5 && pixel.y() < height - 0.5;
  }
  bool has_distortion() const;
  /// How many distortion terms a file must hold to keep every non-zero one: 4 for fisheye,
  /// else the smallest of OpenCV's 4, 5, 8, 12 and 14.
  int distortion_terms() const;

  /// Throws mocap::Error naming `source` if the parameters are unusable
  /// (non-positive focal length, non-rotation R, non-finite numbers, bad size).
  void validate(const std::string& source) const;
};

/// A distortion-free camera at `centre` looking at `target` (image x right, y down, z forward,
/// world +z up), with focal length `f` pixels and the principal point at the image centre.
Camera look_at(std::string name, const Eigen::Vector3d& centre, const Eigen::Vector3d& target, double f, int width,
               int height);

/// Bouguet .cal file as HumanEva-I (22 numbers: fc cc alpha kc R T) or PARSEC bodytrack
/// (25 numbers: the same plus the Rodrigues vector omc, checked against R) write it.
/// Translations in the file are multiplied by `unit_scale` (0.001: millimetres -> metres).
Camera read_bouguet_cal(const std::filesystem::path& file, double unit_scale = 0.001, int width = 0, int height = 0);

/// OpenCV FileStorage (.yml/.yaml/.json/.xml) with keys image_width, image_height,
/// camera_matrix (3x3), distortion_coefficients (4, 5, 8, 12 or 14; 4 with
/// distortion_model: fisheye or equidistant), and either R (3x3) or rvec (3), and T (3).
/// T (or tvec) in metres unless `translation_unit_m` says otherwise. With `extrinsics`, `file`
/// holds the intrinsics alone (what cv::calibrateCamera's users save) and the pose keys (R or
/// rvec, T or tvec, translation_unit_m) are read from that second FileStorage file instead.
Camera read_opencv_camera(const std::filesystem::path& file, const std::filesystem::path& extrinsics = {});
/// Writes the same keys atomically (temporary file, then rename).
void write_opencv_camera(const Camera& camera, const std::filesystem::path& file);

/// Reads either format by extension: .cal -> Bouguet, .yml/.yaml/.json/.xml -> OpenCV.
Camera read_camera(const std::filesystem::path& file, double cal_unit_scale = 0.001);

}  // namespace mocap

// Pinhole camera with Bouguet/OpenCV lens distortion (k1 k2 p1 p2 k3) and skew.
//
//   X_c = R X_w + T                          world -> camera (metres inside mocap)
//   x = X_c/Z_c, y = Y_c/Z_c, r^2 = x^2 + y^2
//   x_d = x (1 + k1 r^2 + k2 r^4 + k3 r^6) + 2 p1 x y + p2 (r^2 + 2 x^2)
//   y_d = y (1 + k1 r^2 + k2 r^4 + k3 r^6) + p1 (r^2 + 2 y^2) + 2 p2 x y
//   u = fx (x_d + skew y_d) + cx,  v = fy y_d + cy      (pixel (0,0) = centre of top-left pixel)
//
// `skew` is Bouguet's alpha_c (OpenCV's K(0,1) = fx * alpha_c).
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
  std::array<double, 5> kc{};  // k1, k2, p1, p2, k3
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
/// camera_matrix (3x3), distortion_coefficients (5, or 4 = k1 k2 p1 p2), and either R (3x3)
/// or rvec (3), and T (3). T in metres unless `translation_unit_m` says otherwise.
Camera read_opencv_camera(const std::filesystem::path& file);
/// Writes the same keys atomically (temporary file, then rename).
void write_opencv_camera(const Camera& camera, const std::filesystem::path& file);

/// Reads either format by extension: .cal -> Bouguet, .yml/.yaml/.json/.xml -> OpenCV.
Camera read_camera(const std::filesystem::path& file, double cal_unit_scale = 0.001);

}  // namespace mocap

#include "mocap/camera.h"

#include "mocap/error.h"

#include <Eigen/Dense>
#include <fmt/format.h>

#include <cmath>
#include <limits>

namespace mocap {

Eigen::Vector2d Camera::distort(const Eigen::Vector2d& n) const {
  const double x = n.x(), y = n.y();
  const double r2 = x * x + y * y;
  const double radial = 1 + kc[0] * r2 + kc[1] * r2 * r2 + kc[4] * r2 * r2 * r2;
  const double xd = x * radial + 2 * kc[2] * x * y + kc[3] * (r2 + 2 * x * x);
  const double yd = y * radial + kc[2] * (r2 + 2 * y * y) + 2 * kc[3] * x * y;
  return {xd, yd};
}

Eigen::Vector2d Camera::undistort(const Eigen::Vector2d& d) const {
  if (!has_distortion()) return d;
  // Newton on f(n) = distort(n) - d, started from the usual fixed-point guess.
  Eigen::Vector2d n = d;
  for (int it = 0; it < 50; ++it) {
    const double x = n.x(), y = n.y();
    const double r2 = x * x + y * y;
    const double radial = 1 + kc[0] * r2 + kc[1] * r2 * r2 + kc[4] * r2 * r2 * r2;
    const double dradial = kc[0] + 2 * kc[1] * r2 + 3 * kc[4] * r2 * r2;  // d radial / d r2
    Eigen::Vector2d f = distort(n) - d;
    Eigen::Matrix2d J;
    J(0, 0) = radial + x * dradial * 2 * x + 2 * kc[2] * y + kc[3] * 6 * x;
    J(0, 1) = x * dradial * 2 * y + 2 * kc[2] * x + kc[3] * 2 * y;
    J(1, 0) = y * dradial * 2 * x + kc[2] * 2 * x + 2 * kc[3] * y;
    J(1, 1) = radial + y * dradial * 2 * y + kc[2] * 6 * y + 2 * kc[3] * x;
    Eigen::Vector2d step = J.partialPivLu().solve(f);
    n -= step;
    if (step.lpNorm<Eigen::Infinity>() < 1e-16) break;
  }
  return n;
}

Eigen::Vector2d Camera::project(const Eigen::Vector3d& world) const {
  const Eigen::Vector3d c = to_camera(world);
  if (!(c.z() > 0)) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    return {nan, nan};
  }
  const Eigen::Vector2d d = distort({c.x() / c.z(), c.y() / c.z()});
  return {fx * (d.x() + skew * d.y()) + cx, fy * d.y() + cy};
}

Ray Camera::pixel_ray(const Eigen::Vector2d& pixel) const {
  const double yd = (pixel.y() - cy) / fy;
  const double xd = (pixel.x() - cx) / fx - skew * yd;
  const Eigen::Vector2d n = undistort({xd, yd});
  const Eigen::Vector3d dir_cam(n.x(), n.y(), 1.0);
  return {centre(), (R.transpose() * dir_cam).normalized()};
}

bool Camera::has_distortion() const {
  for (double k : kc)
    if (k != 0) return true;
  return false;
}

Camera look_at(std::string name, const Eigen::Vector3d& centre, const Eigen::Vector3d& target, double f, int width,
               int height) {
  const Eigen::Vector3d z = (target - centre).normalized();
  Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ());
  if (x.norm() < 1e-9) x = Eigen::Vector3d::UnitX();  // looking straight up or down
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);
  Camera c;
  c.name = std::move(name);
  c.width = width;
  c.height = height;
  c.fx = c.fy = f;
  c.cx = (width - 1) / 2.0;
  c.cy = (height - 1) / 2.0;
  c.R.row(0) = x.transpose();
  c.R.row(1) = y.transpose();
  c.R.row(2) = z.transpose();
  c.T = -c.R * centre;
  return c;
}

void Camera::validate(const std::string& source) const {
  auto bad = [&](const std::string& what) { throw Error(fmt::format("{}: {}", source, what)); };
  const double nums[] = {fx, fy, cx, cy, skew, kc[0], kc[1], kc[2], kc[3], kc[4]};
  for (double v : nums)
    if (!std::isfinite(v)) bad("calibration holds a non-finite number");
  if (!R.allFinite() || !T.allFinite()) bad("rotation or translation holds a non-finite number");
  if (!(fx > 0) || !(fy > 0)) bad(fmt::format("focal length must be positive (fx={}, fy={})", fx, fy));
  if (width < 0 || height < 0) bad(fmt::format("image size {}x{} is negative", width, height));
  const double ortho = (R * R.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (ortho > 1e-3) bad(fmt::format("R is not a rotation (|R R^T - I| = {:.2g})", ortho));
  if (std::abs(R.determinant() - 1) > 1e-3) bad(fmt::format("R has determinant {:.6f}, not +1", R.determinant()));
}

}  // namespace mocap

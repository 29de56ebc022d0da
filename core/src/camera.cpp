#include "mocap/camera.h"

#include "mocap/error.h"

#include <Eigen/Dense>
#include <fmt/format.h>

#include <cmath>
#include <limits>

namespace mocap {

namespace {

// OpenCV's tilted-sensor matrix (computeTiltProjectionMatrix in opencv2/calib3d).
Eigen::Matrix3d tilt_matrix(double tx, double ty) {
  const double cx = std::cos(tx), sx = std::sin(tx), cy = std::cos(ty), sy = std::sin(ty);
  Eigen::Matrix3d rx, ry;
  rx << 1, 0, 0, 0, cx, sx, 0, -sx, cx;
  ry << cy, 0, -sy, 0, 1, 0, sy, 0, cy;
  const Eigen::Matrix3d rxy = ry * rx;
  Eigen::Matrix3d pz;
  pz << rxy(2, 2), 0, -rxy(0, 2), 0, rxy(2, 2), -rxy(1, 2), 0, 0, 1;
  return pz * rxy;
}

bool only_bouguet_terms(const std::array<double, 14>& kc) {
  for (std::size_t i = 5; i < kc.size(); ++i)
    if (kc[i] != 0) return false;
  return true;
}

}  // namespace

Eigen::Vector2d Camera::distort(const Eigen::Vector2d& n) const {
  const double x = n.x(), y = n.y();
  const double r2 = x * x + y * y;
  if (fisheye) {
    const double r = std::sqrt(r2);
    if (r == 0) return n;
    const double th = std::atan(r), t2 = th * th;
    const double thd = th * (1 + t2 * (kc[0] + t2 * (kc[1] + t2 * (kc[2] + t2 * kc[3]))));
    return n * (thd / r);
  }
  if (only_bouguet_terms(kc)) {  // the common case, written as Bouguet does
    const double radial = 1 + kc[0] * r2 + kc[1] * r2 * r2 + kc[4] * r2 * r2 * r2;
    const double xd = x * radial + 2 * kc[2] * x * y + kc[3] * (r2 + 2 * x * x);
    const double yd = y * radial + kc[2] * (r2 + 2 * y * y) + 2 * kc[3] * x * y;
    return {xd, yd};
  }
  const double r4 = r2 * r2, r6 = r4 * r2;
  const double radial = (1 + kc[0] * r2 + kc[1] * r4 + kc[4] * r6) / (1 + kc[5] * r2 + kc[6] * r4 + kc[7] * r6);
  double xd = x * radial + 2 * kc[2] * x * y + kc[3] * (r2 + 2 * x * x) + kc[8] * r2 + kc[9] * r4;
  double yd = y * radial + kc[2] * (r2 + 2 * y * y) + 2 * kc[3] * x * y + kc[10] * r2 + kc[11] * r4;
  if (kc[12] != 0 || kc[13] != 0) {
    const Eigen::Vector3d v = tilt_matrix(kc[12], kc[13]) * Eigen::Vector3d(xd, yd, 1);
    const double inv = v.z() != 0 ? 1 / v.z() : 1;
    xd = v.x() * inv;
    yd = v.y() * inv;
  }
  return {xd, yd};
}

Eigen::Vector2d Camera::undistort(const Eigen::Vector2d& d) const {
  if (!has_distortion()) return d;
  Eigen::Vector2d n = d;
  if (!fisheye && only_bouguet_terms(kc)) {
    // Newton on f(n) = distort(n) - d with the model's own Jacobian, from n = d.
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
  // The other models: Newton with a central-difference Jacobian. The residual is exact, so the
  // root is as exact as with an analytic one; only the rate of convergence differs.
  for (int it = 0; it < 60; ++it) {
    const Eigen::Vector2d f = distort(n) - d;
    const double h = 1e-7 * std::max(1.0, n.lpNorm<Eigen::Infinity>());
    Eigen::Matrix2d J;
    for (int k = 0; k < 2; ++k) {
      Eigen::Vector2d e = Eigen::Vector2d::Zero();
      e[k] = h;
      J.col(k) = (distort(n + e) - distort(n - e)) / (2 * h);
    }
    const Eigen::Vector2d step = J.partialPivLu().solve(f);
    if (!step.allFinite()) break;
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
  if (fisheye) return true;  // even with k = 0, theta_d = atan(r) is not r
  for (double k : kc)
    if (k != 0) return true;
  return false;
}

int Camera::distortion_terms() const {
  if (fisheye) return 4;
  int last = -1;
  for (int i = 0; i < int(kc.size()); ++i)
    if (kc[std::size_t(i)] != 0) last = i;
  for (int n : {4, 5, 8, 12, 14})
    if (last < n) return n;
  return 14;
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
  const double nums[] = {fx, fy, cx, cy, skew};
  for (double v : nums)
    if (!std::isfinite(v)) bad("calibration holds a non-finite number");
  for (double v : kc)
    if (!std::isfinite(v)) bad("a distortion term is not a finite number");
  if (fisheye)
    for (std::size_t i = 4; i < kc.size(); ++i)
      if (kc[i] != 0) bad("a fisheye camera has 4 distortion terms (k1 k2 k3 k4)");
  if (!R.allFinite() || !T.allFinite()) bad("rotation or translation holds a non-finite number");
  if (!(fx > 0) || !(fy > 0)) bad(fmt::format("focal length must be positive (fx={}, fy={})", fx, fy));
  if (width < 0 || height < 0) bad(fmt::format("image size {}x{} is negative", width, height));
  const double ortho = (R * R.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (ortho > 1e-3) bad(fmt::format("R is not a rotation (|R R^T - I| = {:.2g})", ortho));
  if (std::abs(R.determinant() - 1) > 1e-3) bad(fmt::format("R has determinant {:.6f}, not +1", R.determinant()));
}

}  // namespace mocap

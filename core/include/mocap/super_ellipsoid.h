// Barr's super-ellipsoid, the flesh of one body link.
//
// In the link's frame, with q = (p - centre) / semi_axes component-wise,
//   F(q) = (|q_x|^(2/e2) + |q_y|^(2/e2))^(e2/e1) + |q_z|^(2/e1)
// and the solid is F <= 1. e1 shapes the profile along z, e2 the cross-section; e1 = e2 = 1
// is an ellipsoid, exponents towards 0 give a box. Exponents are limited to (0, 2], where the
// solid is convex (every line meets it in one interval, which span rasterization relies on).
#pragma once

#include <Eigen/Core>

#include <algorithm>
#include <cmath>

namespace mocap {

struct SuperEllipsoid {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();     // in the link frame, metres
  Eigen::Vector3d semi_axes = Eigen::Vector3d::Ones();  // a1, a2, a3 > 0, metres
  double e1 = 1, e2 = 1;                                // exponents in (0, 2]

  bool is_ellipsoid() const { return e1 == 1.0 && e2 == 1.0; }

  /// Barr's inside-outside function of a point given relative to the centre, in the link's
  /// axes (not normalised). The one definition of "inside" that every rasterizer tests.
  double inside_outside(const Eigen::Vector3d& rel) const {
    const double x = std::abs(rel.x() / semi_axes.x()), y = std::abs(rel.y() / semi_axes.y()),
                 z = std::abs(rel.z() / semi_axes.z());
    const double xy = power(x, 2.0 / e2) + power(y, 2.0 / e2);
    const double xy_term = e1 == e2 ? xy : power(xy, e2 / e1);
    return xy_term + power(z, 2.0 / e1);
  }
  bool contains(const Eigen::Vector3d& rel) const { return inside_outside(rel) <= 1.0; }

  /// x^p for x >= 0, with the common exponents done by multiplication (exactly, and fast).
  static double power(double x, double p) {
    if (p == 2.0) return x * x;
    if (p == 1.0) return x;
    if (p == 4.0) return (x * x) * (x * x);
    return std::pow(x, p);
  }

  /// g = F^(e1/2) is a norm of q (exponents in (0, 2]); this is the K with g(q) <= K |q|, from
  /// the comparisons of the 2/e2- and 2/e1-norms with the 2-norm. So the ball |q| <= 1/K lies
  /// in the solid, and g is K-Lipschitz.
  double norm_bound() const {
    auto hi = [](double p) { return p >= 2.0 ? 1.0 : std::pow(2.0, 1.0 / p - 0.5); };  // ||v||_p <= hi ||v||_2 in 2-D
    return std::max(hi(2.0 / e2), 1.0) * hi(2.0 / e1);
  }

  /// The C with |q| <= C g(q), from the same comparisons the other way: the solid lies in the
  /// ball |q| <= C (at most sqrt 3, the cube's corner).
  double radius_bound() const {
    auto lo = [](double p) { return p >= 2.0 ? std::pow(2.0, 0.5 - 1.0 / p) : 1.0; };  // ||v||_2 <= lo ||v||_p in 2-D
    return std::max(lo(2.0 / e2), 1.0) * lo(2.0 / e1);
  }

  /// Closed-form volume: 2 a1 a2 a3 e1 e2 B(e1/2 + 1, e1) B(e2/2, e2/2) (Jaklic et al. 2000).
  double volume() const;
};

}  // namespace mocap

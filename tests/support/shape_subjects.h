// Known subjects for the calibration tests (test_likelihood, test_calibration): a body whose
// shapes differ from another's by known amounts, and how far a fitted shape is from the truth.
#pragma once

#include "mocap/body_model.h"
#include "mocap/rng.h"

#include <algorithm>
#include <cmath>

namespace mocap::test {

/// `body` with every shape changed: girth, and each end along the link axis, by up to ±12%
/// (drawn from `seed`); kinematics unchanged.
inline BodyModel varied_shapes(const BodyModel& body, std::uint64_t seed) {
  Rng rng(seed, 0, 0, 0);
  BodyModel s = body;
  for (int l = 0; l < body.link_count(); ++l) {
    if (!body.links()[std::size_t(l)].shape) continue;
    SuperEllipsoid e = *body.links()[std::size_t(l)].shape;
    const double g = 1 + 0.24 * (rng.uniform() - 0.5), top = 0.24 * (rng.uniform() - 0.5) * e.semi_axes.z(),
                 bottom = 0.24 * (rng.uniform() - 0.5) * e.semi_axes.z();
    e.semi_axes.x() *= g;
    e.semi_axes.y() *= g;
    e.semi_axes.z() += 0.5 * (top + bottom);
    e.centre.z() += 0.5 * (top - bottom);
    s = s.with_shape(l, e);
  }
  return s;
}

/// The larger of the girth's relative error and each end's error relative to the true long
/// semi-axis.
inline double shape_error(const SuperEllipsoid& a, const SuperEllipsoid& truth) {
  const double g = std::abs(a.semi_axes.x() / truth.semi_axes.x() - 1);
  const double top = std::abs((a.centre.z() + a.semi_axes.z()) - (truth.centre.z() + truth.semi_axes.z()));
  const double bottom = std::abs((a.centre.z() - a.semi_axes.z()) - (truth.centre.z() - truth.semi_axes.z()));
  return std::max(g, std::max(top, bottom) / truth.semi_axes.z());
}

}  // namespace mocap::test

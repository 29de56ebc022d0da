#include "mocap/likelihood/posed_shape.h"

namespace mocap::likelihood {

PosedShape posed(const SuperEllipsoid& shape, const LinkPose& link) {
  PosedShape s;
  s.shape = &shape;
  s.Rt = link.R.transpose();
  s.c = link.p + link.R * shape.centre;
  return s;
}

void pose_shapes(const BodyModel& body, const double* q, std::span<const int> links, std::span<LinkPose> link_poses,
                 std::vector<PosedShape>& out) {
  body.forward(q, link_poses.data());
  out.clear();
  for (const int l : links) {
    const Link& link = body.links()[std::size_t(l)];
    if (!link.shape) continue;
    out.push_back(posed(*link.shape, link_poses[std::size_t(l)]));
  }
}

}  // namespace mocap::likelihood

#include "mocap/likelihood/posed_shape.h"

namespace mocap::likelihood {

void pose_shapes(const BodyModel& body, const double* q, std::span<const int> links, std::span<LinkPose> link_poses,
                 std::vector<PosedShape>& out) {
  body.forward(q, link_poses.data());
  out.clear();
  for (const int l : links) {
    const Link& link = body.links()[std::size_t(l)];
    if (!link.shape) continue;
    const LinkPose& P = link_poses[std::size_t(l)];
    PosedShape s;
    s.shape = &*link.shape;
    s.Rt = P.R.transpose();
    s.c = P.p + P.R * link.shape->centre;
    out.push_back(s);
  }
}

}  // namespace mocap::likelihood

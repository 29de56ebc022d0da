// Static occluders as one Embree scene, answering "does the segment from a to b meet a mesh?"
// Shared by the carver's visibility pass and the reference carver.
#pragma once

#include "mocap/carve/embree.h"
#include "mocap/carve/mesh.h"

#include <embree3/rtcore.h>

#include <vector>

namespace mocap::carve {

class OccluderScene {
 public:
  explicit OccluderScene(const std::vector<Mesh>& meshes) {
    if (meshes.empty()) return;
    device_ = embree_device();
    scene_ = rtcNewScene(device_);
    for (const auto& m : meshes) {
      RTCGeometry g = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_TRIANGLE);
      auto* vb = static_cast<float*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                             3 * sizeof(float), m.vertices.size()));
      auto* ib = static_cast<unsigned*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                                3 * sizeof(unsigned), m.triangles.size()));
      for (std::size_t i = 0; i < m.vertices.size(); ++i)
        for (int k = 0; k < 3; ++k) vb[3 * i + std::size_t(k)] = float(m.vertices[i][k]);
      for (std::size_t i = 0; i < m.triangles.size(); ++i)
        for (int k = 0; k < 3; ++k) ib[3 * i + std::size_t(k)] = unsigned(m.triangles[i][std::size_t(k)]);
      rtcCommitGeometry(g);
      rtcAttachGeometry(scene_, g);
      rtcReleaseGeometry(g);
    }
    rtcCommitScene(scene_);
  }
  ~OccluderScene() {
    if (scene_) rtcReleaseScene(scene_);
  }
  bool blocked(const Eigen::Vector3d& from, const Eigen::Vector3d& to) const {
    if (!scene_) return false;
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    RTCRay ray{};
    const Eigen::Vector3d d = to - from;
    ray.org_x = float(from.x());
    ray.org_y = float(from.y());
    ray.org_z = float(from.z());
    ray.dir_x = float(d.x());
    ray.dir_y = float(d.y());
    ray.dir_z = float(d.z());
    ray.tnear = 0;
    ray.tfar = 1;
    ray.mask = ~0u;
    rtcOccluded1(scene_, &ctx, &ray);
    return ray.tfar < 0;
  }

 private:
  RTCDevice device_ = nullptr;
  RTCScene scene_ = nullptr;
};

}  // namespace mocap::carve

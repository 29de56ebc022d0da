#include "mocap/carve/components.h"

#include <vector>

namespace mocap::carve {

VoxelGrid largest_component(const VoxelGrid& g) {
  VoxelGrid best(g.origin(), g.voxel_size(), g.dims());
  VoxelGrid seen(g.origin(), g.voxel_size(), g.dims());
  std::vector<Eigen::Vector3i> stack, members, best_members;
  const Eigen::Vector3i steps[6] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  for (int y = 0; y < g.ny(); ++y)
    for (int x = 0; x < g.nx(); ++x)
      for (int z = 0; z < g.nz(); ++z) {
        if (!g.get(x, y, z) || seen.get(x, y, z)) continue;
        members.clear();
        stack.assign(1, {x, y, z});
        seen.set(x, y, z);
        while (!stack.empty()) {
          const Eigen::Vector3i p = stack.back();
          stack.pop_back();
          members.push_back(p);
          for (const auto& s : steps) {
            const Eigen::Vector3i q = p + s;
            if ((q.array() < 0).any() || (q.array() >= g.dims().array()).any()) continue;
            if (g.get(q.x(), q.y(), q.z()) && !seen.get(q.x(), q.y(), q.z())) {
              seen.set(q.x(), q.y(), q.z());
              stack.push_back(q);
            }
          }
        }
        if (members.size() > best_members.size()) best_members.swap(members);
      }
  for (const auto& p : best_members) best.set(p.x(), p.y(), p.z());
  return best;
}

}  // namespace mocap::carve

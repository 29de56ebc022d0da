// BVH text: parse, forward kinematics of the first and last frames, the joint map.
#include "fuzz_entry.h"
#include "mocap/bvh.h"
#include "mocap/error.h"
#include "mocap/retarget.h"

MOCAP_FUZZ_TARGET(bvh) {
  try {
    const mocap::BvhMotion m = mocap::parse_bvh(mocap::fuzz::text(data, size), "fuzz.bvh");
    if (m.frames() > 0) {
      (void)m.positions(0);
      (void)m.rotations(m.frames() - 1);
    }
    (void)mocap::map_bvh_joints(m);
  } catch (const mocap::Error&) {
  }
  return 0;
}

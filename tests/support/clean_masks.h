// The renderer options of the silhouette tests (test_calibration, test_pose_refine): the subject
// alone, no room and no noise, so that a mask is exactly the Embree renderer's silhouette.
#pragma once

#include "mocap/pipeline/render.h"

namespace mocap::test {

inline pipeline::RenderOptions clean_masks() {
  pipeline::RenderOptions ro;
  ro.room = false;
  ro.noise_sigma = 0;
  return ro;
}

}  // namespace mocap::test

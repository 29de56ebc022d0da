// OpenCV FileStorage calibrations (.yml): a camera's file, and a camera's extrinsics.
#include "fuzz_opencv.h"

MOCAP_FUZZ_TARGET(opencv_yml) {
  mocap::fuzz::opencv_camera_files(".yml", data, size);
  return 0;
}

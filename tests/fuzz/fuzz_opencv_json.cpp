// OpenCV FileStorage calibrations (.json): a camera's file, and a camera's extrinsics.
#include "fuzz_opencv.h"

MOCAP_FUZZ_TARGET(opencv_json) {
  mocap::fuzz::opencv_camera_files(".json", data, size);
  return 0;
}

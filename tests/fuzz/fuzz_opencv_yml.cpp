// OpenCV FileStorage calibrations (.yml).
#include "fuzz_entry.h"
#include "mocap/camera.h"
#include "mocap/error.h"

MOCAP_FUZZ_TARGET(opencv_yml) {
  try {
    const mocap::Camera c = mocap::read_opencv_camera(mocap::fuzz::write("x.yml", data, size));
    (void)c.pixel_ray({1, 1});
  } catch (const mocap::Error&) {
  }
  return 0;
}

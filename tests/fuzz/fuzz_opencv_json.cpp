// OpenCV FileStorage calibrations (.json).
#include "fuzz_entry.h"
#include "mocap/camera.h"
#include "mocap/error.h"

MOCAP_FUZZ_TARGET(opencv_json) {
  try {
    const mocap::Camera c = mocap::read_opencv_camera(mocap::fuzz::write("x.json", data, size));
    (void)c.pixel_ray({1, 1});
  } catch (const mocap::Error&) {
  }
  // The same bytes as the extrinsics of a well-formed intrinsics file.
  static const std::string intrinsics =
      "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\ncamera_matrix: !!opencv-matrix\n"
      "   rows: 3\n   cols: 3\n   dt: d\n   data: [ 500., 0., 320., 0., 500., 240., 0., 0., 1. ]\n";
  try {
    const auto intr = mocap::fuzz::write("intrinsics.yml", reinterpret_cast<const std::uint8_t*>(intrinsics.data()),
                                         intrinsics.size());
    const mocap::Camera c = mocap::read_opencv_camera(intr, mocap::fuzz::write("pose.json", data, size));
    (void)c.pixel_ray({1, 1});
  } catch (const mocap::Error&) {
  }
  return 0;
}

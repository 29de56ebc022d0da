// What the two OpenCV FileStorage harnesses (.yml, .json) share: the input read as a camera's
// file, and as the extrinsics of a well-formed intrinsics file (dataset.toml's `extrinsics`).
#pragma once

#include "fuzz_entry.h"
#include "mocap/camera.h"
#include "mocap/error.h"

#include <string>

namespace mocap::fuzz {

inline void opencv_camera_files(const std::string& extension, const std::uint8_t* data, std::size_t size) {
  try {
    const Camera c = read_opencv_camera(write("x" + extension, data, size));
    (void)c.pixel_ray({1, 1});
  } catch (const Error&) {
  }
  static const std::string intrinsics =
      "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\ncamera_matrix: !!opencv-matrix\n"
      "   rows: 3\n   cols: 3\n   dt: d\n   data: [ 500., 0., 320., 0., 500., 240., 0., 0., 1. ]\n";
  try {
    const auto intr =
        write("intrinsics.yml", reinterpret_cast<const std::uint8_t*>(intrinsics.data()), intrinsics.size());
    const Camera c = read_opencv_camera(intr, write("pose" + extension, data, size));
    (void)c.pixel_ray({1, 1});
  } catch (const Error&) {
  }
}

}  // namespace mocap::fuzz

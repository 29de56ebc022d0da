// dataset.toml, in a folder with one valid calibration and one mask it may refer to.
#include "fuzz_entry.h"
#include "mocap/camera.h"
#include "mocap/dataset.h"
#include "mocap/error.h"

MOCAP_FUZZ_TARGET(dataset) {
  const auto dir = mocap::fuzz::scratch() / "dataset";
  static const bool ready = [&] {
    std::filesystem::create_directories(dir / "calib");
    mocap::write_opencv_camera(mocap::look_at("C1", {2.5, 2.2, 2.5}, {0, 0, 0.9}, 584, 640, 480),
                               dir / "calib" / "C1.yml");
    return true;
  }();
  (void)ready;
  std::filesystem::remove(dir / "dataset.toml");
  mocap::fuzz::write("dataset/dataset.toml", data, size);
  try {
    const mocap::Dataset d = mocap::Dataset::load(dir);
    if (!d.cameras.empty()) (void)d.mask_path(0, d.frames - 1);
  } catch (const mocap::Error&) {
  }
  return 0;
}

// Pose CSVs (ground-truth angles, initial poses) against the default body.
#include "fuzz_entry.h"
#include "mocap/dataset.h"
#include "mocap/error.h"

MOCAP_FUZZ_TARGET(poses_csv) {
  static const mocap::BodyModel body = mocap::BodyModel::load(mocap::fuzz::config_dir() / "body" / "default.toml");
  try {
    (void)mocap::read_poses_csv(mocap::fuzz::write("poses.csv", data, size), body);
  } catch (const mocap::Error&) {
  }
  return 0;
}

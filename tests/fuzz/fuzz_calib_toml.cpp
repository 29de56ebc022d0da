// Pose2Sim and anipose Calib.toml rig calibrations, and the Pose2Sim writer on what they give.
#include "fuzz_entry.h"
#include "mocap/calibration.h"
#include "mocap/error.h"

MOCAP_FUZZ_TARGET(calib_toml) {
  try {
    const auto file = mocap::fuzz::write("Calib.toml", data, size);
    if (!mocap::is_rig_calibration(file)) return 0;
    const auto cams = mocap::read_rig_calibration(file);
    for (const mocap::Camera& c : cams) (void)c.project({0, 0, 1});
    mocap::write_pose2sim_calibration(cams, mocap::fuzz::scratch() / "again.toml");
    (void)mocap::read_rig_calibration(mocap::fuzz::scratch() / "again.toml");
  } catch (const mocap::Error&) {
  }
  return 0;
}

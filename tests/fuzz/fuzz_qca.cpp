// Qualisys .qca.txt rig calibrations (XML), recognised by content.
#include "fuzz_entry.h"
#include "mocap/calibration.h"
#include "mocap/error.h"

MOCAP_FUZZ_TARGET(qca) {
  try {
    const auto file = mocap::fuzz::write("rig.qca.txt", data, size);
    if (!mocap::is_rig_calibration(file)) return 0;
    for (const mocap::Camera& c : mocap::read_rig_calibration(file)) (void)c.project({0, 0, 1});
  } catch (const mocap::Error&) {
  }
  return 0;
}

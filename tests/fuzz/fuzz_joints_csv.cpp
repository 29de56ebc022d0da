// Ground-truth joints CSV.
#include "fuzz_entry.h"
#include "mocap/dataset.h"
#include "mocap/error.h"

MOCAP_FUZZ_TARGET(joints_csv) {
  try {
    (void)mocap::read_joints_csv(mocap::fuzz::write("joints.csv", data, size));
  } catch (const mocap::Error&) {
  }
  return 0;
}

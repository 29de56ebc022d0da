// mocap-synth's rig files.
#include "common/synth.h"
#include "fuzz_entry.h"
#include "mocap/error.h"

MOCAP_FUZZ_TARGET(rig) {
  try {
    (void)mocap::tools::load_rig(mocap::fuzz::write("rig.toml", data, size));
  } catch (const mocap::Error&) {
  }
  return 0;
}

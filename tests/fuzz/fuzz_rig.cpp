// mocap-synth's rig files.
#include "mocap/pipeline/synth.h"
#include "fuzz_entry.h"
#include "mocap/error.h"

MOCAP_FUZZ_TARGET(rig) {
  try {
    (void)mocap::pipeline::load_rig(mocap::fuzz::write("rig.toml", data, size));
  } catch (const mocap::Error&) {
  }
  return 0;
}

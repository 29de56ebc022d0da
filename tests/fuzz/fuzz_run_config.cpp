// mocap-run's run config.
#include "mocap/pipeline/run_config.h"
#include "fuzz_entry.h"
#include "mocap/error.h"

MOCAP_FUZZ_TARGET(run_config) {
  try {
    const mocap::pipeline::RunConfig rc = mocap::pipeline::read_run_config(mocap::fuzz::write("run.toml", data, size));
    rc.file.check_unused();
  } catch (const mocap::Error&) {
  }
  return 0;
}

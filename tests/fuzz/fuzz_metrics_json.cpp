// metrics.json as mocap-eval reads it (RunMetrics), then written again.
#include "mocap/pipeline/run_metrics.h"
#include "fuzz_entry.h"
#include "mocap/error.h"

MOCAP_FUZZ_TARGET(metrics_json) {
  try {
    const mocap::pipeline::RunMetrics m =
        mocap::pipeline::RunMetrics::from_json(mocap::fuzz::text(data, size), "fuzz.json");
    (void)m.to_json();
  } catch (const mocap::Error&) {
  }
  return 0;
}

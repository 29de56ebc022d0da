// TRC marker files: parse, then every marker of the first and last frames.
#include "fuzz_entry.h"
#include "mocap/error.h"
#include "mocap/trc.h"

MOCAP_FUZZ_TARGET(trc) {
  try {
    const mocap::TrcData d = mocap::parse_trc(mocap::fuzz::text(data, size), "fuzz.trc");
    if (d.frames() > 0)
      for (int f : {0, d.frames() - 1})
        for (int m = 0; m < int(d.markers.size()); ++m) (void)d.at(f, m);
  } catch (const mocap::Error&) {
  }
  return 0;
}

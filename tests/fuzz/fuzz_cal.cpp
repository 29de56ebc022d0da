// Bouguet .cal calibrations (HumanEva-I's 22 numbers, bodytrack's 25).
#include "fuzz_entry.h"
#include "mocap/camera.h"
#include "mocap/error.h"

MOCAP_FUZZ_TARGET(cal) {
  try {
    const mocap::Camera c = mocap::read_bouguet_cal(mocap::fuzz::write("x.cal", data, size), 0.001, 640, 480);
    (void)c.pixel_ray({320, 240});
    (void)c.project({0, 0, 1});
  } catch (const mocap::Error&) {
  }
  return 0;
}

#include "mocap/carve/embree.h"

#include "mocap/error.h"

#include <fmt/format.h>

#include <memory>
#include <string>

namespace mocap::carve {

namespace {

// The error callback runs on the thread that made the failing call.
thread_local RTCError t_error = RTC_ERROR_NONE;
thread_local std::string t_message;

void on_error(void*, RTCError code, const char* message) {
  t_error = code;
  t_message = message ? message : "";
}

struct Device {
  RTCDevice device = nullptr;
  Device() {
    device = rtcNewDevice(nullptr);
    if (!device) throw Error(fmt::format("Embree: cannot create a device (error {})", int(rtcGetDeviceError(nullptr))));
    rtcSetDeviceErrorFunction(device, on_error, nullptr);
  }
  ~Device() { rtcReleaseDevice(device); }
};

}  // namespace

RTCDevice embree_device() {
  static const Device d;  // C++ guarantees one initialisation, even with several threads
  return d.device;
}

void embree_check(const char* who, const char* what) {
  const RTCError polled = rtcGetDeviceError(embree_device());
  const RTCError e = t_error != RTC_ERROR_NONE ? t_error : polled;
  if (e == RTC_ERROR_NONE) return;
  const std::string message = t_message.empty() ? "no message" : t_message;
  t_error = RTC_ERROR_NONE;
  t_message.clear();
  throw Error(fmt::format("{}: Embree failed while {}: {} (error {})", who, what, message, int(e)));
}

}  // namespace mocap::carve

// The process's one Embree device, shared by the carver, the occluders and the renderer, with
// one error callback: Embree's errors become mocap::Error with Embree's own message.
#pragma once

#include <embree3/rtcore.h>

namespace mocap::carve {

/// Created on first use (thread-safe), released at exit. Throws mocap::Error if Embree cannot
/// start (an unsupported CPU, say).
RTCDevice embree_device();

/// Throws mocap::Error "<who>: Embree failed while <what>: <Embree's message> (error N)" when
/// Embree reported an error on this thread since the last check.
void embree_check(const char* who, const char* what);

}  // namespace mocap::carve

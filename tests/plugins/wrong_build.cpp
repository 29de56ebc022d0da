// A plugin built against another mocap / compiler / standard library.
#include "mocap/plugin.h"
static const mocap_plugin_info info = {MOCAP_PLUGIN_ABI_VERSION,
                                       sizeof(mocap_plugin_info),
                                       MOCAP_PLUGIN_KIND_FILTER,
                                       "wrong_build",
                                       "mocap 0.0.1; gcc 4; libstdc++ 4",
                                       "stale build",
                                       nullptr,
                                       nullptr};
extern "C" __attribute__((visibility("default"))) const mocap_plugin_info* mocap_plugin_entry(void) { return &info; }

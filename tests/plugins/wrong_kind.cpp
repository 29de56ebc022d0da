// A plugin of another kind than a filter.
#include "mocap/plugin.h"
static const mocap_plugin_info info = {MOCAP_PLUGIN_ABI_VERSION,
                                       sizeof(mocap_plugin_info),
                                       7u,
                                       "wrong_kind",
                                       MOCAP_BUILD_ID,
                                       "not a filter",
                                       nullptr,
                                       nullptr};
extern "C" __attribute__((visibility("default"))) const mocap_plugin_info* mocap_plugin_entry(void) { return &info; }

// A plugin that claims an ABI version this mocap does not speak.
#include "mocap/plugin.h"
static const mocap_plugin_info info = {
    999u,   sizeof(mocap_plugin_info), MOCAP_PLUGIN_KIND_FILTER, "bad_abi", MOCAP_BUILD_ID, "wrong ABI", nullptr,
    nullptr};
extern "C" __attribute__((visibility("default"))) const mocap_plugin_info* mocap_plugin_entry(void) { return &info; }

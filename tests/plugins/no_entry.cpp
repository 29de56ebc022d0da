// A shared library that is not a mocap plugin: it has no mocap_plugin_entry symbol.
extern "C" __attribute__((visibility("default"))) int some_other_function(void) { return 42; }

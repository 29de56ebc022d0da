mocap_add_filter_plugin(hold SOURCES hold.cpp)

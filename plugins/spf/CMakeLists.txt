mocap_add_filter_plugin(spf SOURCES spf.cpp)

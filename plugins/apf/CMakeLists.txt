mocap_add_filter_plugin(apf SOURCES apf.cpp)

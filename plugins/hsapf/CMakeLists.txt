mocap_add_filter_plugin(hsapf SOURCES hsapf.cpp crossover.cpp)

# A third party's filter plugin, and a program of its own that runs mocap's pipeline, both
# built against an installed mocap.
cmake_minimum_required(VERSION 3.25)
project(mocap_outoftree LANGUAGES CXX)
find_package(mocap CONFIG REQUIRED)
mocap_add_filter_plugin(jitter SOURCES jitter.cpp)
add_executable(my_pipeline my_pipeline.cpp)
target_link_libraries(my_pipeline PRIVATE mocap::pipeline)

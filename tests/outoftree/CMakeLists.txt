# A third party's filter plugin, built against an installed mocap.
cmake_minimum_required(VERSION 3.25)
project(mocap_outoftree_plugin LANGUAGES CXX)
find_package(mocap CONFIG REQUIRED)
mocap_add_filter_plugin(jitter SOURCES jitter.cpp)

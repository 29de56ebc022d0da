add_library(mocap_carve SHARED
  src/carver.cpp
  src/components.cpp
  src/embree.cpp
  src/mesh.cpp
  src/reference.cpp
  src/segmentation.cpp
  src/silhouette.cpp)
add_library(mocap::carve ALIAS mocap_carve)
set_target_properties(mocap_carve PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
  CXX_VISIBILITY_PRESET default VISIBILITY_INLINES_HIDDEN OFF EXPORT_NAME carve)
target_include_directories(mocap_carve PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(mocap_carve
  PUBLIC mocap_core opencv_core opencv_video
  PRIVATE embree TBB::tbb fmt::fmt opencv_imgproc opencv_imgcodecs tinyobjloader::tinyobjloader mocap_warnings mocap_codegen)
install(TARGETS mocap_carve EXPORT mocapTargets LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/mocap DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.h")

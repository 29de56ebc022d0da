add_library(mocap_likelihood SHARED
  src/overlap_likelihood.cpp
  src/initial_pose.cpp
  src/posed_shape.cpp
  src/reference.cpp
  src/span_rasterizer.cpp)
add_library(mocap::likelihood ALIAS mocap_likelihood)
set_target_properties(mocap_likelihood PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
  CXX_VISIBILITY_PRESET default VISIBILITY_INLINES_HIDDEN OFF EXPORT_NAME likelihood)
target_include_directories(mocap_likelihood PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# errno is never read after math calls and no FP trap is enabled: without them sqrt and ceil
# vectorise. Neither changes a computed value.
target_compile_options(mocap_likelihood PRIVATE -fno-math-errno -fno-trapping-math)
target_link_libraries(mocap_likelihood PUBLIC mocap_core PRIVATE fmt::fmt mocap_warnings mocap_codegen)
install(TARGETS mocap_likelihood EXPORT mocapTargets LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/mocap DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.h")

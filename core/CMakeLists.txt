configure_file(include/mocap/version.h.in "${CMAKE_CURRENT_BINARY_DIR}/include/mocap/version.h" @ONLY)

add_library(mocap_core SHARED
  src/atomic_file.cpp
  src/body_model.cpp
  src/bodytrack.cpp
  src/bvh.cpp
  src/bvh_writer.cpp
  src/trc.cpp
  src/camera.cpp
  src/camera_io.cpp
  src/config.cpp
  src/dataset.cpp
  src/evaluator.cpp
  src/log.cpp
  src/particles.cpp
  src/plugin_loader.cpp
  src/retarget.cpp
  src/shbm.cpp
  src/voxel_grid.cpp)
add_library(mocap::core ALIAS mocap_core)
set_target_properties(mocap_core PROPERTIES OUTPUT_NAME mocap_core VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
  CXX_VISIBILITY_PRESET default VISIBILITY_INLINES_HIDDEN OFF EXPORT_NAME core)
target_include_directories(mocap_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(mocap_core PUBLIC cxx_std_20)
target_compile_definitions(mocap_core PRIVATE
  MOCAP_INSTALL_PLUGIN_DIR="${CMAKE_INSTALL_PREFIX}/${MOCAP_PLUGIN_INSTALL_DIR}")
# Public headers need Eigen and the (header-only) Random123; the rest stays private.
target_link_libraries(mocap_core
  PUBLIC Eigen3::Eigen $<BUILD_INTERFACE:Random123::Random123>
  PRIVATE TBB::tbb fmt::fmt tomlplusplus::tomlplusplus opencv_core ${CMAKE_DL_LIBS} mocap_warnings mocap_codegen)
if(Random123_INCLUDE_DIR)
  target_include_directories(mocap_core SYSTEM PUBLIC $<INSTALL_INTERFACE:${Random123_INCLUDE_DIR}>)
endif()

install(TARGETS mocap_core EXPORT mocapTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/mocap DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.h")
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/include/mocap/version.h" DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/mocap)

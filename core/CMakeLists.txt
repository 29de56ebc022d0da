configure_file(include/mocap/version.h.in "${CMAKE_CURRENT_BINARY_DIR}/include/mocap/version.h" @ONLY)

mocap_add_library(core
  SOURCES src/atomic_file.cpp src/body_model.cpp src/bodytrack.cpp src/calibration.cpp src/bvh.cpp src/bvh_writer.cpp src/camera.cpp
          src/camera_io.cpp src/config.cpp src/dataset.cpp src/evaluator.cpp src/log.cpp src/particles.cpp
          src/plugin_loader.cpp src/retarget.cpp src/shbm.cpp src/trc.cpp src/voxel_grid.cpp
  FUZZED src/bodytrack.cpp src/bvh.cpp src/calibration.cpp src/camera_io.cpp src/config.cpp
         src/dataset.cpp src/trc.cpp
  PUBLIC Eigen3::Eigen $<BUILD_INTERFACE:Random123::Random123>
  PRIVATE TBB::tbb fmt::fmt tomlplusplus::tomlplusplus opencv_core ${CMAKE_DL_LIBS})
# Public headers need Eigen and the (header-only) Random123; the rest stays private.
target_include_directories(mocap_core PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/include>)
target_compile_features(mocap_core PUBLIC cxx_std_20)
target_compile_definitions(mocap_core PRIVATE
  MOCAP_INSTALL_PLUGIN_DIR="${CMAKE_INSTALL_PREFIX}/${MOCAP_PLUGIN_INSTALL_DIR}")
if(Random123_INCLUDE_DIR)
  target_include_directories(mocap_core SYSTEM PUBLIC $<INSTALL_INTERFACE:${Random123_INCLUDE_DIR}>)
endif()
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/include/mocap/version.h" DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/mocap)
# The APF beta search's approximate exponential (particles.cpp) vectorises only when the
# compiler may evaluate both sides of its selects; values are unchanged (IEEE results, no
# reassociation: floating-point exceptions are not observed anywhere in mocap).
set_source_files_properties(src/particles.cpp PROPERTIES COMPILE_OPTIONS "-fno-trapping-math")

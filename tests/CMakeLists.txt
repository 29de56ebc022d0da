# One doctest executable per module, one CTest entry each.
set(MOCAP_SHARED_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH "Real data used by tests (read in place, never copied)")
add_library(mocap_test_main STATIC support/test_main.cpp)
target_link_libraries(mocap_test_main PUBLIC doctest::doctest mocap_core)
target_include_directories(mocap_test_main PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(mocap_test_main PUBLIC
  MOCAP_TEST_DATA_DIR="${MOCAP_SHARED_DATA_DIR}"
  MOCAP_TEST_CONFIG_DIR="${PROJECT_SOURCE_DIR}/configs"
  MOCAP_TEST_PLUGIN_DIR="${MOCAP_PLUGIN_OUTPUT_DIR}"
  MOCAP_TEST_BAD_PLUGIN_DIR="${CMAKE_CURRENT_BINARY_DIR}/plugins"
  MOCAP_TEST_BIN_DIR="${PROJECT_BINARY_DIR}/bin"
  MOCAP_TEST_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
  MOCAP_TEST_SCRATCH_DIR="${CMAKE_CURRENT_BINARY_DIR}/scratch"
  # Under the sanitizers every code path still runs, some on smaller inputs (test::kSanitized).
  $<$<BOOL:${MOCAP_SANITIZE}>:MOCAP_TEST_SANITIZED=1>)

# mocap_test(<module> SOURCES ... LIBRARIES ... [PARTS name...])
# One executable per module. With PARTS, one CTest entry per source file test_<name>.cpp
# (<module>_<name>), each in its own working folder, so that CTest runs them in parallel.
function(mocap_test module)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBRARIES;PARTS" ${ARGN})
  add_executable(test_${module} ${ARG_SOURCES})
  target_link_libraries(test_${module} PRIVATE mocap_test_main ${ARG_LIBRARIES} mocap_warnings mocap_codegen)
  if(NOT ARG_PARTS)
    add_test(NAME ${module} COMMAND test_${module})
  endif()
  foreach(part IN LISTS ARG_PARTS)
    set(dir "${CMAKE_CURRENT_BINARY_DIR}/work/${module}_${part}")
    file(MAKE_DIRECTORY "${dir}")
    add_test(NAME ${module}_${part} COMMAND test_${module} "--source-file=*test_${part}.cpp" WORKING_DIRECTORY "${dir}")
  endforeach()
endfunction()

add_subdirectory(plugins)

mocap_test(core
  SOURCES core/test_camera.cpp core/test_body_model.cpp core/test_config.cpp core/test_plugin_host.cpp
          core/test_rng.cpp core/test_evaluator.cpp core/test_voxel_grid.cpp core/test_bvh.cpp core/test_particles.cpp core/test_dataset.cpp core/test_retarget.cpp core/test_trc.cpp core/test_calibration.cpp
  LIBRARIES opencv_core opencv_calib3d fmt::fmt TBB::tbb mocap_plugin_hold_static)
add_dependencies(test_core mocap_plugin_hold test_plugins_bad)

# Installs mocap into a scratch prefix, builds tests/outoftree against it with
# find_package(mocap), and loads the plugin it makes.
add_test(NAME install_outoftree
  COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR} -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/outoftree
          -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/outoftree-work -DGENERATOR=${CMAKE_GENERATOR}
          -DCOMPILER=${CMAKE_CXX_COMPILER} "-DSANITIZE_FLAGS=$<$<BOOL:${MOCAP_SANITIZE}>:-fsanitize=address,undefined>"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/outoftree/run_test.cmake)
set_tests_properties(install_outoftree PROPERTIES TIMEOUT 300)

mocap_test(likelihood SOURCES likelihood/test_likelihood.cpp LIBRARIES mocap_likelihood)

mocap_test(carve SOURCES carve/test_carve.cpp LIBRARIES mocap_carve mocap_pipeline opencv_imgproc opencv_imgcodecs fmt::fmt)

mocap_test(plugins SOURCES plugins_module/test_plugins.cpp
  LIBRARIES mocap_pipeline mocap_likelihood fmt::fmt)
target_include_directories(test_plugins PRIVATE ${PROJECT_SOURCE_DIR}/plugins/hsapf)
target_sources(test_plugins PRIVATE ${PROJECT_SOURCE_DIR}/plugins/hsapf/crossover.cpp)
add_dependencies(test_plugins mocap_plugin_hold mocap_plugin_spf mocap_plugin_apf mocap_plugin_hsapf)

# A full disk, simulated: LD_PRELOADed by the fault tests (tests/support/disk_full.cpp).
add_library(test_disk_full MODULE support/disk_full.cpp)
set_target_properties(test_disk_full PROPERTIES PREFIX "" OUTPUT_NAME disk_full LIBRARY_OUTPUT_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}")
target_link_libraries(test_disk_full PRIVATE ${CMAKE_DL_LIBS})

mocap_test(tools SOURCES tools/test_run.cpp tools/test_outputs.cpp tools/test_rigs.cpp tools/test_noise.cpp tools/test_synth.cpp tools/test_eval.cpp tools/test_errors.cpp tools/test_video.cpp tools/test_import.cpp tools/test_calibration.cpp tools/test_pose_refine.cpp
  LIBRARIES mocap_pipeline opencv_imgcodecs opencv_imgproc opencv_videoio fmt::fmt PARTS run outputs rigs noise synth eval errors video import calibration pose_refine)
target_compile_definitions(test_tools PRIVATE MOCAP_TEST_DISK_FULL="${CMAKE_CURRENT_BINARY_DIR}/disk_full.so")
if(MOCAP_MPI AND MPIEXEC_EXECUTABLE)
  target_compile_definitions(test_tools PRIVATE MOCAP_TEST_MPIRUN="${MPIEXEC_EXECUTABLE}")
endif()
add_dependencies(test_tools test_disk_full test_plugins_bad mocap-run mocap-synth mocap-eval mocap-import mocap-bench mocap_plugin_spf mocap_plugin_apf mocap_plugin_hsapf)

add_subdirectory(fuzz)

# The code follows .clang-format (scripts/format.sh formats it).
find_program(MOCAP_CLANG_FORMAT clang-format)
if(MOCAP_CLANG_FORMAT)
  add_test(NAME format COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/format.sh --check WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(format PROPERTIES ENVIRONMENT "CLANG_FORMAT=${MOCAP_CLANG_FORMAT}")
endif()

# The longest entries start first (CTest has no timings of its own on a clean clone).
set_tests_properties(tools_eval tools_synth core carve tools_run tools_video PROPERTIES COST 1000)

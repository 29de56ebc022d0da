# Command-line programs, built into build/bin.
add_library(mocap_tool_common STATIC common/tool_main.cpp common/run_config.cpp common/scene.cpp common/pipeline.cpp common/outputs.cpp common/mask_noise.cpp common/render.cpp common/synth.cpp common/eval.cpp common/run_metrics.cpp common/gltf_writer.cpp)
target_include_directories(mocap_tool_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(mocap_tool_common PUBLIC
  MOCAP_SOURCE_CONFIG_DIR="${PROJECT_SOURCE_DIR}/configs"
  MOCAP_INSTALL_CONFIG_DIR="${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_DATADIR}/mocap/configs")
target_link_libraries(mocap_tool_common PUBLIC mocap_core mocap_likelihood mocap_carve opencv_core fmt::fmt CLI11::CLI11 nlohmann_json::nlohmann_json PRIVATE TinyGLTF::TinyGLTF embree TBB::tbb opencv_imgproc opencv_imgcodecs mocap_warnings mocap_codegen)

add_executable(mocap-run mocap_run.cpp)
target_link_libraries(mocap-run PRIVATE mocap_tool_common mocap_warnings mocap_codegen)

add_executable(mocap-synth mocap_synth.cpp)
target_link_libraries(mocap-synth PRIVATE mocap_tool_common mocap_warnings mocap_codegen)

add_executable(mocap-eval mocap_eval.cpp)
target_link_libraries(mocap-eval PRIVATE mocap_tool_common mocap_warnings mocap_codegen)
if(MOCAP_MPI)
  target_sources(mocap-eval PRIVATE common/eval_mpi.cpp)
  target_link_libraries(mocap-eval PRIVATE MPI::MPI_CXX)
  target_compile_definitions(mocap-eval PRIVATE MOCAP_WITH_MPI)
endif()

add_executable(mocap-bench mocap_bench.cpp bench/likelihood_bench.cpp bench/carve_bench.cpp)
target_link_libraries(mocap-bench PRIVATE mocap_tool_common mocap_carve TBB::tbb mocap_warnings mocap_codegen)

install(TARGETS mocap-run mocap-synth mocap-eval mocap-bench RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# Command-line programs, built into build/bin: thin mains over libmocap_pipeline.
foreach(tool run synth eval import)
  add_executable(mocap-${tool} mocap_${tool}.cpp)
  target_link_libraries(mocap-${tool} PRIVATE mocap_pipeline CLI11::CLI11 fmt::fmt mocap_warnings mocap_codegen)
endforeach()

add_executable(mocap-bench mocap_bench.cpp bench/likelihood_bench.cpp bench/carve_bench.cpp)
target_link_libraries(mocap-bench PRIVATE mocap_pipeline CLI11::CLI11 fmt::fmt nlohmann_json::nlohmann_json TBB::tbb
  mocap_warnings mocap_codegen)

install(TARGETS mocap-run mocap-synth mocap-eval mocap-import mocap-bench RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
target_include_directories(mocap-bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})

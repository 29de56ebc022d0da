# Fuzz harnesses for every parser a user feeds (docs/errors.md). In every build they are
# compiled into test_fuzz_regressions, which replays tests/fuzz/regressions/; with
# -DMOCAP_FUZZ=ON (the sanitize preset, clang) each is also a libFuzzer program fuzz_<name>,
# and a CTest entry fuzz_<name> fuzzes it for MOCAP_FUZZ_SECONDS (scripts/fuzz_target.sh).
set(MOCAP_FUZZ_TARGETS bvh cal opencv_yml opencv_json dataset run_config body joints_csv poses_csv rig trc metrics_json qca calib_toml)

add_library(mocap_fuzz_support STATIC fuzz_support.cpp)
target_compile_definitions(mocap_fuzz_support PUBLIC MOCAP_FUZZ_CONFIG_DIR="${PROJECT_SOURCE_DIR}/configs")
target_include_directories(mocap_fuzz_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(mocap_fuzz_support PUBLIC mocap_core mocap_pipeline PRIVATE mocap_warnings mocap_codegen mocap_fuzz_coverage)

set(harnesses)
foreach(t IN LISTS MOCAP_FUZZ_TARGETS)
  list(APPEND harnesses ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_${t}.cpp)
endforeach()
mocap_test(fuzz_regressions SOURCES test_fuzz_regressions.cpp ${harnesses} LIBRARIES mocap_fuzz_support)
target_compile_definitions(test_fuzz_regressions PRIVATE MOCAP_FUZZ_REGRESSION_DIR="${CMAKE_CURRENT_SOURCE_DIR}/regressions")

if(MOCAP_FUZZ)
  set(MOCAP_FUZZ_SECONDS 10 CACHE STRING "How long CTest fuzzes each harness")
  add_custom_target(fuzz_all)
  foreach(t IN LISTS MOCAP_FUZZ_TARGETS)
    add_executable(fuzz_${t} fuzz_${t}.cpp)
    target_compile_definitions(fuzz_${t} PRIVATE MOCAP_FUZZ_MAIN)
    target_link_libraries(fuzz_${t} PRIVATE mocap_fuzz_support mocap_codegen mocap_fuzz_coverage)
    target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
    add_dependencies(fuzz_all fuzz_${t})
    add_test(NAME fuzz_${t}
      COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/fuzz_target.sh $<TARGET_FILE_DIR:fuzz_${t}> ${PROJECT_BINARY_DIR}/fuzzing ${t} ${MOCAP_FUZZ_SECONDS})
    set_tests_properties(fuzz_${t} PROPERTIES LABELS fuzz TIMEOUT 300
      ENVIRONMENT "MOCAP_SHARED_DATA=${MOCAP_SHARED_DATA_DIR}")
  endforeach()
endif()

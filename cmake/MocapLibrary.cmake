# mocap_add_library(<name> SOURCES ... [FUZZED ...] [PUBLIC ...] [PRIVATE ...]): one of mocap's
# shared libraries, libmocap_<name>, exported as mocap::<name>, its headers under include/mocap/
# installed with it, every symbol visible (the libraries are mocap's API). FUZZED names the
# sources (among SOURCES) that hold parsers the fuzz harnesses drive: with MOCAP_FUZZ they are
# instrumented for libFuzzer's coverage, and the numeric code beside them is not.
function(mocap_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;FUZZED;PUBLIC;PRIVATE" ${ARGN})
  set(target mocap_${name})
  add_library(${target} SHARED ${ARG_SOURCES})
  add_library(mocap::${name} ALIAS ${target})
  set_target_properties(${target} PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
    CXX_VISIBILITY_PRESET default VISIBILITY_INLINES_HIDDEN OFF EXPORT_NAME ${name})
  target_include_directories(${target} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(${target} PUBLIC ${ARG_PUBLIC} PRIVATE ${ARG_PRIVATE} mocap_warnings mocap_codegen)
  if(MOCAP_FUZZ AND ARG_FUZZED)
    set_source_files_properties(${ARG_FUZZED} PROPERTIES COMPILE_OPTIONS -fsanitize=fuzzer-no-link)
  endif()
  install(TARGETS ${target} EXPORT mocapTargets
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  install(DIRECTORY include/mocap DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.h")
endfunction()

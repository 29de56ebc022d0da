# mocap_add_library(<name> SOURCES ... [PUBLIC ...] [PRIVATE ...]): one of mocap's shared
# libraries, libmocap_<name>, exported as mocap::<name>, its headers under include/mocap/
# installed with it, every symbol visible (the libraries are mocap's API).
function(mocap_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC;PRIVATE" ${ARGN})
  set(target mocap_${name})
  add_library(${target} SHARED ${ARG_SOURCES})
  add_library(mocap::${name} ALIAS ${target})
  set_target_properties(${target} PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
    CXX_VISIBILITY_PRESET default VISIBILITY_INLINES_HIDDEN OFF EXPORT_NAME ${name})
  target_include_directories(${target} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(${target} PUBLIC ${ARG_PUBLIC} PRIVATE ${ARG_PRIVATE} mocap_warnings mocap_codegen)
  if(name STREQUAL "core" OR name STREQUAL "pipeline")
    target_link_libraries(${target} PRIVATE $<BUILD_INTERFACE:mocap_fuzz_coverage>)
  endif()
  install(TARGETS ${target} EXPORT mocapTargets
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  install(DIRECTORY include/mocap DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.h")
endfunction()

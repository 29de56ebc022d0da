# mocap_add_filter_plugin(<name> SOURCES <src>... [LIBRARIES <lib>...])
#
# Builds the filter plugin <name> as a loadable module <name>.so in the plugin directory
# (build tree: lib/mocap/plugins; install tree: lib/mocap/plugins), exporting the one entry
# point that MOCAP_EXPORT_FILTER defines. Inside the mocap tree it also builds an object
# library mocap_plugin_<name>_static that registers the plugin statically, for unit tests.
function(mocap_add_filter_plugin name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBRARIES" ${ARGN})
  if(NOT ARG_SOURCES)
    message(FATAL_ERROR "mocap_add_filter_plugin(${name}): no SOURCES given")
  endif()
  if(TARGET mocap::core)
    set(_core mocap::core)
  else()
    set(_core mocap_core)
  endif()
  set(_target mocap_plugin_${name})
  add_library(${_target} MODULE ${ARG_SOURCES})
  target_link_libraries(${_target} PRIVATE ${_core} ${ARG_LIBRARIES})
  target_compile_definitions(${_target} PRIVATE MOCAP_PLUGIN_MODULE MOCAP_PLUGIN_NAME="${name}")
  set_target_properties(${_target} PROPERTIES
    PREFIX "" OUTPUT_NAME "${name}"
    CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
  if(DEFINED MOCAP_PLUGIN_OUTPUT_DIR)
    set_target_properties(${_target} PROPERTIES LIBRARY_OUTPUT_DIRECTORY "${MOCAP_PLUGIN_OUTPUT_DIR}")
  endif()
  if(TARGET mocap_warnings)
    target_link_libraries(${_target} PRIVATE mocap_warnings mocap_codegen)
  endif()
  if(DEFINED MOCAP_PLUGIN_INSTALL_DIR)
    # In-tree: also a statically registered copy for tests, and the install rule.
    add_library(${_target}_static OBJECT ${ARG_SOURCES})
    target_link_libraries(${_target}_static PUBLIC ${_core} ${ARG_LIBRARIES} PRIVATE mocap_warnings mocap_codegen)
    target_compile_definitions(${_target}_static PRIVATE MOCAP_PLUGIN_NAME="${name}")
    set_target_properties(${_target} PROPERTIES INSTALL_RPATH "$ORIGIN/../..")
    install(TARGETS ${_target} LIBRARY DESTINATION "${MOCAP_PLUGIN_INSTALL_DIR}")
  endif()
endfunction()

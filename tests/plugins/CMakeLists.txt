# Deliberately broken plugins, to prove the loader refuses them with a clear message.
set(_bad no_entry bad_abi wrong_kind wrong_build throws_on_create)
foreach(p IN LISTS _bad)
  add_library(test_plugin_${p} MODULE ${p}.cpp)
  target_link_libraries(test_plugin_${p} PRIVATE mocap_core)
  set_target_properties(test_plugin_${p} PROPERTIES PREFIX "" OUTPUT_NAME ${p}
    LIBRARY_OUTPUT_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}")
  target_compile_definitions(test_plugin_${p} PRIVATE MOCAP_PLUGIN_MODULE)
  list(APPEND _targets test_plugin_${p})
endforeach()
add_custom_target(test_plugins_bad DEPENDS ${_targets})
file(WRITE "${CMAKE_CURRENT_BINARY_DIR}/not_a_library.so" "this is text, not an ELF shared object\n")

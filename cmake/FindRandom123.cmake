# Random123 (D. E. Shaw Research) is header only and ships no CMake package; find its headers.
find_path(Random123_INCLUDE_DIR NAMES Random123/philox.h)
if(Random123_INCLUDE_DIR AND EXISTS "${Random123_INCLUDE_DIR}/Random123/features/compilerfeatures.h")
  file(STRINGS "${Random123_INCLUDE_DIR}/Random123/features/compilerfeatures.h" _r123_version
       REGEX "^#define R123_VERSION_(MAJOR|MINOR) ")
endif()
include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(Random123 REQUIRED_VARS Random123_INCLUDE_DIR)
if(Random123_FOUND AND NOT TARGET Random123::Random123)
  add_library(Random123::Random123 INTERFACE IMPORTED)
  set_target_properties(Random123::Random123 PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${Random123_INCLUDE_DIR}")
endif()

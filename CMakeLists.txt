cmake_minimum_required(VERSION 3.25)
project(mocap VERSION 0.1.0 DESCRIPTION "Markerless multi-camera human motion capture" LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_CXX_VISIBILITY_PRESET hidden)
set(CMAKE_VISIBILITY_INLINES_HIDDEN ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# Release means -O3 for every target, tools and benchmarks included.
string(REPLACE "-O2" "-O3" CMAKE_CXX_FLAGS_RELEASE "${CMAKE_CXX_FLAGS_RELEASE}")
string(REPLACE "-O2" "-O3" CMAKE_CXX_FLAGS_RELWITHDEBINFO "${CMAKE_CXX_FLAGS_RELWITHDEBINFO}")

option(MOCAP_WERROR "Treat warnings as errors" OFF)
option(MOCAP_NATIVE "Tune for this machine (-march=native); off by default so builds run on any x86-64" OFF)
option(MOCAP_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(MOCAP_FUZZ "Build the libFuzzer harnesses (clang; the sanitize preset)" OFF)
option(BUILD_TESTING "Build the test suite" ON)

list(APPEND CMAKE_MODULE_PATH "${PROJECT_SOURCE_DIR}/cmake")
include(GNUInstallDirs)
include(Versions)
include(Dependencies)
include(Warnings)
# MPI for mocap-eval across machines (docs/cluster.md): on when an MPI is found. OpenMPI ships
# no CMake package, so this one dependency comes through CMake's FindMPI module.
find_package(MPI COMPONENTS CXX QUIET)
option(MOCAP_MPI "mocap-eval runs suites across MPI ranks (needs MPI)" ${MPI_CXX_FOUND})
if(MOCAP_MPI AND NOT MPI_CXX_FOUND)
  message(FATAL_ERROR "MOCAP_MPI is on but no MPI was found (Debian: libopenmpi-dev openmpi-bin)")
endif()
include(MocapPlugin)
include(MocapLibrary)

# Layout of the build tree mirrors the install tree: bin/, lib/, lib/mocap/plugins/.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/bin")
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/lib")
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/lib")
set(MOCAP_PLUGIN_OUTPUT_DIR "${PROJECT_BINARY_DIR}/lib/mocap/plugins")
set(MOCAP_PLUGIN_INSTALL_DIR "${CMAKE_INSTALL_LIBDIR}/mocap/plugins")
set(CMAKE_INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")

add_subdirectory(core)
add_subdirectory(likelihood)
add_subdirectory(carve)
add_subdirectory(pipeline)
add_subdirectory(plugins)
add_subdirectory(tools)

if(BUILD_TESTING)
  enable_testing()
  add_subdirectory(tests)
endif()

install(DIRECTORY configs/ DESTINATION "${CMAKE_INSTALL_DATADIR}/mocap/configs")
include(CMakePackageConfigHelpers)
set(MOCAP_CMAKE_INSTALL_DIR "${CMAKE_INSTALL_LIBDIR}/cmake/mocap")
install(EXPORT mocapTargets NAMESPACE mocap:: DESTINATION "${MOCAP_CMAKE_INSTALL_DIR}")
configure_package_config_file(cmake/mocapConfig.cmake.in "${PROJECT_BINARY_DIR}/mocapConfig.cmake"
  INSTALL_DESTINATION "${MOCAP_CMAKE_INSTALL_DIR}" PATH_VARS MOCAP_PLUGIN_INSTALL_DIR)
write_basic_package_version_file("${PROJECT_BINARY_DIR}/mocapConfigVersion.cmake" COMPATIBILITY SameMinorVersion)
install(FILES "${PROJECT_BINARY_DIR}/mocapConfig.cmake" "${PROJECT_BINARY_DIR}/mocapConfigVersion.cmake"
  cmake/MocapPlugin.cmake cmake/Versions.cmake cmake/FindRandom123.cmake
  DESTINATION "${MOCAP_CMAKE_INSTALL_DIR}")

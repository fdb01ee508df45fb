cmake_minimum_required(VERSION 3.22)
project(ferroclimb VERSION 0.1.0 LANGUAGES C CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

option(FERROCLIMB_BUILD_TESTS "Build the tests" ON)
option(FERROCLIMB_BUILD_BENCH "Build the benchmarks" ON)

include(GNUInstallDirs)
set(FERROCLIMB_BUILDING ON)
include(cmake/FerroclimbDependencies.cmake)
include(cmake/FerroclimbPart.cmake)

# The source tree's data folders, compiled into the program so that it finds its stored scenes and configuration
# when run from the build tree; an installed program finds them under share/ferroclimb.
set(FERROCLIMB_SOURCE_DATA_DIR "${CMAKE_CURRENT_SOURCE_DIR}")
set(FERROCLIMB_INSTALL_DATA_DIR "${CMAKE_INSTALL_FULL_DATADIR}/ferroclimb")

add_subdirectory(core)
add_subdirectory(datasets)
add_subdirectory(perception)
add_subdirectory(mapping)
add_subdirectory(foothold_planner)
add_subdirectory(drivers)
add_subdirectory(locomotion)
add_subdirectory(sim)
add_subdirectory(closed_loop)
add_subdirectory(autonomy)
add_subdirectory(apps)

if(FERROCLIMB_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(FERROCLIMB_BUILD_BENCH)
  add_subdirectory(bench)
endif()

# Install and export a CMake package so that other projects can find_package(ferroclimb).
include(CMakePackageConfigHelpers)
install(EXPORT ferroclimbTargets NAMESPACE ferroclimb:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/ferroclimb)
configure_package_config_file(cmake/ferroclimbConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/ferroclimbConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/ferroclimb)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/ferroclimbConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/ferroclimbConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/ferroclimbConfigVersion.cmake
  cmake/FerroclimbDependencies.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/ferroclimb)
install(DIRECTORY config/ DESTINATION ${CMAKE_INSTALL_DATADIR}/ferroclimb/config)
install(DIRECTORY datasets/scenes/ DESTINATION ${CMAKE_INSTALL_DATADIR}/ferroclimb/datasets/scenes)

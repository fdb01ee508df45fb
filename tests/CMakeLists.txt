find_package(GTest REQUIRED)
include(GoogleTest)

# ferroclimb_add_tests(PART LIBS ...): GoogleTest executables built from tests/PART: test_PART from *_test.cpp, its
# tests labelled `unit`, and test_PART_regression from *regression_test.cpp (outcomes on the stored scenes), labelled
# `regression` (`ctest -L regression` runs only those); the CLOSED_LOOP files named, test_PART_closed_loop, labelled
# `closed_loop`.
function(ferroclimb_add_test_executable name label)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gmock GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE FERROCLIMB_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    FERROCLIMB_BINARY_DIR="${CMAKE_BINARY_DIR}" FERROCLIMB_PROGRAM="$<TARGET_FILE:ferroclimb>")
  # Tests that run the program (tests/common/program_test.h) need it built first.
  foreach(source ${ARG_SOURCES})
    file(STRINGS ${source} runs_program REGEX "program_test.h|FERROCLIMB_PROGRAM")
    if(runs_program)
      add_dependencies(${name} ferroclimb)
      break()
    endif()
  endforeach()
  gtest_discover_tests(${name} PROPERTIES LABELS ${label} DISCOVERY_TIMEOUT 120)
endfunction()

function(ferroclimb_add_tests part)
  cmake_parse_arguments(ARG "" "" "LIBS;CLOSED_LOOP" ${ARGN})
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/*_test.cpp)
  file(GLOB regression CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/*regression_test.cpp)
  if(regression)
    list(REMOVE_ITEM sources ${regression})
    ferroclimb_add_test_executable(test_${part}_regression regression SOURCES ${regression} LIBS ${ARG_LIBS})
  endif()
  # CLOSED_LOOP files (names in tests/PART) walk the robot in the simulation: test_PART_closed_loop, labelled
  # `closed_loop` (`ctest -L closed_loop`).
  if(ARG_CLOSED_LOOP)
    list(TRANSFORM ARG_CLOSED_LOOP PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/${part}/)
    list(REMOVE_ITEM sources ${ARG_CLOSED_LOOP})
    ferroclimb_add_test_executable(test_${part}_closed_loop closed_loop SOURCES ${ARG_CLOSED_LOOP} LIBS ${ARG_LIBS})
  endif()
  if(sources)
    ferroclimb_add_test_executable(test_${part} unit SOURCES ${sources} LIBS ${ARG_LIBS})
  endif()
endfunction()

ferroclimb_add_tests(core LIBS ferroclimb::core)
ferroclimb_add_tests(datasets LIBS ferroclimb::datasets)
ferroclimb_add_tests(perception LIBS ferroclimb::perception)
ferroclimb_add_tests(mapping LIBS ferroclimb::mapping ferroclimb_third_party_octomap opencv_core opencv_imgcodecs)
ferroclimb_add_tests(foothold_planner LIBS ferroclimb::foothold_planner ferroclimb::datasets yaml-cpp)
ferroclimb_add_tests(sim LIBS ferroclimb::sim ferroclimb::datasets ferroclimb::perception)
ferroclimb_add_tests(drivers LIBS ferroclimb::drivers)
ferroclimb_add_tests(locomotion LIBS ferroclimb::locomotion ferroclimb::datasets)
ferroclimb_add_tests(closed_loop LIBS ferroclimb::closed_loop ferroclimb::datasets ferroclimb::sim
  ferroclimb::locomotion ferroclimb::foothold_planner
  CLOSED_LOOP corner_plan_sim_test.cpp weak_steel_test.cpp estimated_state_sim_test.cpp
  plan_handover_test.cpp magnet_release_test.cpp release_support_test.cpp
  touchdown_approach_test.cpp edge_press_test.cpp)
ferroclimb_add_tests(apps LIBS ferroclimb::core nlohmann_json::nlohmann_json
  CLOSED_LOOP bench_walk_cli_test.cpp climb_cli_test.cpp bench_climb_cli_test.cpp)

# The install rule and the exported package config: a separate project builds against the installed tree.
add_test(NAME Install.FindPackageFromAnotherProject
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install/check_install.sh ${CMAKE_BINARY_DIR} ${CMAKE_SOURCE_DIR})
set_tests_properties(Install.FindPackageFromAnotherProject PROPERTIES LABELS install TIMEOUT 600 RUN_SERIAL ON)

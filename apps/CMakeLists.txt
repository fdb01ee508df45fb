# One file per subcommand (apps/*_command.cpp), registered in main.cpp.
file(GLOB FERROCLIMB_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(ferroclimb ${FERROCLIMB_APP_SOURCES})
target_link_libraries(ferroclimb PRIVATE ferroclimb::core ferroclimb::datasets ferroclimb::perception
  ferroclimb::mapping ferroclimb::foothold_planner ferroclimb::sim ferroclimb::closed_loop ferroclimb::locomotion ferroclimb::autonomy
  ferroclimb_benchmarks CLI11::CLI11
  nlohmann_json::nlohmann_json opencv_core opencv_imgproc opencv_imgcodecs)
target_compile_definitions(ferroclimb PRIVATE FERROCLIMB_SOURCE_DATA_DIR="${FERROCLIMB_SOURCE_DATA_DIR}"
  FERROCLIMB_INSTALL_DATA_DIR="${FERROCLIMB_INSTALL_DATA_DIR}")
target_compile_options(ferroclimb PRIVATE -Wall -Wextra)
install(TARGETS ferroclimb EXPORT ferroclimbTargets RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

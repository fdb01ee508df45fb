add_executable(ferroclimb main.cpp dataset_command.cpp)
target_link_libraries(ferroclimb PRIVATE ferroclimb::core ferroclimb::datasets ferroclimb::sim CLI11::CLI11
  nlohmann_json::nlohmann_json opencv_core opencv_imgproc opencv_imgcodecs)
target_compile_definitions(ferroclimb PRIVATE FERROCLIMB_SOURCE_DATA_DIR="${FERROCLIMB_SOURCE_DATA_DIR}"
  FERROCLIMB_INSTALL_DATA_DIR="${FERROCLIMB_INSTALL_DATA_DIR}")
target_compile_options(ferroclimb PRIVATE -Wall -Wextra)
install(TARGETS ferroclimb EXPORT ferroclimbTargets RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

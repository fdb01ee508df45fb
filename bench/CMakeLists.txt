# Benchmarks are programs, not tests. Each prints its figure beside a baseline measured in the same run.
find_package(benchmark REQUIRED)

add_executable(bench_leg_ik leg_ik_bench.cpp)
target_link_libraries(bench_leg_ik PRIVATE ferroclimb::core benchmark::benchmark)
target_compile_definitions(bench_leg_ik PRIVATE FERROCLIMB_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

# The benchmarks behind `ferroclimb bench NAME` (bench/src/*.cpp), a library linked into the ferroclimb program.
# OctoMap is for the mapping benchmark's plain insertPointCloud baseline.
file(GLOB FERROCLIMB_BENCHMARK_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(ferroclimb_benchmarks STATIC ${FERROCLIMB_BENCHMARK_SOURCES})
target_include_directories(ferroclimb_benchmarks PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ferroclimb_benchmarks PUBLIC ferroclimb::core
  PRIVATE ferroclimb::datasets ferroclimb::perception ferroclimb::mapping ferroclimb::foothold_planner ferroclimb::sim
  ferroclimb::locomotion ferroclimb::closed_loop nlohmann_json::nlohmann_json
  Ceres::ceres   ferroclimb_third_party_pcl ferroclimb_third_party_octomap CLI11::CLI11)
target_compile_definitions(ferroclimb_benchmarks PRIVATE FERROCLIMB_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
target_compile_options(ferroclimb_benchmarks PRIVATE -Wall -Wextra -Wno-unused-parameter)

# The mapping benchmark as a program of its own too (build-tree use before `ferroclimb bench mapping`).
add_executable(bench_mapping mapping_bench_main.cpp)
target_link_libraries(bench_mapping PRIVATE ferroclimb_benchmarks)

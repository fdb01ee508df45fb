# Benchmarks are programs, not tests. Each prints its figure beside a baseline measured in the same run.
find_package(benchmark REQUIRED)

add_executable(bench_leg_ik leg_ik_bench.cpp)
target_link_libraries(bench_leg_ik PRIVATE ferroclimb::core benchmark::benchmark)
target_compile_definitions(bench_leg_ik PRIVATE FERROCLIMB_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

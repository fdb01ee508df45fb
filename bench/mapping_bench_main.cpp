// The mapping benchmark as a program of its own, for use before and beside `ferroclimb bench
// mapping`:  build/bench/bench_mapping [--scene wall_to_ceiling] [--frames 30] ...
#include <string>
#include <vector>

#include "ferroclimb/bench/benchmarks.h"

int main(int argc, char** argv) {
  return ferroclimb::bench::runMappingBench(std::vector<std::string>(argv + 1, argv + argc));
}

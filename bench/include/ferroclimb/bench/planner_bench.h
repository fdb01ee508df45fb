#pragma once
// `ferroclimb bench planner`: the foothold planner beside the published heuristic (fixed
// front–hind foot distance, fixed six-step corner pattern) on the same randomised scene variants
// (datasets/scene_variants.h), every found plan of either judged by the independent checker.

#include <string>
#include <vector>

namespace ferroclimb::bench {

/// Runs the benchmark: prints the table on stdout, progress on stderr, and writes
/// DIR/planner_bench.json (and each variant's scene under DIR/variants/) with --out DIR. Returns 0,
/// or 1 when a plan of ours was rejected by the checker. Throws InputError on bad arguments.
int runPlannerBench(const std::vector<std::string>& args);

}  // namespace ferroclimb::bench

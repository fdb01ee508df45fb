#pragma once
// `ferroclimb bench climb`: autonomous climbs (`ferroclimb climb`: the robot's own camera, map,
// replanning and MPC, from an empty map) on the seeded scene variants of the corner families and
// of floor_wall_ceiling (datasets/scene_variants.h). The baseline, on the same variant in the same
// run: the foothold planner's plan on the scene's true surfaces (`ferroclimb plan`) walked by the
// same MPC in the same simulation (`ferroclimb sim --plan`), i.e. the climb with the whole
// structure known in advance. Every climb and every baseline walk runs as a child process of this
// program (up to --jobs at once), so a crash or a hang of one is recorded and the others go on.

#include <string>
#include <vector>

namespace ferroclimb::bench {

/// Runs the benchmark: a table per family on stdout, one progress line per finished run on
/// stderr; with --out DIR, DIR/climb_bench.json (rewritten after every run), the variants' scene
/// files (DIR/variants/) and every run's own folder (DIR/climb/, DIR/known_map/). Returns 0, or 1
/// when a climb fell. Throws InputError on bad arguments.
int runClimbBench(const std::vector<std::string>& args);

}  // namespace ferroclimb::bench

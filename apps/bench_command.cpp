// ferroclimb bench NAME [ARGS...]: the benchmarks of bench/, each beside its baseline in one run.

#include <algorithm>
#include <iostream>
#include <memory>

#include "commands.h"
#include "ferroclimb/bench/benchmarks.h"
#include "ferroclimb/bench/climb_bench.h"
#include "ferroclimb/bench/planner_bench.h"
#include "ferroclimb/bench/walk_bench.h"
#include "ferroclimb/core/errors.h"

namespace ferroclimb::apps {

void addBenchCommand(CLI::App& app) {
  auto name = std::make_shared<std::string>();
  CLI::App* cmd = app.add_subcommand("bench",
                                     "benchmarks beside their baselines: perception, mapping, mpc, "
                                     "planner, walk, estimator, climb "
                                     "(bench walk --help, bench climb --help: their options)");
  cmd->add_option("name", *name, "perception | mapping | mpc | planner | walk | estimator | climb");
  // Everything after NAME belongs to that benchmark (e.g. --quick), --help too: the benchmark
  // that has its own help prints it, the others print this one.
  cmd->prefix_command();
  cmd->set_help_flag();
  cmd->callback([cmd, name] {
    const std::vector<std::string> rest = cmd->remaining();
    const auto args = &rest;
    const bool help = std::find(rest.begin(), rest.end(), "--help") != rest.end() ||
                      std::find(rest.begin(), rest.end(), "-h") != rest.end();
    if (help && *name != "walk" && *name != "climb") {
      std::cout << cmd->help();
      return;
    }
    if (name->empty())
      throw InputError(
          "bench: name a benchmark (perception|mapping|mpc|planner|walk|estimator|climb)");
    std::vector<std::string> forwarded = {"--data", dataDir()};
    forwarded.insert(forwarded.end(), args->begin(), args->end());
    int code = 0;
    if (*name == "perception") {
      code = bench::runPerceptionBench(forwarded);
    } else if (*name == "mapping") {
      code = bench::runMappingBench(*args);
    } else if (*name == "mpc") {
      code = bench::runMpcBench(*args);
    } else if (*name == "planner") {
      // Bad arguments leave as InputError (exit 2, one line); 1: a plan of ours was rejected.
      code = bench::runPlannerBench(*args);
    } else if (*name == "walk") {
      // The planner's plans walked in the simulation; 1: a walk of one of our plans fell.
      code = bench::runWalkBench(forwarded);
    } else if (*name == "climb") {
      // Autonomous climbs beside the known-map walks; 1: a climb fell.
      code = bench::runClimbBench(forwarded);
    } else if (*name == "estimator") {
      code = bench::runEstimatorBench(*args);
    } else {
      throw InputError("bench: unknown benchmark '" + *name +
                       "' (expected perception|mapping|mpc|planner|walk|estimator|climb)");
    }
    if (code != 0 && *name == "walk")
      throw RunError("bench walk: a walk of one of our plans fell (see the table)");
    if (code != 0 && *name == "climb") throw RunError("bench climb: a climb fell (see the table)");
    if (code != 0) throw RunError("bench " + *name + " failed");
  });
}

}  // namespace ferroclimb::apps

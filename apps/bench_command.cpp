// ferroclimb bench NAME [ARGS...]: the benchmarks of bench/, each beside its baseline in one run.

#include <memory>

#include "commands.h"
#include "ferroclimb/bench/benchmarks.h"
#include "ferroclimb/bench/planner_bench.h"
#include "ferroclimb/core/errors.h"

namespace ferroclimb::apps {

void addBenchCommand(CLI::App& app) {
  auto name = std::make_shared<std::string>();
  CLI::App* cmd = app.add_subcommand(
      "bench", "benchmarks beside their baselines: perception, mapping, mpc, planner");
  cmd->add_option("name", *name, "perception | mapping | mpc | planner")->required();
  // Everything after NAME belongs to that benchmark (e.g. --quick).
  cmd->prefix_command();
  cmd->callback([cmd, name] {
    const std::vector<std::string> rest = cmd->remaining();
    const auto args = &rest;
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
    } else {
      throw InputError("bench: unknown benchmark '" + *name +
                       "' (expected perception|mapping|mpc|planner)");
    }
    if (code != 0) throw RunError("bench " + *name + " failed");
  });
}

}  // namespace ferroclimb::apps

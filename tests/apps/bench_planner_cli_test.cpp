// `ferroclimb bench planner`: a small run plans two variants of two families with our planner and
// the heuristic, prints the table, writes planner_bench.json with the figures per family and per
// variant and the variants' scenes; bad arguments exit 2 naming what is wrong.

#include <nlohmann/json.hpp>

#include "common/program_test.h"

namespace ferroclimb::test {
namespace {

class BenchPlannerCli : public ProgramTest {};

TEST_F(BenchPlannerCli, PlansTwoVariantsOfTwoFamiliesWithBothPlanners) {
  const Result r = run(
      "bench planner --variants 2 --families wall,non_steel_gap --time-budget 4 --seed 3 --out " +
      path("out"));
  ASSERT_TRUE(r.exit_code == 0 || r.exit_code == 1) << r.err;
  const auto j = nlohmann::json::parse(read(path("out/planner_bench.json")));
  EXPECT_EQ(j["variants_per_family"], 2);
  EXPECT_EQ(j["seed"], 3);
  ASSERT_EQ(j["variants"].size(), 4u);
  for (const auto& v : j["variants"]) {
    for (const char* planner : {"ours", "heuristic"}) {
      ASSERT_TRUE(v.contains(planner)) << v.dump();
      const auto& a = v[planner];
      EXPECT_TRUE(a.contains("status"));
      EXPECT_GE(a["time_s"].get<double>(), 0.0);
      if (a["status"] == "found") {
        EXPECT_TRUE(a.contains("checker_ok"));
        EXPECT_GT(a["steps"].get<int>(), 0);
      }
    }
    // Each variant's scene is written beside the figures, to replay with `ferroclimb plan`.
    EXPECT_TRUE(fs::exists(path("out/variants/" + v["scene"].get<std::string>() + ".yaml")));
  }
  // non_steel_gap alternates narrow (feasible) and too wide (infeasible) strips.
  EXPECT_EQ(j["variants"][2]["feasible"], true);
  EXPECT_EQ(j["variants"][3]["feasible"], false);
  EXPECT_NE(j["variants"][3]["ours"]["status"], "found");
  for (const char* family : {"wall", "non_steel_gap"}) {
    for (const char* planner : {"ours", "heuristic"}) {
      const auto& f = j["families"][family][planner];
      for (const char* key :
           {"feasible", "succeeded_on_feasible", "success_rate", "infeasible",
            "not_found_on_infeasible", "planning_time_median_s", "planning_time_p95_s",
            "steps_median", "min_stability_margin", "min_adhesion_margin", "checker_rejections"}) {
        EXPECT_TRUE(f.contains(key)) << family << " " << planner << " " << key;
      }
    }
  }
  EXPECT_EQ(j["families"]["non_steel_gap"]["ours"]["infeasible"], 1);
  EXPECT_EQ(j["all"]["ours"]["checker_rejections"], 0);
  EXPECT_EQ(r.exit_code, 0) << "a plan of ours was rejected by the checker";
  EXPECT_NE(r.out.find("heuristic"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("non_steel_gap"), std::string::npos) << r.out;
  EXPECT_NE(r.err.find("4/4"), std::string::npos) << "progress line\n" << r.err;
}

TEST_F(BenchPlannerCli, BadArgumentsExitTwoNamingThem) {
  expectBadInput("bench planner --families wall,moon_base", "moon_base");
  expectBadInput("bench planner --variants 0", "--variants");
  expectBadInput("bench planner --time-budget -1", "--time-budget");
  expectBadInput("bench planner --planner astar", "--planner");
  expectBadInput("bench planner --frobnicate 3", "--frobnicate");
}

}  // namespace
}  // namespace ferroclimb::test

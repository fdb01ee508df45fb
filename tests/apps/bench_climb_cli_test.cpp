// `ferroclimb bench climb`: a small run climbs one wall variant from an empty map and walks the
// known-map plan beside it, each in a child process; climb_bench.json's rows are the children's own
// reports, its family tallies agree with the rows, the table prints them, the exit code says
// whether a climb fell; bad arguments exit 2 naming the option.

#include <nlohmann/json.hpp>
#include <set>

#include "common/program_test.h"

namespace ferroclimb::test {
namespace {

class BenchClimbCli : public ProgramTest {};

TEST_F(BenchClimbCli, ClimbsAVariantBesideItsKnownMapWalk) {
  const Result r =
      run("bench climb --families wall --variants 1 --seed 3 --time-limit 12 "
          "--latency fixed --jobs 2 --out " +
          path("out"));
  ASSERT_TRUE(r.exit_code == 0 || r.exit_code == 1) << r.err;
  const auto j = nlohmann::json::parse(read(path("out/climb_bench.json")));
  EXPECT_EQ(j["benchmark"], "climb");
  EXPECT_EQ(j["latency"], "fixed");
  EXPECT_EQ(j["variants_per_family"], 1);
  ASSERT_EQ(j["runs"].size(), 1u);
  const auto& row = j["runs"][0];
  EXPECT_EQ(row["family"], "wall");
  EXPECT_EQ(row["feasible"], true);
  EXPECT_EQ(row["seed"], 3);  // variant 0 climbs with the bench's seed
  // The row is the climb's own report, read back.
  const auto report = nlohmann::json::parse(read(path("out/climb/wall_0/report.json")));
  EXPECT_EQ(row["status"], report["status"]);
  EXPECT_EQ(row["steps"], report["steps"]);
  EXPECT_DOUBLE_EQ(row["sim_time_s"].get<double>(), report["sim_time_s"].get<double>());
  EXPECT_LE(report["sim_time_s"].get<double>(), 12.0 + 0.01) << "--time-limit caps the climb";
  EXPECT_EQ(report["agent_latency"]["mode"], "fixed");
  EXPECT_EQ(row["planning_ms"].size(), report["plans"].size());
  const std::set<std::string> statuses = {"goal", "fell", "hold", "no_path", "time_limit"};
  EXPECT_TRUE(statuses.count(row["status"].get<std::string>())) << row.dump();
  // The baseline: the known-map plan and its walk, in their own folder.
  const auto& baseline = row["baseline"];
  const std::set<std::string> walked = {"goal", "fell", "hold", "time_limit", "stopped"};
  ASSERT_TRUE(walked.count(baseline["status"].get<std::string>())) << baseline.dump();
  EXPECT_TRUE(fs::exists(path("out/known_map/wall_0/plan.json")));
  const auto walk = nlohmann::json::parse(read(path("out/known_map/wall_0/walk/report.json")));
  EXPECT_EQ(baseline["steps"], walk["steps"]);
  EXPECT_EQ(baseline["status"] == "goal", walk["goal_reached"].get<bool>());
  // Both commands of the baseline wrote into its log.
  const std::string log = read(path("out/known_map/wall_0.log"));
  EXPECT_NE(log.find("plan: found"), std::string::npos) << log;
  EXPECT_NE(log.find("sim: "), std::string::npos) << log;
  // The family's tally is the row's.
  const auto& f = j["families"]["wall"];
  EXPECT_EQ(f["variants"], 1);
  const std::string status = row["status"];
  for (const char* s : {"goal", "fell", "hold", "no_path", "time_limit"})
    EXPECT_EQ(f[s], status == s ? 1 : 0) << s;
  EXPECT_EQ(f["crashed"], 0);
  EXPECT_EQ(f["baseline_runs"], 1);
  EXPECT_EQ(f["baseline_goal"], baseline["status"] == "goal" ? 1 : 0);
  EXPECT_EQ(r.exit_code, status == "fell" ? 1 : 0) << r.err;
  EXPECT_NE(r.out.find("| wall | 1 |"), std::string::npos) << r.out;
  EXPECT_NE(r.err.find("bench climb [1/2]"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("bench climb [2/2]"), std::string::npos) << r.err;
}

TEST_F(BenchClimbCli, HelpNamesTheOptions) {
  const Result r = run("bench climb --help");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  for (const char* option : {"--variants", "--families", "--seed", "--jobs", "--time-limit",
                             "--latency", "--no-baseline", "--out"})
    EXPECT_NE(r.out.find(option), std::string::npos) << option << "\n" << r.out;
}

TEST_F(BenchClimbCli, BadArgumentsExitTwoNamingThem) {
  const std::string out = " --out " + path("bad");
  expectBadInput("bench climb --families wall,moon_base" + out, "moon_base");
  expectBadInput("bench climb --variants 0" + out, "--variants");
  expectBadInput("bench climb --jobs 0" + out, "--jobs");
  expectBadInput("bench climb --time-limit -1" + out, "--time-limit");
  expectBadInput("bench climb --latency sometimes" + out, "--latency");
  expectBadInput("bench climb --state dreamt" + out, "--state");
  expectBadInput("bench climb --robot " + path("no_robot.yaml") + out, "no_robot.yaml");
  expectBadInput("bench climb --variants 1", "--out");
  expectBadInput("bench climb --frobnicate 3" + out, "--frobnicate");
  EXPECT_FALSE(fs::exists(path("bad")));
}

}  // namespace
}  // namespace ferroclimb::test

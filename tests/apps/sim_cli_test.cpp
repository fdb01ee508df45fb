// `ferroclimb sim`: a closed-loop crawl writes report.json with the ARCHITECTURE.md keys, the
// trace and the plots; a failed run still reports and exits 1; bad input exits 2 naming it and
// leaves nothing behind.

#include <filesystem>
#include <nlohmann/json.hpp>
#include <set>

#include "common/program_test.h"

namespace ferroclimb::test {
namespace {

class SimCli : public ProgramTest {};

TEST_F(SimCli, CrawlsAndWritesTheReportTraceAndPlots) {
  const Result r = run("sim --scene wall --controller ik --duration 6 --out " + path("out"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(read(path("out/report.json")));
  for (const char* key : {"success", "sim_time_s", "distance_m", "mean_speed_mps", "fell", "mpc",
                          "max_normal_pull_N", "max_joint_torque_Nm"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  for (const char* key :
       {"solves", "median_solve_ms", "p99_solve_ms", "latency_mode", "latency_ms", "late_solves"}) {
    EXPECT_TRUE(j["mpc"].contains(key)) << key;
  }
  for (const char* key :
       {"path_length_m", "progress_m", "progress_fraction", "max_commanded_joint_speed_rad_s",
        "max_commanded_torque_Nm", "commands_over_speed_limit", "commands_over_torque_limit"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  // distance_m is the progress toward the goal; the path is at least as long.
  EXPECT_DOUBLE_EQ(j["distance_m"].get<double>(), j["progress_m"].get<double>());
  EXPECT_GE(j["path_length_m"].get<double>(), j["progress_m"].get<double>());
  EXPECT_TRUE(j["success"].get<bool>());
  EXPECT_FALSE(j["fell"].get<bool>());
  EXPECT_EQ(j["controller"], "ik");
  EXPECT_NEAR(j["sim_time_s"].get<double>(), 6.0, 0.01);
  EXPECT_GT(j["distance_m"].get<double>(), 0.05);
  for (const char* f : {"contact_forces.png", "joint_torques.png", "joint_speeds.png",
                        "body_trajectory.png", "estimate_errors.png"}) {
    EXPECT_GT(pngSize(path(std::string("out/") + f)).first, 0) << f;
  }
  EXPECT_FALSE(fs::exists(path("out/solve_times.png"))) << "no MPC solves with the IK baseline";
  const std::string trace = read(path("out/trace.csv"));
  EXPECT_EQ(trace.rfind("t_s,", 0), 0u);
  EXPECT_GT(std::count(trace.begin(), trace.end(), '\n'), 500);
  EXPECT_NE(r.err.find("t 6.0/6.0 s"), std::string::npos) << "progress line";
  EXPECT_NE(r.out.find("report.json"), std::string::npos) << "says where the report is";
}

TEST_F(SimCli, AFailedRunReportsWhyAndExitsOne) {
  // More payload than three magnets may hold on the ceiling: no foot is released, safe hold.
  const Result r =
      run("sim --scene ceiling --controller ik --payload-kg 30 --duration 6 --quiet --out " +
          path("out"));
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("release_refused"), std::string::npos) << r.err;
  const auto j = nlohmann::json::parse(read(path("out/report.json")));
  EXPECT_FALSE(j["success"].get<bool>());
  EXPECT_FALSE(j["fell"].get<bool>());
}

TEST_F(SimCli, WalksTheFootholdPlannersPlan) {
  ASSERT_EQ(run("plan --scene wall --goal near --out " + path("plan.json")).exit_code, 0);
  // The MPC executes the planner's plans: the IK baseline, with its slower gait and no force
  // control, ends the planner's long shifts (up to 0.2 m, to 2 cm short of the legs' reach) in an
  // unreachable-reference hold.
  const Result r = run("sim --scene wall --goal near --plan " + path("plan.json") +
                       " --controller mpc --duration 30 --quiet --out " + path("out"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(read(path("out/report.json")));
  EXPECT_TRUE(j["goal_reached"].get<bool>());
  const auto plan = nlohmann::json::parse(read(path("plan.json")));
  EXPECT_EQ(j["steps"].get<size_t>(), plan["steps"].size()) << "every planned step walked";
}

TEST_F(SimCli, ReportsTheMpcLatencyItRanWith) {
  const Result r =
      run("sim --scene wall --duration 1 --quiet --latency fixed:9.5 --out " + path("out"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(read(path("out/report.json")));
  EXPECT_EQ(j["mpc"]["latency_mode"], "fixed");
  EXPECT_DOUBLE_EQ(j["mpc"]["latency_ms"].get<double>(), 9.5);
  EXPECT_EQ(j["mpc"]["late_solves"].get<int>(), 0);
  EXPECT_GT(j["mpc"]["solves"].get<int>(), 50);

  const Result m =
      run("sim --scene wall --duration 1 --quiet --latency measured --out " + path("measured"));
  ASSERT_EQ(m.exit_code, 0) << m.err;
  const auto k = nlohmann::json::parse(read(path("measured/report.json")));
  EXPECT_EQ(k["mpc"]["latency_mode"], "measured");
  EXPECT_GT(k["mpc"]["latency_ms"].get<double>(), 0.0);
  EXPECT_DOUBLE_EQ(k["mpc"]["latency_ms"].get<double>(),
                   k["mpc"]["median_compute_ms"].get<double>());
}

TEST_F(SimCli, BadInputExitsTwoAndLeavesNothing) {
  expectBadInput("sim --scene " + path("missing.yaml") + " --out " + path("out"), "missing.yaml");
  write(path("broken.yaml"), "format: 1\nname: [unclosed\n");
  expectBadInput("sim --scene " + path("broken.yaml") + " --out " + path("out"), "broken.yaml");
  expectBadInput("sim --scene wall --controller pid --out " + path("out"), "pid");
  expectBadInput("sim --scene wall --duration -3 --out " + path("out"), "--duration");
  expectBadInput("sim --scene wall --goal nowhere --out " + path("out"), "nowhere");
  for (const char* latency : {"sometimes", "fixed:", "fixed:-2", "fixed:0", "fixed:3ms"}) {
    expectBadInput(std::string("sim --scene wall --latency ") + latency + " --out " + path("out"),
                   "--latency");
  }
  write(path("plan.json"), "{\"status\": \"found\", \"steps\": 3}\n");
  expectBadInput("sim --scene wall --plan " + path("plan.json") + " --out " + path("out"),
                 "plan.json");
  expectNothingNamed("out");
}

TEST_F(SimCli, RunsOnTheEstimateByDefaultAndReportsItsError) {
  const Result r = run("sim --scene wall --duration 4 --quiet --out " + path("est"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(read(path("est/report.json")));
  EXPECT_EQ(j["state"], "estimated");
  const auto& e = j["estimate"];
  EXPECT_EQ(e["sensors"], "robot");
  for (const char* key : {"position_error_final_m", "position_error_rms_m",
                          "orientation_error_max_deg", "drift_per_m", "normal_error_max_m",
                          "tilt_error_max_deg", "yaw_error_final_deg", "median_update_us"}) {
    ASSERT_TRUE(e.contains(key)) << key;
  }
  // The robot's own estimate is off the truth by something, by little.
  EXPECT_GT(e["position_error_max_m"].get<double>(), 0.0);
  EXPECT_LT(e["position_error_max_m"].get<double>(), 0.01);
  EXPECT_GT(e["median_update_us"].get<double>(), 0.0);

  const Result t =
      run("sim --scene wall --duration 4 --quiet --state truth --exact-sensors --out " + path("t"));
  ASSERT_EQ(t.exit_code, 0) << t.err;
  const auto jt = nlohmann::json::parse(read(path("t/report.json")));
  EXPECT_EQ(jt["state"], "truth");
  EXPECT_EQ(jt["estimate"]["sensors"], "exact");

  const Result bad = run("sim --scene wall --duration 1 --state magic --out " + path("bad"));
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("--state"), std::string::npos) << bad.err;
  EXPECT_FALSE(std::filesystem::exists(path("bad")));
}

TEST_F(SimCli, TheEstimatorBenchRunsEachStateAndWritesItsJson) {
  const Result r = run("bench estimator --duration 1.5 --corner-seeds 0 --out " + path("b"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(read(path("b/estimator_bench.json")));
  ASSERT_EQ(j["runs"].size(), 12u) << "three crawls, four body states each";
  std::set<std::string> sources;
  for (const auto& run : j["runs"]) {
    sources.insert(run["source"].get<std::string>());
    EXPECT_EQ(run["kind"], "crawl");
    EXPECT_NEAR(run["sim_time_s"].get<double>(), 1.5, 0.01);
  }
  EXPECT_EQ(sources, (std::set<std::string>{"truth", "estimated", "imu+legs", "legs (baseline)"}));
  EXPECT_GT(j["update_us"]["median"].get<double>(), 0.0);
  // The filter runs in three of the four runs per scene (beside the truth too), the baseline in
  // one.
  EXPECT_GT(j["baseline_update_us"]["median"].get<double>(), 0.0);
  EXPECT_EQ(j["update_us"]["updates"].get<int>(),
            3 * j["baseline_update_us"]["updates"].get<int>());
  EXPECT_NE(r.out.find("filter update"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("leg odometry (the baseline)"), std::string::npos) << r.out;
  EXPECT_EQ(run("bench estimator --duration -1").exit_code, 2);
  EXPECT_EQ(run("bench estimator --corner-seeds 1.5").exit_code, 2);
}

}  // namespace
}  // namespace ferroclimb::test

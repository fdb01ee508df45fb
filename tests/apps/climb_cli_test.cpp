// `ferroclimb climb`: an autonomous climb from an empty map — the robot's camera, map, receding-
// horizon planning and MPC in one loop — writes report.json with the ARCHITECTURE.md keys and its
// pictures; a goal it cannot reach ends with a clear status and never a fall (exit 1); bad input
// exits 2 naming it and leaves nothing behind.

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "common/program_test.h"

namespace ferroclimb::test {
namespace {

class ClimbCli : public ProgramTest {};

/// The stored wall scene with `goal_yaml` (indented goal entries) added to its goals.
std::string withGoal(const std::string& goal_yaml) {
  std::ifstream in(std::string(FERROCLIMB_SOURCE_DIR) + "/datasets/scenes/wall.yaml");
  std::stringstream text;
  text << in.rdbuf();
  std::string yaml = text.str();
  const std::string goals = "goals:\n";
  const size_t at = yaml.find(goals);
  if (at == std::string::npos) return yaml;
  yaml.insert(at + goals.size(), goal_yaml);
  return yaml;
}

TEST_F(ClimbCli, ClimbsTheWallFromAnEmptyMapAndWritesTheReportAndPictures) {
  const Result r = run("climb --scene wall --goal near --time-limit 40 --out " + path("out"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(read(path("out/report.json")));
  for (const char* key : {"success", "reached_goal", "fell", "holds", "sim_time_s", "path_length_m",
                          "steps", "replans", "frames", "transitions", "timing_ms",
                          "real_time_factor", "sim_compute_s", "estimate", "map"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_TRUE(j["success"].get<bool>());
  EXPECT_TRUE(j["reached_goal"].get<bool>());
  EXPECT_EQ(j["status"], "goal");
  EXPECT_FALSE(j["fell"].get<bool>());
  EXPECT_EQ(j["state"], "estimated");
  EXPECT_EQ(j["agent_latency"]["mode"], "measured");  // the default: jobs take their CPU time
  // It looked before it stepped, planned on what it saw, and its compute fits one core.
  EXPECT_GE(j["frames"].get<int>(), 2);
  EXPECT_GE(j["plans"].size(), 1u);
  EXPECT_GT(j["steps"].get<int>(), 3);
  EXPECT_GT(j["path_length_m"].get<double>(), 0.4);
  EXPECT_GT(j["real_time_factor"].get<double>(), 0.0);
  EXPECT_LT(j["real_time_factor"].get<double>(), 1.0);
  for (const char* stage : {"perception", "mapping", "planning", "mpc"}) {
    EXPECT_GT(j["timing_ms"][stage]["count"].get<int>(), 0) << stage;
    EXPECT_GT(j["timing_ms"][stage]["median"].get<double>(), 0.0) << stage;
  }
  // The map it built lies on the true wall.
  EXPECT_GT(j["map"]["precision"].get<double>(), 0.95);
  EXPECT_GT(j["map"]["coverage"].get<double>(), 0.9);
  EXPECT_LT(j["estimate"]["position_error_max_m"].get<double>(), 0.05);
  // What it walked, planned on the perceived map, holds on the true wall too.
  EXPECT_TRUE(j["walked_check"]["ok"].get<bool>()) << j["walked_check"]["summary"];
  // The footholds it walked, as `plan` writes a plan: `plan --check` reads them back.
  const Result check =
      run("plan --check " + path("out/executed_plan.json") + " --scene wall --goal near");
  EXPECT_EQ(check.exit_code, 0) << check.err << check.out;
  // The perceived map as `map` writes one: `plan --map` replans on it (the wall seen is enough).
  const Result replan = run("plan --scene wall --goal near --map " + path("out/map.ot") +
                            " --out " + path("replan.json"));
  EXPECT_EQ(replan.exit_code, 0) << replan.err << replan.out;
  for (const char* f :
       {"map.png", "climb_net.png", "frames.png", "contact_forces.png", "body_trajectory.png"}) {
    EXPECT_GT(pngSize(path(std::string("out/") + f)).first, 0) << f;
  }
  EXPECT_NE(r.out.find("report.json"), std::string::npos);
}

TEST_F(ClimbCli, FixedLatencyClimbsRepeatExactly) {
  // With --latency fixed every job of the agent takes its fixed time, whatever the machine or its
  // load, so the same climb twice is the same walk sample for sample.
  const std::string args = "climb --scene wall --goal near --time-limit 20 --latency fixed --quiet";
  const Result a = run(args + " --out " + path("a"));
  const Result b = run(args + " --out " + path("b"));
  ASSERT_EQ(a.exit_code, 0) << a.err;
  ASSERT_EQ(b.exit_code, 0) << b.err;
  const auto ja = nlohmann::json::parse(read(path("a/report.json")));
  const auto jb = nlohmann::json::parse(read(path("b/report.json")));
  EXPECT_EQ(ja["agent_latency"]["mode"], "fixed");
  EXPECT_DOUBLE_EQ(ja["agent_latency"]["fixed_plan_s"].get<double>(), 0.5);
  EXPECT_EQ(ja["sim_time_s"], jb["sim_time_s"]);
  EXPECT_EQ(ja["steps"], jb["steps"]);
  ASSERT_EQ(ja["plans"].size(), jb["plans"].size());
  for (size_t i = 0; i < ja["plans"].size(); ++i) {
    EXPECT_EQ(ja["plans"][i]["t_s"], jb["plans"][i]["t_s"]) << i;
    EXPECT_EQ(ja["plans"][i]["handed_over_s"], jb["plans"][i]["handed_over_s"]) << i;
    // A plan is handed over no earlier than its fixed latency after it started.
    if (ja["plans"][i]["handed_over_s"].get<double>() >= 0.0) {
      EXPECT_GE(ja["plans"][i]["handed_over_s"].get<double>(),
                ja["plans"][i]["t_s"].get<double>() + 0.5 - 1e-9)
          << i;
    }
  }
  EXPECT_EQ(read(path("a/trace.csv")), read(path("b/trace.csv")));
  const Result bad = run("climb --scene wall --latency sometimes --out " + path("c"));
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("--latency"), std::string::npos) << bad.err;
}

TEST_F(ClimbCli, AGoalItCannotReachEndsWithAClearStatusAndNotAFall) {
  // The wall with a goal 1 m out in the air in front of it: no surface is ever seen there.
  write(path("air.yaml"), withGoal("  in_the_air:\n    base_position: [-1.2, 0.0, 1.6]\n"
                                   "    base_normal: [-1.0, 0.0, 0.0]\n    tolerance_m: 0.1\n"));
  const Result r = run("climb --scene " + path("air.yaml") +
                       " --goal in_the_air --time-limit 40 --quiet --out " + path("out"));
  EXPECT_EQ(r.exit_code, 1) << r.err;
  const auto j = nlohmann::json::parse(read(path("out/report.json")));
  EXPECT_FALSE(j["fell"].get<bool>());
  EXPECT_FALSE(j["reached_goal"].get<bool>());
  const std::string status = j["status"];
  EXPECT_TRUE(status == "no_path" || status == "hold") << status << ": " << j["reason"];
  EXPECT_NE(r.err.find(status), std::string::npos) << r.err;
}

TEST_F(ClimbCli, BadInputExitsTwoAndLeavesNothing) {
  expectBadInput("climb --scene " + path("missing.yaml") + " --out " + path("out"), "missing.yaml");
  expectBadInput("climb --scene wall --goal nowhere --out " + path("out"), "nowhere");
  expectBadInput("climb --scene wall --time-limit -5 --out " + path("out"), "--time-limit");
  expectBadInput("climb --scene wall --time-limit nan --out " + path("out"), "--time-limit");
  expectBadInput("climb --scene wall --state legs --out " + path("out"), "--state");
  // A goal inside the wall's plate: no body gets there.
  write(path("buried.yaml"), withGoal("  buried:\n    base_position: [0.01, 0.0, 1.5]\n"
                                      "    base_normal: [-1.0, 0.0, 0.0]\n    tolerance_m: 0.1\n"));
  expectBadInput("climb --scene " + path("buried.yaml") + " --goal buried --out " + path("out"),
                 "inside a solid");
  expectNothingNamed("out");
}

TEST_F(ClimbCli, ASceneWithoutVisibleSteelEndsInNoPathWithItsReason) {
  // The robot stands on a steel plate no larger than its stance, with nothing around it: the
  // camera sees no surface ahead, so there is nowhere to plan to. (A smooth concrete floor around
  // the plate would not do: the camera cannot tell it from steel, the robot walks onto it and its
  // pads slip — a safe hold, the case a touchdown test is for.)
  write(
      path("plate.yaml"),
      "format: 1\nname: lone_plate\ndescription: a steel plate under the robot, nothing else\n"
      "gravity: [0.0, 0.0, -9.81]\nsolids:\n"
      "  - {name: plate, shape: box, center: [0.0, 0.0, -0.005], size: [0.72, 0.72, 0.01], "
      "material: steel}\n"
      "stances:\n  start:\n    base_position: [0.0, 0.0, 0.12]\n"
      "    base_rpy_deg: [0.0, 0.0, 0.0]\n    feet:\n      LF: [0.31, 0.31, 0.0]\n"
      "      RF: [0.31, -0.31, 0.0]\n      LH: [-0.31, 0.31, 0.0]\n      RH: [-0.31, -0.31, 0.0]\n"
      "goals:\n  across:\n    base_position: [2.0, 0.0, 0.1]\n    base_normal: [0.0, 0.0, 1.0]\n"
      "    tolerance_m: 0.1\n");
  const Result r =
      run("climb --scene " + path("plate.yaml") + " --time-limit 40 --quiet --out " + path("out"));
  EXPECT_EQ(r.exit_code, 1) << r.err;
  const auto j = nlohmann::json::parse(read(path("out/report.json")));
  EXPECT_EQ(j["status"], "no_path") << j["reason"];
  EXPECT_FALSE(j["fell"].get<bool>());
  EXPECT_FALSE(j["reached_goal"].get<bool>());
  // One line on stderr, naming the outcome and why.
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_NE(r.err.find("no_path"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace ferroclimb::test

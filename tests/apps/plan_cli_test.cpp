// ferroclimb plan's pictures from the command line: the net (--image), the 3D view (--image-3d)
// and one picture per step (--debug-dir, names that sort); bad picture destinations exit 2 with
// one line naming them, before any planning.

#include <nlohmann/json.hpp>

#include "common/program_test.h"

namespace ferroclimb::test {
namespace {

class PlanCli : public ProgramTest {};

TEST_F(PlanCli, WritesTheNetThe3dViewAndOnePicturePerStep) {
  const Result r = run("plan --scene wall --goal near --out " + path("plan.json") + " --image " +
                       path("net.png") + " --image-3d " + path("view.png") + " --debug-dir " +
                       path("debug/steps"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(pngSize(path("net.png")), std::make_pair(1400, 1000));
  EXPECT_EQ(pngSize(path("view.png")), std::make_pair(1400, 1000));
  const auto plan = nlohmann::json::parse(read(path("plan.json")));
  const int steps = plan["metrics"]["steps"].get<int>();
  ASSERT_GT(steps, 0);
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(path("debug/steps")))
    names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  ASSERT_EQ(static_cast<int>(names.size()), steps);
  for (int k = 0; k < steps; ++k) {
    char want[32];
    std::snprintf(want, sizeof want, "step_%03d.png", k);
    EXPECT_EQ(names[k], want);
    EXPECT_EQ(pngSize(path("debug/steps/") + want), std::make_pair(1400, 1000));
  }
  EXPECT_NE(r.err.find("step picture " + std::to_string(steps) + "/" + std::to_string(steps)),
            std::string::npos)
      << r.err;
}

TEST_F(PlanCli, DebugDirThatIsAFileIsBadInput) {
  write(path("taken"), "a file");
  expectBadInput(
      "plan --scene wall --goal near --out " + path("plan.json") + " --debug-dir " + path("taken"),
      path("taken"));
  expectBadInput("plan --scene wall --goal near --out " + path("plan.json") + " --debug-dir " +
                     path("taken/steps"),
                 path("taken/steps"));
  EXPECT_FALSE(fs::exists(path("plan.json")));  // refused before planning
}

TEST_F(PlanCli, PictureIntoAMissingFolderIsBadInput) {
  expectBadInput("plan --scene wall --goal near --out " + path("plan.json") + " --image " +
                     path("missing/net.png"),
                 path("missing/net.png"));
  expectBadInput("plan --scene wall --goal near --out " + path("plan.json") + " --image-3d " +
                     path("missing/view.png"),
                 path("missing/view.png"));
}

// At the wall-to-ceiling corner the first feet on the ceiling land 0.45-0.5 m from the wall: the
// three wall feet cannot carry the next shift while such a pad is pressed and unmagnetised, so the
// plan has the body wait for its magnet there; the checker reads the marks and accepts the plan.
TEST_F(PlanCli, ACornerPlanWaitsForTheMagnetsOfTheFeetThatNeedThem) {
  ASSERT_EQ(run("plan --scene wall_to_ceiling --seed 2 --out " + path("plan.json")).exit_code, 0);
  const auto plan = nlohmann::json::parse(read(path("plan.json")));
  int marked = 0;
  for (const auto& s : plan["steps"]) marked += s.value("magnetise_before_shift", false) ? 1 : 0;
  EXPECT_GE(marked, 1);
  EXPECT_LT(marked, static_cast<int>(plan["steps"].size()));
  EXPECT_EQ(run("plan --check " + path("plan.json")).exit_code, 0);
}

// Each stance's joint angles (the IK branch the planner checked the legs' clearance on) are in
// the file, so that `sim --plan` walks the branch that was planned; a file without them still
// reads (sim then solves the IK), a malformed entry is bad input naming it.
TEST_F(PlanCli, WritesTheJointsOfEveryStance) {
  ASSERT_EQ(run("plan --scene wall_to_ceiling --seed 2 --out " + path("plan.json")).exit_code, 0);
  auto plan = nlohmann::json::parse(read(path("plan.json")));
  std::vector<nlohmann::json> stances = {plan["start"]};
  for (const auto& s : plan["steps"]) stances.push_back(s);
  for (const auto& s : stances) {
    ASSERT_TRUE(s.contains("joints")) << s.dump();
    for (const char* leg : {"LF", "RF", "LH", "RH"}) {
      ASSERT_EQ(s["joints"][leg].size(), 3u) << s.dump();
      for (const auto& q : s["joints"][leg]) EXPECT_LT(std::abs(q.get<double>()), 3.15);
    }
  }
  for (auto& s : plan["steps"]) s.erase("joints");
  plan["start"].erase("joints");
  write(path("bare.json"), plan.dump());
  EXPECT_EQ(run("plan --check " + path("bare.json")).exit_code, 0);
  plan["steps"][1]["joints"] = {{"LF", {0.1, 0.2}}};
  write(path("bad.json"), plan.dump());
  expectBadInput("plan --check " + path("bad.json"), "joints");
}

TEST_F(PlanCli, WritesTheSearchTraceAndRefusesAMalformedSwingClearance) {
  const Result r = run("plan --scene wall --goal near --out " + path("plan.json") + " --trace " +
                       path("trace.txt"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string trace = read(path("trace.txt"));
  EXPECT_NE(trace.find("body path 1"), std::string::npos) << trace.substr(0, 200);
  EXPECT_NE(trace.find("stance 0 at 0 m"), std::string::npos) << trace.substr(0, 200);
  auto plan = nlohmann::json::parse(read(path("plan.json")));
  ASSERT_FALSE(plan["steps"].empty());
  ASSERT_EQ(run("plan --check " + path("plan.json")).exit_code, 0);
  plan["steps"][0]["swing_clearance_m"] = -0.1;
  write(path("bad.json"), plan.dump());
  expectBadInput("plan --check " + path("bad.json"), "swing_clearance_m");
  plan["steps"][0].erase("swing_clearance_m");
  plan["steps"][0]["magnetise_before_shift"] = "after a while";
  write(path("bad.json"), plan.dump());
  expectBadInput("plan --check " + path("bad.json"), "bad.json");
  expectBadInput("plan --scene wall --goal near --out " + path("p2.json") + " --trace " +
                     path("missing/trace.txt"),
                 path("missing/trace.txt"));
}

}  // namespace
}  // namespace ferroclimb::test

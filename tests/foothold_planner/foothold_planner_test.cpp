#include "ferroclimb/foothold_planner/foothold_planner.h"

#include <gtest/gtest.h>

#include <iostream>
#include <memory>

#include "ferroclimb/foothold_planner/plan_checker.h"

namespace ferroclimb {
namespace {

const RobotModel& robot() {
  static const RobotModel model = RobotModel::load(FERROCLIMB_SOURCE_DIR "/config/magnecko.yaml");
  return model;
}

// A stored scene with its mesh and its true-surface map.
struct World {
  Scene scene;
  std::unique_ptr<SceneMesh> mesh;
  std::unique_ptr<SurfaceMap> map;
};

const World& world(const std::string& name) {
  static std::map<std::string, std::unique_ptr<World>> cache;
  auto& w = cache[name];
  if (!w) {
    w = std::make_unique<World>();
    w->scene = loadScene(FERROCLIMB_SOURCE_DIR "/datasets/scenes/" + name + ".yaml");
    w->mesh = std::make_unique<SceneMesh>(w->scene);
    w->map = std::make_unique<SurfaceMap>(SurfaceMap::fromScene(*w->mesh, robot().adhesion()));
  }
  return *w;
}

struct Outcome {
  PlanResult result;
  PlanCheckReport check;
};

Outcome planAndCheck(const std::string& scene, const std::string& goal,
                     const FootholdPlannerConfig& config = {}) {
  const World& w = world(scene);
  FootholdPlanner planner(robot(), *w.map, config);
  const PlanRequest request = makePlanRequest(w.scene, *w.map, robot(), "", goal);
  Outcome o;
  o.result = planner.plan(request);
  const SceneGoal* g = goal.empty() ? &w.scene.goals.front() : w.scene.findGoal(goal);
  if (o.result.status == PlanStatus::kFound)
    o.check = checkPlan(*w.mesh, robot(), o.result.plan,
                        PlanGoal{g->base_position_world, g->base_normal_world, g->tolerance_m});
  std::cout << scene << " " << goal << ": " << toString(o.result.status) << " " << o.result.message
            << ", " << o.result.plan.steps.size() << " steps, " << o.result.planning_time_s
            << " s (body paths " << o.result.body_path_time_s << " s, " << o.result.body_paths
            << "), min stability " << o.result.plan.minStabilityMargin() << ", min adhesion "
            << o.result.plan.minAdhesionMargin() << "; checker: " << o.check.summary() << "\n";
  return o;
}

int feetOnNormal(const PlanStance& s, const Eigen::Vector3d& n) {
  int count = 0;
  for (const Foothold& f : s.feet) count += f.n_world.dot(n) > 0.99;
  return count;
}

TEST(FootholdPlanner, FindsACheckedPlanOnFlatGround) {
  const Outcome o = planAndCheck("flat_ground", "near");
  ASSERT_EQ(o.result.status, PlanStatus::kFound) << o.result.message;
  EXPECT_TRUE(o.check.ok) << o.check.summary();
  EXPECT_GE(o.result.plan.minStabilityMargin(), 0.0);
  // 2 m at no more than a body shift of 9 cm per step and no fewer than ~8 steps per metre.
  EXPECT_GE(o.result.plan.steps.size(), 2.0 / 0.09 - 4);
}

TEST(FootholdPlanner, FindsACheckedPlanUpAWall) {
  const Outcome o = planAndCheck("wall", "near");
  ASSERT_EQ(o.result.status, PlanStatus::kFound) << o.result.message;
  EXPECT_TRUE(o.check.ok) << o.check.summary();
}

TEST(FootholdPlanner, FindsACheckedPlanAlongACeiling) {
  const Outcome o = planAndCheck("ceiling", "near");
  ASSERT_EQ(o.result.status, PlanStatus::kFound) << o.result.message;
  EXPECT_TRUE(o.check.ok) << o.check.summary();
  EXPECT_GT(o.result.plan.minAdhesionMargin(), 0.0);
  EXPECT_LT(o.result.plan.minAdhesionMargin(), 1.0);  // hanging: the magnets are pulled
}

TEST(FootholdPlanner, ClimbsFromTheWallOntoTheCeilingWithACheckedPlan) {
  FootholdPlannerConfig config;
  // The planner's budget is wall-clock time; under ctest -j with other tests running the default
  // was too short for some seeds (a found plan returns as soon as it is checked).
  config.time_budget_s = 30.0;
  const Outcome o = planAndCheck("wall_to_ceiling", "", config);
  ASSERT_EQ(o.result.status, PlanStatus::kFound) << o.result.message;
  EXPECT_TRUE(o.check.ok) << o.check.summary();
  const FootholdPlan& p = o.result.plan;
  EXPECT_EQ(feetOnNormal(p.stances.front(), {-1, 0, 0}), 4);
  EXPECT_EQ(feetOnNormal(p.stances.back(), {0, 0, -1}), 4);
}

// The other concave 90° corners, from the same planner: (scene, normal of the start surface, normal
// of the goal surface).
class ConcaveCorner
    : public ::testing::TestWithParam<std::tuple<const char*, Eigen::Vector3d, Eigen::Vector3d>> {};

TEST_P(ConcaveCorner, IsCrossedWithACheckedPlanThatEndsWithAllFeetOnTheNewSurface) {
  const auto& [scene, n_from, n_to] = GetParam();
  FootholdPlannerConfig config;
  config.time_budget_s = 30.0;  // some seeds need several body paths (docs/PLANNER.md)
  const Outcome o = planAndCheck(scene, "", config);
  ASSERT_EQ(o.result.status, PlanStatus::kFound) << o.result.message;
  EXPECT_TRUE(o.check.ok) << o.check.summary();
  EXPECT_EQ(feetOnNormal(o.result.plan.stances.front(), n_from), 4);
  EXPECT_EQ(feetOnNormal(o.result.plan.stances.back(), n_to), 4);
}

INSTANTIATE_TEST_SUITE_P(
    Scenes, ConcaveCorner,
    ::testing::Values(
        std::make_tuple("ground_to_wall", Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(-1, 0, 0)),
        std::make_tuple("ceiling_to_wall", Eigen::Vector3d(0, 0, -1), Eigen::Vector3d(-1, 0, 0)),
        std::make_tuple("wall_to_ground", Eigen::Vector3d(-1, 0, 0), Eigen::Vector3d(0, 0, 1))));

TEST(FootholdPlanner, AnswersNoPathBeyondAStripTooWideToStepOverWithinTheBudget) {
  FootholdPlannerConfig config;
  config.time_budget_s = 6.0;
  const Outcome o = planAndCheck("non_steel_gap", "across_aluminium", config);
  EXPECT_EQ(o.result.status, PlanStatus::kNoPath) << o.result.message;
  EXPECT_LE(o.result.planning_time_s, config.time_budget_s + 1.0);
}

TEST(FootholdPlanner, StepsOverTheNarrowWoodStrip) {
  const Outcome o = planAndCheck("non_steel_gap", "across_wood");
  ASSERT_EQ(o.result.status, PlanStatus::kFound) << o.result.message;
  EXPECT_TRUE(o.check.ok) << o.check.summary();
  for (const PlanStep& s : o.result.plan.steps) EXPECT_GT(s.to.quality, 0.5);
}

TEST(FootholdPlanner, ReportsAStartStanceThatCannotHold) {
  const World& w = world("wall");
  FootholdPlanner planner(robot(), *w.map);
  PlanRequest request = makePlanRequest(w.scene, *w.map, robot(), "", "near");
  request.start.feet[index(Leg::kLF)].p_world.x() -= 0.25;  // a foot in the air
  EXPECT_EQ(planner.plan(request).status, PlanStatus::kInvalidStart);
  // On a wall of no adhesion the start cannot hold either.
  PlanRequest wood = makePlanRequest(w.scene, *w.map, robot(), "", "near");
  for (Foothold& f : wood.start.feet) f.quality = 0.0;
  EXPECT_EQ(planner.plan(wood).status, PlanStatus::kInvalidStart);
}

TEST(FootholdPlanner, ReportsAGoalNoBodyPoseCanReach) {
  const World& w = world("wall");
  FootholdPlanner planner(robot(), *w.map);
  PlanRequest request = makePlanRequest(w.scene, *w.map, robot(), "", "near");
  request.goal_position_world.x() = -1.0;  // a metre off the wall, in the air
  EXPECT_EQ(planner.plan(request).status, PlanStatus::kInvalidGoal);
  PlanRequest upside = makePlanRequest(w.scene, *w.map, robot(), "", "near");
  upside.goal_normal_world = Eigen::Vector3d::UnitX();  // standing into the wall
  EXPECT_EQ(planner.plan(upside).status, PlanStatus::kInvalidGoal);
}

TEST(PlanChecker, RejectsAPlanWithAFootOffTheStructureOrTooHeavyAPayload) {
  const Outcome o = planAndCheck("wall", "near");
  ASSERT_EQ(o.result.status, PlanStatus::kFound);
  const World& w = world("wall");
  FootholdPlan moved = o.result.plan;
  const size_t k = moved.steps.size() / 2;
  const Leg leg = moved.steps[k].leg;
  moved.steps[k].to.p_world.x() -= 0.05;  // 5 cm off the wall, until the leg steps again
  for (size_t j = k + 1; j < moved.stances.size(); ++j) {
    moved.stances[j].feet[index(leg)].p_world = moved.steps[k].to.p_world;
    if (j < moved.steps.size() && moved.steps[j].leg == leg) {
      moved.steps[j].from.p_world = moved.steps[k].to.p_world;
      break;
    }
  }
  const PlanCheckReport r1 = checkPlan(*w.mesh, robot(), moved, std::nullopt);
  ASSERT_FALSE(r1.ok);
  EXPECT_EQ(r1.issues.front().step, static_cast<int>(k));

  PlanCheckConfig heavy;
  heavy.stability.payload_kg = 60.0;  // beyond what four derated magnets hold by friction
  EXPECT_FALSE(checkPlan(*w.mesh, robot(), o.result.plan, std::nullopt, heavy).ok);

  FootholdPlan broken = o.result.plan;
  broken.stances.pop_back();
  EXPECT_FALSE(checkPlan(*w.mesh, robot(), broken, std::nullopt).ok);
}

}  // namespace
}  // namespace ferroclimb

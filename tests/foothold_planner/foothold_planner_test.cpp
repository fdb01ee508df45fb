#include "ferroclimb/foothold_planner/foothold_planner.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>

#include "ferroclimb/core/errors.h"
#include "ferroclimb/core/pad_landing.h"
#include "ferroclimb/datasets/scene_variants.h"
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

// Steps of a corner transition: from the first foot that lands off the start surface (normal
// n_from) to the step after which no foot is left on it; -1 when the plan never leaves it.
int transitionSteps(const FootholdPlan& p, const Eigen::Vector3d& n_from) {
  std::array<bool, kNumLegs> on_start{};
  for (int i = 0; i < kNumLegs; ++i)
    on_start[i] = p.stances.front().feet[i].n_world.dot(n_from) > 0.99;
  int first = -1;
  for (size_t k = 0; k < p.steps.size(); ++k) {
    on_start[index(p.steps[k].leg)] = p.steps[k].to.n_world.dot(n_from) > 0.99;
    if (first < 0 && !on_start[index(p.steps[k].leg)]) first = static_cast<int>(k);
    if (first >= 0 && std::none_of(on_start.begin(), on_start.end(), [](bool b) { return b; }))
      return static_cast<int>(k) - first + 1;
  }
  return -1;
}

TEST(FootholdPlanner, FindsACheckedPlanOnFlatGround) {
  const Outcome o = planAndCheck("flat_ground", "near");
  ASSERT_EQ(o.result.status, PlanStatus::kFound) << o.result.message;
  EXPECT_TRUE(o.check.ok) << o.check.summary();
  EXPECT_GE(o.result.plan.minStabilityMargin(), 0.0);
  // No body shift goes further than max_shift_per_step_m (its arc along the path), so 2 m take
  // at least 2 / max_shift steps; every leg has to step.
  const FootholdPlan& p = o.result.plan;
  const double max_shift_m = FootholdPlannerConfig{}.max_shift_per_step_m;
  EXPECT_GE(p.steps.size(), 2.0 / max_shift_m);
  std::array<int, kNumLegs> steps_per_leg{};
  for (size_t k = 0; k < p.steps.size(); ++k) {
    ++steps_per_leg[index(p.steps[k].leg)];
    const double shift_m =
        (p.steps[k].T_world_base.translation() - p.stances[k].T_world_base.translation()).norm();
    EXPECT_LE(shift_m, max_shift_m + 1e-6) << "step " << k;
  }
  for (int n : steps_per_leg) EXPECT_GE(n, 2);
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
  // The first body path found and no stall rule by work, so that the transition's bound is
  // tested, not the other rules.
  config.body_path_refine_iterations = 0;
  config.max_stalled_checks = 0;
  const Outcome o = planAndCheck("wall_to_ceiling", "", config);
  ASSERT_EQ(o.result.status, PlanStatus::kFound) << o.result.message;
  EXPECT_TRUE(o.check.ok) << o.check.summary();
  const FootholdPlan& p = o.result.plan;
  EXPECT_EQ(feetOnNormal(p.stances.front(), {-1, 0, 0}), 4);
  EXPECT_EQ(feetOnNormal(p.stances.back(), {0, 0, -1}), 4);
  // Every foot has to cross (4 steps); the search keeps a transition within
  // max_transition_steps (6, as the published heuristic's) when it can.
  const int transition = transitionSteps(p, {-1, 0, 0});
  EXPECT_GE(transition, 4);
  EXPECT_LE(transition, config.max_transition_steps);
}

TEST(FootholdPlanner, TracesTheFootholdSearchOnlyWhenAsked) {
  FootholdPlannerConfig config;
  const Outcome quiet = planAndCheck("wall", "near", config);
  ASSERT_EQ(quiet.result.status, PlanStatus::kFound);
  EXPECT_TRUE(quiet.result.trace.empty());
  EXPECT_GE(quiet.result.search.expansions, static_cast<int>(quiet.result.plan.steps.size()));
  EXPECT_GT(quiet.result.search.candidates, 0);
  config.trace = true;
  const Outcome traced = planAndCheck("wall", "near", config);
  ASSERT_EQ(traced.result.status, PlanStatus::kFound);
  // One line per body path, per stance expanded, and per step taken at least.
  const auto count = [&](const std::string& prefix) {
    return std::count_if(traced.result.trace.begin(), traced.result.trace.end(),
                         [&](const std::string& l) { return l.rfind(prefix, 0) == 0; });
  };
  EXPECT_GE(count("body path"), 1);
  EXPECT_LE(count("body path"), traced.result.body_paths);
  EXPECT_EQ(count("stance "), traced.result.search.expansions);
  EXPECT_GE(count("  step "), static_cast<long>(traced.result.plan.steps.size()));
}

TEST(FootholdPlanner, ExplainsWhyABodyStateIsInvalid) {
  const World& w = world("wall");
  FootholdPlanner planner(robot(), *w.map);
  const PlanRequest request = makePlanRequest(w.scene, *w.map, robot(), "", "near");
  const Eigen::Vector3d p = request.start.T_world_base.translation();
  const double psi = FootholdPlanner::heading(request.start.T_world_base.linear());
  EXPECT_EQ(planner.bodyStateProblem(p, psi), "");
  // Into the wall: the body box collides; far from it: too high for the legs.
  EXPECT_EQ(planner.bodyStateProblem(p + Eigen::Vector3d(0.1, 0, 0), psi), "body collides");
  EXPECT_EQ(planner.bodyStateProblem(p + Eigen::Vector3d(-0.25, 0, 0), psi),
            "too far from the nearest surface");
}

// The other concave 90° corners, from the same planner: (scene, normal of the start surface, normal
// of the goal surface).
class ConcaveCorner
    : public ::testing::TestWithParam<std::tuple<const char*, Eigen::Vector3d, Eigen::Vector3d>> {};

TEST_P(ConcaveCorner, IsCrossedWithACheckedPlanThatEndsWithAllFeetOnTheNewSurface) {
  const auto& [scene, n_from, n_to] = GetParam();
  FootholdPlannerConfig config;
  // Bounded by its work budgets (16 s here beside a benchmark); the wall-clock guard only as far
  // out as a loaded machine needs (at 30 s, ceiling_to_wall ran into it with four processes on two
  // cores, 69 % along its path, 2026-12-24): how long planning takes is `bench planner`'s business.
  config.time_budget_s = 120.0;
  config.body_path_refine_iterations = 0;  // some seeds need several body paths (docs/PLANNER.md)
  config.max_stalled_checks = 0;
  const Outcome o = planAndCheck(scene, "", config);
  ASSERT_EQ(o.result.status, PlanStatus::kFound) << o.result.message;
  EXPECT_TRUE(o.check.ok) << o.check.summary();
  EXPECT_EQ(feetOnNormal(o.result.plan.stances.front(), n_from), 4);
  EXPECT_EQ(feetOnNormal(o.result.plan.stances.back(), n_to), 4);
  // From the first foot on the new surface to the last: at least 4, at most the search's bound
  // (6; the depth-first crawl needed 8 to 16, the search by foot life without the bound up to 9).
  const int transition = transitionSteps(o.result.plan, n_from);
  EXPECT_GE(transition, 4);
  EXPECT_LE(transition, config.max_transition_steps);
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

std::string vec3(const Eigen::Vector3d& x) {
  return "[" + std::to_string(x.x()) + ", " + std::to_string(x.y()) + ", " + std::to_string(x.z()) +
         "]";
}

// A steel plate `thickness_m` thick, tilted about y, centred at height z_m; the start stance on
// its top face (nominal feet), one goal there and two under the plate.
Scene thinPlateScene(double thickness_m, double tilt_deg, double z_m) {
  const double t = tilt_deg * 3.14159265358979323846 / 180.0;
  const Eigen::Vector3d n(std::sin(t), 0.0, std::cos(t));
  const Eigen::Vector3d centre(0.0, 0.0, z_m);
  const Eigen::Vector3d above = centre + (0.5 * thickness_m + 0.12) * n;
  const Eigen::Vector3d below = centre - (0.5 * thickness_m + 0.12) * n;
  const std::string tilt = std::to_string(tilt_deg);
  const std::string yaml =
      "format: 1\nname: thin_plate\ndescription: a plate one voxel thick\n"
      "gravity: [0.0, 0.0, -9.81]\nsolids:\n  - name: plate\n    shape: box\n    center: " +
      vec3(centre) + "\n    size: [1.6, 1.6, " + std::to_string(thickness_m) +
      "]\n    rpy_deg: [0.0, " + tilt + ", 0.0]\n    material: steel\nstances:\n  start:\n" +
      "    base_position: " + vec3(above) + "\n    base_rpy_deg: [0.0, " + tilt + ", 0.0]\n" +
      "goals:\n  on_top:\n    base_position: " + vec3(above) + "\n    base_normal: " + vec3(n) +
      "\n    tolerance_m: 0.1\n  under_1:\n    base_position: " + vec3(below) +
      "\n    base_normal: " + vec3(-n) + "\n    tolerance_m: 0.1\n  under_2:\n" +
      "    base_position: " + vec3(below) + "\n    base_normal: " + vec3(-n) +
      "\n    tolerance_m: 0.1\n";
  return parseScene(yaml, "thin_plate.yaml");
}

TEST(MakePlanRequest, TakesTheFaceOfAThinPlateThatFacesTheBody) {
  // 15 mm of steel at 20°: both faces lie within a voxel or two of every foot, and the voxels
  // holding both keep the lower face (two of the scene's three goals are under the plate). The
  // nearest voxel gave two feet the lower face's normal.
  const Scene scene = thinPlateScene(0.015, 20.0, 0.3052);
  const SceneMesh mesh(scene);
  const SurfaceMap map = SurfaceMap::fromScene(mesh, robot().adhesion());
  const PlanRequest request = makePlanRequest(scene, map, robot(), "", "on_top");
  const Eigen::Vector3d n_top = request.start.T_world_base.linear().col(2);
  const Eigen::Vector3d p_base = request.start.T_world_base.translation();
  for (const Foothold& f : request.start.feet) {
    EXPECT_GT(f.n_world.dot(n_top), 0.99) << "foot normal " << f.n_world.transpose();
    EXPECT_GT(f.n_world.dot(p_base - f.p_world), 0.1);
    EXPECT_NEAR(n_top.dot(p_base - f.p_world), 0.12, 0.011);  // on the top face
    EXPECT_DOUBLE_EQ(f.quality, 1.0);
  }
  // The start holds and the checker accepts it on the true plate.
  FootholdPlannerConfig config;
  config.time_budget_s = 5.0;
  FootholdPlanner planner(robot(), map, config);
  const PlanResult result = planner.plan(request);
  EXPECT_NE(result.status, PlanStatus::kInvalidStart) << result.message;
  if (result.status == PlanStatus::kFound)
    EXPECT_TRUE(checkPlan(mesh, robot(), result.plan, std::nullopt).ok);
}

TEST(MakePlanRequest, RefusesAStanceWhoseFeetOnlyFindSurfacesFacingAwayFromTheBody) {
  // The base under a 10 cm plate, the feet given on its top face: no surface near a foot faces
  // the body.
  const std::string yaml =
      "format: 1\nname: wrong_side\ndescription: feet on the far face\n"
      "gravity: [0.0, 0.0, -9.81]\nsolids:\n  - name: plate\n    shape: box\n"
      "    center: [0.0, 0.0, -0.05]\n    size: [2.0, 2.0, 0.1]\n    material: steel\n"
      "stances:\n  start:\n    base_position: [0.0, 0.0, -0.22]\n"
      "    base_rpy_deg: [180.0, 0.0, 0.0]\n    feet:\n      LF: [0.31, -0.31, 0.0]\n"
      "      RF: [0.31, 0.31, 0.0]\n      LH: [-0.31, -0.31, 0.0]\n      RH: [-0.31, 0.31, 0.0]\n"
      "goals:\n  g:\n    base_position: [1.0, 0.0, -0.22]\n    base_normal: [0.0, 0.0, -1.0]\n"
      "    tolerance_m: 0.1\n";
  const Scene scene = parseScene(yaml, "wrong_side.yaml");
  const SceneMesh mesh(scene);
  const SurfaceMap map = SurfaceMap::fromScene(mesh, robot().adhesion());
  try {
    makePlanRequest(scene, map, robot());
    FAIL() << "no InputError";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("wrong_side.yaml: stance 'start': foot LF"), std::string::npos) << what;
    EXPECT_NE(what.find("face away from the base"), std::string::npos) << what;
  }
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

TEST(FootholdPlanner, LiftsASwingHigherToStepOverABar) {
  // A 60 mm flat bar across a steel floor, between the start and the goal: a swing at the plan's
  // 5 cm clearance hits it, so the steps that cross it lift higher, and the checker (which
  // follows each step's clearance) accepts the plan.
  const std::string yaml =
      "format: 1\nname: one_bar\ndescription: a 60 mm bar across a floor\n"
      "gravity: [0.0, 0.0, -9.81]\nsolids:\n  - name: floor\n    shape: box\n"
      "    center: [0.5, 0.0, -0.01]\n    size: [3.0, 1.6, 0.02]\n    material: steel\n"
      "  - name: bar\n    shape: box\n    center: [0.55, 0.0, 0.03]\n    size: [0.012, 1.6, 0.06]\n"
      "    material: steel\nstances:\n  start:\n    base_position: [0.0, 0.0, 0.12]\n"
      "    base_rpy_deg: [0.0, 0.0, 0.0]\ngoals:\n  across:\n    base_position: [1.1, 0.0, 0.12]\n"
      "    base_normal: [0.0, 0.0, 1.0]\n    tolerance_m: 0.1\n";
  const Scene scene = parseScene(yaml, "one_bar.yaml");
  const SceneMesh mesh(scene);
  const SurfaceMap map = SurfaceMap::fromScene(mesh, robot().adhesion());
  FootholdPlannerConfig config;
  config.time_budget_s = 20.0;
  config.body_path_refine_iterations = 0;
  FootholdPlanner planner(robot(), map, config);
  const PlanRequest request = makePlanRequest(scene, map, robot(), "", "across");
  const PlanResult result = planner.plan(request);
  ASSERT_EQ(result.status, PlanStatus::kFound) << result.message;
  int lifted = 0;
  for (const PlanStep& s : result.plan.steps) {
    if (s.swing_clearance_m == 0.0) continue;
    ++lifted;
    EXPECT_GT(s.swing_clearance_m, config.swing_clearance_m);
    EXPECT_LE(s.swing_clearance_m, config.max_swing_clearance_m + 1e-9);
    EXPECT_DOUBLE_EQ(result.plan.swingClearance_m(s), s.swing_clearance_m);
  }
  EXPECT_GE(lifted, 1);
  const PlanCheckReport check = checkPlan(mesh, robot(), result.plan, std::nullopt);
  EXPECT_TRUE(check.ok) << check.summary();
  // The checker follows each step's own clearance: lifted only 1 cm, the swings that cross the
  // 6 cm bar go through it. (At the plan's 5 cm they may pass the checker's exact mesh where the
  // planner's 2 cm map cells did not: since footholds keep room for their pads, 7.3 cm, from the
  // bar, seed 1's plan does.)
  FootholdPlan flat = result.plan;
  for (PlanStep& s : flat.steps) {
    if (s.swing_clearance_m > 0.0) s.swing_clearance_m = 0.01;
  }
  EXPECT_FALSE(checkPlan(mesh, robot(), flat, std::nullopt).ok);
}

TEST(FootholdPlanner, SearchesAgainWithoutTheTransitionBoundWhenNoSequenceKeepsIt) {
  // No transition can take fewer steps than there are feet: with a bound of 3 every crossing is
  // cut, and the plan comes from the search of the first path without the bound.
  FootholdPlannerConfig config;
  config.time_budget_s = 30.0;
  config.max_transition_steps = 3;
  const Outcome o = planAndCheck("wall_to_ceiling", "", config);
  ASSERT_EQ(o.result.status, PlanStatus::kFound) << o.result.message;
  EXPECT_TRUE(o.check.ok) << o.check.summary();
  EXPECT_GT(o.result.search.transition_cuts, 0);
  EXPECT_GE(o.result.search.unbounded_searches, 1);
  // The plan over the bound (from the first body path whose unbounded search finds one) is kept
  // while two more body paths are searched with the bound.
  EXPECT_EQ(o.result.body_paths, o.result.search.unbounded_searches + 2);
  EXPECT_GE(transitionSteps(o.result.plan, {-1, 0, 0}), 4);
  // Without a bound nothing is cut.
  config.max_transition_steps = 0;
  const Outcome u = planAndCheck("wall_to_ceiling", "", config);
  ASSERT_EQ(u.result.status, PlanStatus::kFound) << u.result.message;
  EXPECT_EQ(u.result.search.transition_cuts, 0);
  EXPECT_EQ(u.result.search.unbounded_searches, 0);
}

TEST(FootholdPlanner, GivesUpABodyPathOnWhichTheSearchStallsAndPlansAnother) {
  // With no expansion allowed without progress, every crawl stalls at once: each body path is
  // given up (not searched until the budget is spent) and the next one planned.
  FootholdPlannerConfig config;
  config.max_stalled_expansions = 0;
  config.max_body_paths = 3;
  config.time_budget_s = 20.0;
  const Outcome o = planAndCheck("wall", "near", config);
  EXPECT_EQ(o.result.status, PlanStatus::kNoPath);
  EXPECT_EQ(o.result.body_paths, 3);
  EXPECT_NE(o.result.message.find("stalled"), std::string::npos) << o.result.message;
  EXPECT_LT(o.result.planning_time_s, config.time_budget_s);
}

TEST(FootholdPlanner, PlansTheSameWhateverWasPlannedBeforeInTheProcess) {
  // Every budget counts work (planner iterations, expansions, footholds checked) and OMPL is
  // reseeded at every plan: the same request gives the same plan, also after other plans.
  const Outcome a = planAndCheck("ground_to_wall", "");
  planAndCheck("wall", "near");
  const Outcome b = planAndCheck("ground_to_wall", "");
  ASSERT_EQ(a.result.status, PlanStatus::kFound) << a.result.message;
  EXPECT_FALSE(a.result.wall_clock_guard);
  ASSERT_EQ(a.result.plan.steps.size(), b.result.plan.steps.size());
  for (size_t k = 0; k < a.result.plan.steps.size(); ++k) {
    EXPECT_EQ(a.result.plan.steps[k].leg, b.result.plan.steps[k].leg) << "step " << k;
    EXPECT_EQ(a.result.plan.steps[k].to.p_world, b.result.plan.steps[k].to.p_world) << "step " << k;
  }
  EXPECT_EQ(a.result.body_path_iterations, b.result.body_path_iterations);
  EXPECT_EQ(a.result.search.candidates_checked, b.result.search.candidates_checked);
}

TEST(FootholdPlanner, NamesTheWallClockGuardWhenItStopsAPlan) {
  FootholdPlannerConfig config;
  config.time_budget_s = 1e-4;
  const Outcome o = planAndCheck("wall_to_ceiling", "", config);
  EXPECT_EQ(o.result.status, PlanStatus::kTimeout) << o.result.message;
  EXPECT_TRUE(o.result.wall_clock_guard);
}

TEST(FootholdPlanner, LandsEveryFootWithinTheLandingTiltAndKeepsJointsInsideTheirMargins) {
  // The executable model (LegGeometry, core/pad_landing.h): a foot lands along its tibia, short
  // of its foothold, so the ankle tilt of its touchdown posture at the step's body pose is what
  // the pad meets the surface with; every joint of every stance and touchdown stays
  // joint_limit_margin_rad inside its limits.
  const LegGeometry& g = robot().legGeometry();
  for (const char* scene : {"ground_to_wall", "wall_to_ceiling"}) {
    const Outcome o = planAndCheck(scene, "");
    ASSERT_EQ(o.result.status, PlanStatus::kFound) << scene << ": " << o.result.message;
    EXPECT_TRUE(o.check.ok) << scene << ": " << o.check.summary();
    const FootholdPlan& p = o.result.plan;
    double worst = 0.0;
    for (size_t k = 0; k < p.steps.size(); ++k) {
      const PlanStep& s = p.steps[k];
      const LegKinematics& kin = robot().leg(s.leg);
      const Eigen::Vector3d& q = p.stances[k + 1].q[index(s.leg)];
      const PadLanding landing = padLanding(kin, s.T_world_base, s.to.p_world, s.to.n_world,
                                            robot().magnet().pad_radius_m, q);
      ASSERT_TRUE(landing.ok) << scene << " step " << k;
      EXPECT_TRUE(kin.withinPlanningLimits(landing.q)) << scene << " step " << k;
      worst = std::max(worst, landing.tilt_rad);
      EXPECT_LE(landing.tilt_rad, g.landing_tilt_limit_rad + 1e-9) << scene << " step " << k;
      for (Leg leg : kAllLegs)
        EXPECT_TRUE(robot().leg(leg).withinPlanningLimits(p.stances[k + 1].q[index(leg)]))
            << scene << " stance " << k + 1 << " leg " << toString(leg);
    }
    // The bound is used: corner landings are tilted (it would pass trivially at 0).
    EXPECT_GT(worst, 0.3) << scene;
  }
}

TEST(FootholdPlanner, EveryLegKeepsTheIkBranchItStartsOn) {
  // A swing lands on the IK branch it lifts off with (the controller's IK follows the leg from
  // where it is), so a plan in which a leg stands on another branch after a step is one the robot
  // does not walk. With seed 3, wall_to_ground's first ground landing had another branch within
  // the landing tilt where the one the leg lifts off with touches down 70° tilted (the walk fell).
  for (const auto& [scene, seed] : std::vector<std::pair<const char*, unsigned>>{
           {"ground_to_wall", 1}, {"wall_to_ceiling", 1}, {"wall_to_ground", 3}}) {
    FootholdPlannerConfig config;
    config.seed = seed;
    const Outcome o = planAndCheck(scene, "", config);
    ASSERT_EQ(o.result.status, PlanStatus::kFound) << scene << ": " << o.result.message;
    EXPECT_TRUE(o.check.ok) << scene << ": " << o.check.summary();
    const FootholdPlan& p = o.result.plan;
    for (size_t k = 1; k < p.stances.size(); ++k) {
      for (Leg leg : kAllLegs) {
        const LegKinematics& kin = robot().leg(leg);
        const Eigen::Vector3d& q0 = p.stances[0].q[index(leg)];
        const Eigen::Vector3d& q = p.stances[k].q[index(leg)];
        EXPECT_EQ(kin.kneeUp(q), kin.kneeUp(q0))
            << scene << " stance " << k << " " << toString(leg);
        EXPECT_EQ(kin.reachesOver(q), kin.reachesOver(q0))
            << scene << " stance " << k << " " << toString(leg);
      }
    }
  }
}

TEST(FootholdPlanner, LeavesEveryPadRoomToSwingNearAConcaveCorner) {
  // The pad swings 10-35° on its passive ankle in the air, so a foothold needs room for it in
  // any orientation: RobotModel::padReach_m() around the ankle free of the other surface. With
  // seeds 1 and 2, ceiling_to_wall put a front foot on the ceiling 4.5 cm from the wall; its pad
  // touched the wall first, stood on its edge and rolled over until the tibia hit (both walks
  // fell). The ceiling is z = 2.4 over x < 0, the wall x = 0 below it.
  const double reach = robot().padReach_m();
  for (unsigned seed : {1u, 2u}) {
    FootholdPlannerConfig config;
    config.seed = seed;
    const Outcome o = planAndCheck("ceiling_to_wall", "", config);
    ASSERT_EQ(o.result.status, PlanStatus::kFound) << o.result.message;
    EXPECT_TRUE(o.check.ok) << o.check.summary();
    for (const PlanStep& step : o.result.plan.steps) {
      const Eigen::Vector3d& p = step.to.p_world;
      const bool on_ceiling = step.to.n_world.z() < -0.5;
      const double room = on_ceiling ? -p.x() : 2.4 - p.z();
      EXPECT_GE(room, reach - 1e-6)
          << "seed " << seed << ": " << toString(step.leg) << " at " << p.transpose();
    }
    if (seed != 1) continue;
    // The checker rejects a foothold without that room, saying why: the ceiling foothold nearest
    // the wall moved to 4.5 cm from it (where seed 1 had put RF), until its leg steps again.
    FootholdPlan moved = o.result.plan;
    size_t k = 0;
    for (size_t j = 0; j < moved.steps.size(); ++j) {
      const Foothold& f = moved.steps[j].to;
      if (f.n_world.z() < -0.5 &&
          (moved.steps[k].to.n_world.z() > -0.5 || f.p_world.x() > moved.steps[k].to.p_world.x()))
        k = j;
    }
    const Leg leg = moved.steps[k].leg;
    moved.steps[k].to.p_world.x() = -0.045;
    for (size_t j = k + 1; j < moved.stances.size(); ++j) {
      moved.stances[j].feet[index(leg)].p_world = moved.steps[k].to.p_world;
      if (j < moved.steps.size() && moved.steps[j].leg == leg) {
        moved.steps[j].from.p_world = moved.steps[k].to.p_world;
        break;
      }
    }
    const PlanCheckReport r =
        checkPlan(*world("ceiling_to_wall").mesh, robot(), moved, std::nullopt);
    EXPECT_FALSE(r.ok);
    bool said = false;
    for (const auto& issue : r.issues) {
      said = said || (issue.step == static_cast<int>(k) &&
                      issue.what.find("pad's reach") != std::string::npos);
    }
    EXPECT_TRUE(said) << r.summary();
  }
}

TEST(FootholdPlanner, KeepsEveryPadOnItsFaceAcrossTheRibsOfAHull) {
  // A ship rib is a flat bar 12 mm thick, its top 4-6 cm above the plate: narrower than the
  // 6 cm pad. Planned onto it (ship_hull_ribs variants 11 and 19 of seed 1 did, quality 0.5
  // from the weld seams beside it), the pad rolled off the bar and the body or a hip came down
  // on the rib (both walks fell). Every foothold of the first 20 variants' plans has the plate
  // or a rib top under its pad to within pad_overhang_m of its rim, which the checker measures.
  const SceneVariantConfig variants = SceneVariantConfig::forRobot(robot());
  int planned = 0;
  for (int i = 0; i < 20; ++i) {
    const SceneVariant v = makeSceneVariant("ship_hull_ribs", 1, i, variants);
    const SceneMesh mesh(v.scene);
    const SurfaceMap map = SurfaceMap::fromScene(mesh, robot().adhesion());
    FootholdPlanner planner(robot(), map);
    const PlanResult result = planner.plan(makePlanRequest(v.scene, map, robot(), "start", "goal"));
    if (result.status != PlanStatus::kFound) continue;
    ++planned;
    const PlanCheckReport check = checkPlan(mesh, robot(), result.plan, std::nullopt);
    EXPECT_TRUE(check.ok) << v.scene.name << ": " << check.summary();
    for (const PlanStep& step : result.plan.steps) {
      // Ribs stand on the plate (z = 0) across x; a foothold above it is on a rib's top.
      EXPECT_LT(step.to.p_world.z(), 0.005)
          << v.scene.name << ": " << toString(step.leg) << " at " << step.to.p_world.transpose();
    }
  }
  EXPECT_GE(planned, 15);

  // The checker rejects a foothold on a rib's top, saying how far its pad hangs over: the
  // foothold of the first step moved onto rib_1 of variant 11 (the bar at x = 1), its leg's
  // stances with it.
  const SceneVariant v = makeSceneVariant("ship_hull_ribs", 1, 11, variants);
  const SceneMesh mesh(v.scene);
  const SurfaceMap map = SurfaceMap::fromScene(mesh, robot().adhesion());
  const PlanResult result =
      FootholdPlanner(robot(), map).plan(makePlanRequest(v.scene, map, robot(), "start", "goal"));
  ASSERT_EQ(result.status, PlanStatus::kFound) << result.message;
  const Solid* rib = nullptr;
  for (const Solid& s : v.scene.solids) {
    if (s.name == "rib_1") rib = &s;
  }
  ASSERT_NE(rib, nullptr);
  FootholdPlan moved = result.plan;
  const Leg leg = moved.steps[0].leg;
  const Eigen::Vector3d top(rib->T_world_solid.translation().x(), moved.steps[0].to.p_world.y(),
                            rib->T_world_solid.translation().z() + 0.5 * rib->size_m.z());
  moved.steps[0].to.p_world = top;
  for (size_t j = 1; j < moved.stances.size(); ++j) {
    moved.stances[j].feet[index(leg)].p_world = top;
    if (j < moved.steps.size() && moved.steps[j].leg == leg) {
      moved.steps[j].from.p_world = top;
      break;
    }
  }
  const PlanCheckReport check = checkPlan(mesh, robot(), moved, std::nullopt);
  EXPECT_FALSE(check.ok);
  bool said = false;
  for (const PlanIssue& issue : check.issues) {
    said = said || issue.what.find("over the edge of its face") != std::string::npos;
  }
  EXPECT_TRUE(said) << check.summary();
}

// The robot configuration with `from` replaced by `to`, in a folder of its own beside a copy of
// the camera file it names.
RobotModel robotWith(const std::string& from, const std::string& to) {
  const std::string dir = std::string(::testing::TempDir()) + "/ferroclimb_planner_robot_" +
                          ::testing::UnitTest::GetInstance()->current_test_info()->name();
  std::filesystem::create_directories(dir);
  std::ifstream in(FERROCLIMB_SOURCE_DIR "/config/magnecko.yaml");
  std::stringstream text;
  text << in.rdbuf();
  std::string yaml = text.str();
  const size_t at = yaml.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) yaml.replace(at, from.size(), to);
  std::ofstream(dir + "/robot.yaml") << yaml;
  std::filesystem::copy_file(FERROCLIMB_SOURCE_DIR "/config/d435.yaml", dir + "/d435.yaml",
                             std::filesystem::copy_options::overwrite_existing);
  return RobotModel::load(dir + "/robot.yaml");
}

TEST(PlanChecker, RejectsLandingsTiltedBeyondTheRobotsLimitAndLegsThickerThanTheyClear) {
  const World& w = world("wall_to_ceiling");
  const Outcome o = planAndCheck("wall_to_ceiling", "");
  ASSERT_EQ(o.result.status, PlanStatus::kFound) << o.result.message;
  ASSERT_TRUE(o.check.ok) << o.check.summary();
  auto issues = [&](const RobotModel& r) {
    std::string all;
    for (const PlanIssue& i : checkPlan(*w.mesh, r, o.result.plan, std::nullopt).issues)
      all += i.what + "\n";
    return all;
  };
  // The same plan, judged with a robot whose pads may land only 10 deg tilted ...
  const std::string tilted =
      issues(robotWith("landing_tilt_limit_deg: 40", "landing_tilt_limit_deg: 10"));
  EXPECT_NE(tilted.find("lands tilted"), std::string::npos) << tilted;
  // ... and with knee actuators of 12 cm radius: the axes are clear, the shapes are not.
  const std::string thick = issues(robotWith("diameter_m: 0.074", "diameter_m: 0.24"));
  EXPECT_TRUE(thick.find("collides with the structure") != std::string::npos ||
              thick.find("hits the structure") != std::string::npos)
      << thick;
}

}  // namespace
}  // namespace ferroclimb

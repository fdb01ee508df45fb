// A pad planned to land tilted near its flip angle is not pressed straight down when its touch
// has not been felt by the swing curve's end: it follows the schedule's roll about the edge where
// it should touch first (CrawlControllerConfig::pad_roll_search_flip_margin_rad). On two
// ground_to_wall variants of `bench walk` (seed 1) a hind pad planned at 21.5° touched at 28–30°
// (it hangs on its springs), and the straight-down search turned it over to 47–51° before the
// touch was felt: the robot held (foot_slip) once the pad was loaded. Planned and walked as
// `bench walk` does: the default planner on the variant's true surfaces, the MPC on the robot's
// estimate with its sensor model.

#include <gtest/gtest.h>

#include <string>

#include "ferroclimb/closed_loop/sim_run.h"
#include "ferroclimb/core/robot_model.h"
#include "ferroclimb/datasets/scene.h"
#include "ferroclimb/datasets/scene_mesh.h"
#include "ferroclimb/datasets/scene_variants.h"
#include "ferroclimb/foothold_planner/foothold_planner.h"

namespace ferroclimb {
namespace {

SimRunResult walkVariant(int index, const std::optional<double>& flip_margin_rad) {
  static const RobotModel robot =
      RobotModel::load(std::string(FERROCLIMB_SOURCE_DIR) + "/config/magnecko.yaml");
  const SceneVariant v =
      makeSceneVariant("ground_to_wall", 1, index, SceneVariantConfig::forRobot(robot));
  const SceneMesh mesh(v.scene);
  const SurfaceMap map = SurfaceMap::fromScene(mesh, robot.adhesion());
  const PlanResult planned = FootholdPlanner(robot, map, FootholdPlannerConfig{})
                                 .plan(makePlanRequest(v.scene, map, robot, "start", "goal"));
  EXPECT_EQ(planned.status, PlanStatus::kFound) << planned.message;
  SimRunOptions options;
  options.goal = "goal";
  options.duration_s = 30.0;
  options.progress = false;
  options.plan = planned.plan;
  options.pad_roll_search_flip_margin_rad = flip_margin_rad;
  return runSimulation(v.scene, robot, options);
}

TEST(GroundLanding, APadPlannedNearItsFlipAngleRollsBeforeItIsPressedAndTheWalkReachesTheGoal) {
  for (const int index : {20, 23}) {
    SCOPED_TRACE("ground_to_wall variant " + std::to_string(index));
    const SimRunResult r = walkVariant(index, std::nullopt);
    EXPECT_TRUE(r.goal_reached) << r.failure << ", steps " << r.steps_completed;
    EXPECT_FALSE(r.fell) << r.failure;
  }
}

TEST(GroundLanding, SearchedStraightDownTheSamePadTurnsOverAndTheRobotHolds) {
  // Every landing searched straight down (the margin below any tilt).
  const SimRunResult r = walkVariant(23, -10.0);
  EXPECT_FALSE(r.goal_reached) << "steps " << r.steps_completed;
  EXPECT_FALSE(r.fell) << r.failure;
  EXPECT_EQ(r.failure, "safe hold: foot_slip");
}

}  // namespace
}  // namespace ferroclimb

// The controller releases a magnet only when its support check says the other feet hold the
// robot (locomotion/support_check.h), and the planner plans every release with its own static
// check (foothold_planner/static_stability.h): both must see the same robot. The planner puts
// the centre of mass where the legs' joint angles put it; the controller put it where the nominal
// stance does, 2 cm away on a wall_to_ground corner stance, and refused releases the planner had
// planned with an adhesion margin of 0.11 (`bench walk` wall_to_ground variants 18 and 19, both a
// safe hold with release_refused after one step).

#include <gtest/gtest.h>

#include <string>

#include "ferroclimb/closed_loop/sim_run.h"
#include "ferroclimb/datasets/scene_mesh.h"
#include "ferroclimb/foothold_planner/plan_checker.h"
#include "variant_plan.h"

namespace ferroclimb {
namespace {

TEST(ReleaseSupport, TheControllerReleasesEveryFootThePlannerReleasesOnATightCornerStance) {
  const RobotModel& robot = test::referenceRobot();
  for (int index : {18, 19}) {
    const test::PlannedVariant pv = test::planVariant("wall_to_ground", index);
    const SceneVariant& v = pv.variant;
    const PlanResult& planned = pv.planned;
    SCOPED_TRACE(v.scene.name);
    ASSERT_EQ(planned.status, PlanStatus::kFound) << planned.message;
    ASSERT_TRUE(checkPlan(SceneMesh(v.scene), robot, planned.plan, std::nullopt).ok);
    // The plan releases a foot where the other three hold with little to spare.
    EXPECT_LT(planned.plan.minAdhesionMargin(), 0.2);

    SimRunOptions options;
    options.controller = ControllerKind::kMpc;
    options.duration_s = 30.0;
    options.progress = false;
    options.plan = planned.plan;
    const SimRunResult r = runSimulation(v.scene, robot, options);
    EXPECT_EQ(r.releases_refused, 0) << r.failure;
    EXPECT_TRUE(r.goal_reached) << r.failure << ", steps " << r.steps_completed;
    EXPECT_FALSE(r.fell) << r.failure;
  }
}

}  // namespace
}  // namespace ferroclimb

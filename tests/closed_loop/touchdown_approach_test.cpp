// Pads land as planned when a climbing swing ends slowly and within the motors' speed. The passive
// ankle's centring springs are soft: a swing that ran into its touchdown at the motors' speed
// limit swung the pad on its springs, and on ceiling_to_wall variant 4 of `bench walk` pads planned
// at 1-20° met the wall and the ceiling 11-23° more tilted; the last one turned over, slipped, and
// the walk ended in a safe hold (foot_slip). With the schedule's touchdown approach
// (GaitConfig::touchdown_approach_m) and climbing swings at 0.8 of the motors' speed
// (swing_max_joint_speed_fraction), they touch within 9° of their plan and the walk reaches the
// goal.

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "ferroclimb/closed_loop/sim_run.h"
#include "ferroclimb/core/pad_landing.h"
#include "variant_plan.h"

namespace ferroclimb {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

TEST(TouchdownApproach, ClimbingPadsTouchNearTheirPlannedTiltAndTheCornerIsWalked) {
  const RobotModel& robot = test::referenceRobot();
  const test::PlannedVariant pv = test::planVariant("ceiling_to_wall", 4);
  const SceneVariant& v = pv.variant;
  ASSERT_EQ(pv.planned.status, PlanStatus::kFound) << pv.planned.message;
  const FootholdPlan& plan = pv.planned.plan;

  SimRunOptions options;
  options.controller = ControllerKind::kMpc;
  options.duration_s = 40.0;
  options.progress = false;
  options.plan = plan;
  const SimRunResult r = runSimulation(v.scene, robot, options);
  EXPECT_TRUE(r.goal_reached) << r.failure << ", steps " << r.steps_completed;
  EXPECT_FALSE(r.fell) << r.failure;

  // Each leg's n-th swing in the walk is its n-th step in the plan; the pad's tilt when it first
  // touches in that swing against the tilt the plan lands it with, for the pads planned to land
  // nearly flat (below 25°: the tilted ones touch on their rim as planned and are rolled).
  std::array<std::vector<size_t>, kNumLegs> steps_of;
  for (size_t k = 0; k < plan.steps.size(); ++k) steps_of[index(plan.steps[k].leg)].push_back(k);
  int checked = 0;
  for (int l = 0; l < kNumLegs; ++l) {
    int swing = -1;
    bool touched = true;
    for (size_t i = 1; i < r.samples.size(); ++i) {
      const FootSample& before = r.samples[i - 1].feet[l];
      const FootSample& f = r.samples[i].feet[l];
      if (before.planned_stance && !f.planned_stance) {
        ++swing;
        touched = false;
      }
      // The first sample of the swing in which the pad touches after it was in the air.
      if (touched || f.planned_stance || !f.contact || before.contact) continue;
      touched = true;
      if (swing < 0 || swing >= static_cast<int>(steps_of[l].size())) continue;
      const size_t k = steps_of[l][swing];
      const PlanStep& step = plan.steps[k];
      const PadLanding landing =
          padLanding(robot.leg(step.leg), step.T_world_base, step.to.p_world, step.to.n_world,
                     robot.magnet().pad_radius_m, plan.stances[k + 1].q[l]);
      if (!landing.ok || landing.tilt_rad >= 25.0 * kDeg) continue;
      ++checked;
      EXPECT_LE(f.pad_tilt_rad, landing.tilt_rad + 12.0 * kDeg)
          << "step " << k << " " << toString(step.leg) << " planned at " << landing.tilt_rad / kDeg
          << "°, touched at " << f.pad_tilt_rad / kDeg << "°";
    }
  }
  EXPECT_GE(checked, 5);
}

}  // namespace
}  // namespace ferroclimb

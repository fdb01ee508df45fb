// The foothold planner's corner plans, planned on the scenes' true surfaces with the default
// configuration (every budget counts work, so a plan does not depend on the load), walked by the
// MPC in the MuJoCo simulation with the default latency to the goal; every pad that touched down
// beyond its flip angle is rolled flat (core/pad_landing.h). All twelve stored cases (four corner
// families × seeds 1-3) since 2026-12-24 (the magnet record that waits for a switch under way and
// the MPC's damping; docs/LOCOMOTION.md, docs/MPC.md); before, 11: wall_to_ceiling 3 held
// (foot_slip) after 5 of 10 steps.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <tuple>

#include "ferroclimb/closed_loop/sim_run.h"
#include "ferroclimb/core/robot_model.h"
#include "ferroclimb/datasets/scene.h"
#include "ferroclimb/datasets/scene_mesh.h"
#include "ferroclimb/drivers/hardware_interface.h"
#include "ferroclimb/foothold_planner/foothold_planner.h"

namespace ferroclimb {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

class CornerPlanSim : public ::testing::TestWithParam<std::tuple<const char*, int>> {};

TEST_P(CornerPlanSim, MpcWalksThePlannersPlanToTheGoalAndRollsEveryTiltedPadFlat) {
  const auto [name, seed] = GetParam();
  const RobotModel robot =
      RobotModel::load(std::string(FERROCLIMB_SOURCE_DIR) + "/config/magnecko.yaml");
  const Scene scene =
      loadScene(std::string(FERROCLIMB_SOURCE_DIR) + "/datasets/scenes/" + name + ".yaml");
  const SceneMesh mesh(scene);
  const SurfaceMap map = SurfaceMap::fromScene(mesh, robot.adhesion());
  FootholdPlannerConfig config;
  config.seed = seed;
  FootholdPlanner planner(robot, map, config);
  const PlanResult planned = planner.plan(makePlanRequest(scene, map, robot, "", ""));
  ASSERT_EQ(planned.status, PlanStatus::kFound) << planned.message;
  ASSERT_GE(planned.plan.steps.size(), 6u);

  SimRunOptions options;
  options.controller = ControllerKind::kMpc;
  options.duration_s = 30.0;
  options.progress = false;
  options.plan = planned.plan;
  // The planner and the controller under exact sensing, on the simulator's true body state: what
  // these bounds were set for. The same plans on the robot's sensors and its own estimate:
  // estimated_state_sim_test.cpp.
  options.state = SimStateSource::kTruth;
  options.robot_sensors = false;
  const SimRunResult r = runSimulation(scene, robot, options);
  EXPECT_TRUE(r.success) << r.failure;
  EXPECT_TRUE(r.goal_reached);
  EXPECT_FALSE(r.fell);
  EXPECT_EQ(r.steps_completed, static_cast<int>(planned.plan.steps.size()))
      << "every planned step walked";
  EXPECT_LT(r.max_base_position_error_m, 0.05);
  EXPECT_EQ(r.mpc_failures, 0);

  // A pad that touched beyond atan(r / L) = 26.6° (where a press alone rolls it further over) has
  // been rolled to within 15° of flat when its foot stands (without the roll such pads stood at
  // 38-46°). What the stance does with it afterwards is not asserted: on ceiling_to_wall a pad that
  // stood 13° off flat rolled back to 51° under the MPC's shear (docs/LOCOMOTION.md).
  const double flip = std::atan(robot.magnet().pad_radius_m / robot.legGeometry().foot_length_m);
  int rolled = 0;
  for (int l = 0; l < kNumLegs; ++l) {
    bool airborne = false;
    double touch_tilt = 0.0;
    for (size_t k = 1; k < r.samples.size(); ++k) {
      const FootSample& f = r.samples[k].feet[l];
      const FootSample& before = r.samples[k - 1].feet[l];
      if (!f.planned_stance && !f.contact) airborne = true;
      if (!f.planned_stance && f.contact && airborne) {
        touch_tilt = std::max(touch_tilt, f.pad_tilt_rad);
        airborne = false;
      }
      if (f.planned_stance && !before.planned_stance && touch_tilt > flip) {
        ++rolled;
        EXPECT_LT(f.pad_tilt_rad, 15.0 * kDeg)
            << name << ": " << toString(static_cast<Leg>(l)) << " touched at " << touch_tilt / kDeg
            << " deg, stood at t = " << r.samples[k].t_s;
      }
      if (f.planned_stance) touch_tilt = 0.0;
    }
  }
  EXPECT_GE(rolled, 1) << "a corner walk lands pads beyond the flip angle";

  // Every knee stays on the side the plan bends it to (the planner checked the legs' clearance on
  // that branch; a stretched stance knee that passed straight met the ceiling as the body turned
  // up to it).
  for (Leg leg : kAllLegs) {
    const double side = planned.plan.stances.front().q[index(leg)][2] >= 0.0 ? 1.0 : -1.0;
    double least = 1e9, at = 0.0;
    for (const SimSample& s : r.samples) {
      const double bend = side * s.q_rad[jointIndex(leg, 2)];
      if (bend < least) least = bend, at = s.t_s;
    }
    EXPECT_GT(least, 0.0) << name << ": " << toString(leg) << "'s knee passed straight, " << least
                          << " rad at t = " << at << " s";
  }
}

INSTANTIATE_TEST_SUITE_P(
    Corners, CornerPlanSim,
    ::testing::Values(std::make_tuple("ground_to_wall", 1), std::make_tuple("ground_to_wall", 2),
                      std::make_tuple("ground_to_wall", 3), std::make_tuple("wall_to_ceiling", 1),
                      std::make_tuple("wall_to_ceiling", 2), std::make_tuple("wall_to_ceiling", 3),
                      std::make_tuple("ceiling_to_wall", 1), std::make_tuple("ceiling_to_wall", 2),
                      std::make_tuple("ceiling_to_wall", 3), std::make_tuple("wall_to_ground", 1),
                      std::make_tuple("wall_to_ground", 2), std::make_tuple("wall_to_ground", 3)));

}  // namespace
}  // namespace ferroclimb

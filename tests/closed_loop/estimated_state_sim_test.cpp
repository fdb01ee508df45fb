// The closed loop on what the robot measures: the MPC driven by the robot's own Kalman filter
// (IMU, joint encoders and torques with the robot config's sensor model, magnets, the planes of
// the held surfaces), beside the same runs on the simulator's truth with the same sensors.
#include <gtest/gtest.h>

#include <string>
#include <tuple>

#include "ferroclimb/closed_loop/sim_run.h"
#include "ferroclimb/core/robot_model.h"
#include "ferroclimb/datasets/scene.h"
#include "ferroclimb/datasets/scene_mesh.h"
#include "ferroclimb/foothold_planner/foothold_planner.h"

namespace ferroclimb {
namespace {

const RobotModel& robot() {
  static const RobotModel r =
      RobotModel::load(std::string(FERROCLIMB_SOURCE_DIR) + "/config/magnecko.yaml");
  return r;
}

Scene stored(const std::string& name) {
  return loadScene(std::string(FERROCLIMB_SOURCE_DIR) + "/datasets/scenes/" + name + ".yaml");
}

SimRunOptions mpcRun(double duration_s, SimStateSource state) {
  SimRunOptions options;
  options.controller = ControllerKind::kMpc;
  options.duration_s = duration_s;
  options.progress = false;
  options.state = state;
  return options;
}

/// What the filter must keep to on any walk (the bounds: along the surface normal 1 cm,
/// tilt 1 degree).
void expectEstimateBounded(const SimRunResult& r, const std::string& what) {
  EXPECT_LT(r.estimate.normal_error_max_m, 0.01) << what;
  EXPECT_LT(r.estimate.tilt_error_max_deg, 1.0) << what;
  EXPECT_LT(r.estimate.position_error_max_m, 0.02) << what;
}

class CrawlOnTheEstimate : public ::testing::TestWithParam<const char*> {};

TEST_P(CrawlOnTheEstimate, IsAsFastAsOnTheTruthAndDriftsUnderOnePercent) {
  const Scene scene = stored(GetParam());
  const SimRunResult truth = runSimulation(scene, robot(), mpcRun(20.0, SimStateSource::kTruth));
  const SimRunResult est = runSimulation(scene, robot(), mpcRun(20.0, SimStateSource::kEstimated));
  ASSERT_TRUE(truth.success) << truth.failure;
  EXPECT_TRUE(est.success) << est.failure;
  EXPECT_EQ(est.state, SimStateSource::kEstimated);
  EXPECT_TRUE(est.robot_sensors);
  EXPECT_NEAR(est.mean_speed_mps, truth.mean_speed_mps, 0.1 * truth.mean_speed_mps);
  EXPECT_GT(est.path_length_m, 0.5);
  EXPECT_LT(est.estimate.drift_per_m, 0.01);
  expectEstimateBounded(est, GetParam());
  // The filter ran every tick.
  EXPECT_GT(est.estimate.update_us.size(), 9000u);
}

INSTANTIATE_TEST_SUITE_P(Surfaces, CrawlOnTheEstimate,
                         ::testing::Values("flat_ground", "wall", "ceiling"));

TEST(CrawlOnTheEstimate, TheImuAndLegsAloneDriftUnderOnePercentOnAWall) {
  SimRunOptions options = mpcRun(20.0, SimStateSource::kEstimated);
  options.estimator_surfaces = false;
  const SimRunResult r = runSimulation(stored("wall"), robot(), options);
  EXPECT_TRUE(r.success) << r.failure;
  EXPECT_LT(r.estimate.drift_per_m, 0.01);
}

// The planner's corner plans walked on the estimate: no fall, the goal, the estimate within its
// bounds.
class CornerOnTheEstimate : public ::testing::TestWithParam<std::tuple<const char*, int>> {};

TEST_P(CornerOnTheEstimate, WalksThePlannersPlanWithoutAFall) {
  const auto [name, seed] = GetParam();
  const Scene scene = stored(name);
  const SceneMesh mesh(scene);
  const SurfaceMap map = SurfaceMap::fromScene(mesh, robot().adhesion());
  FootholdPlannerConfig config;
  config.seed = seed;
  FootholdPlanner planner(robot(), map, config);
  const PlanResult planned = planner.plan(makePlanRequest(scene, map, robot(), "", ""));
  ASSERT_EQ(planned.status, PlanStatus::kFound) << planned.message;
  SimRunOptions options = mpcRun(30.0, SimStateSource::kEstimated);
  options.plan = planned.plan;
  const SimRunResult r = runSimulation(scene, robot(), options);
  EXPECT_FALSE(r.fell) << r.failure;
  EXPECT_TRUE(r.goal_reached) << r.failure;
  EXPECT_EQ(r.mpc_failures, 0);
  expectEstimateBounded(r, std::string(name) + " " + std::to_string(seed));
}

INSTANTIATE_TEST_SUITE_P(
    Corners, CornerOnTheEstimate,
    ::testing::Values(std::make_tuple("ground_to_wall", 2), std::make_tuple("ground_to_wall", 3),
                      std::make_tuple("wall_to_ceiling", 2), std::make_tuple("wall_to_ceiling", 3),
                      std::make_tuple("ceiling_to_wall", 2), std::make_tuple("ceiling_to_wall", 3),
                      std::make_tuple("wall_to_ground", 2), std::make_tuple("wall_to_ground", 3)));

}  // namespace
}  // namespace ferroclimb

// The robot placed at the start stances of the stored scenes, holding its posture.

#include <gtest/gtest.h>

#include "ferroclimb/sim/sim_world.h"

namespace ferroclimb {
namespace {

const std::string kSource = FERROCLIMB_SOURCE_DIR;

const RobotModel& robot() {
  static const RobotModel model = RobotModel::load(kSource + "/config/magnecko.yaml");
  return model;
}

/// Holds the joint angles the world was reset to, magnets unchanged unless given.
RobotCommand holdCommand(SimWorld* world, MagnetCommand magnets = MagnetCommand::kKeep) {
  RobotMeasurement measurement;
  world->hardware().read(&measurement);
  RobotCommand command;
  for (int i = 0; i < kNumJoints; ++i) {
    command.joints[i].position_rad = measurement.joints[i].position_rad;
    command.joints[i].kp_Nm_per_rad = 150.0;
    command.joints[i].kd_Nm_s_per_rad = 3.0;
  }
  command.magnets.fill(magnets);
  return command;
}

class StandingOnStoredScene : public testing::TestWithParam<std::string> {};

TEST_P(StandingOnStoredScene, StandsStillForFiveSecondsHoldingTheNominalJointTargets) {
  const Scene scene = loadScene(kSource + "/datasets/scenes/" + GetParam() + ".yaml");
  SimWorld world(scene, robot());
  // The start stances of these scenes are the nominal stance on their surface, so the posture is
  // the nominal joint targets.
  const auto nominal = robot().nominalJoints();
  RobotCommand command = holdCommand(&world, MagnetCommand::kOn);
  for (Leg leg : kAllLegs) {
    for (int j = 0; j < kJointsPerLeg; ++j) {
      command.joints[jointIndex(leg, j)].position_rad = nominal[index(leg)][j];
    }
  }
  world.hardware().write(command);
  const SimTruth start = world.truth();
  world.step(5.0);
  const SimTruth end = world.truth();
  EXPECT_LT((end.T_world_base.translation() - start.T_world_base.translation()).norm(), 0.01);
  EXPECT_LT(Eigen::Quaterniond(end.T_world_base.linear())
                .angularDistance(Eigen::Quaterniond(start.T_world_base.linear())),
            0.02);
  EXPECT_FALSE(world.fell()) << world.fallReason();
  EXPECT_FALSE(end.body_contact);
  double weight_N = robot().totalMass_kg() * scene.gravity_world.norm();
  Eigen::Vector3d support = Eigen::Vector3d::Zero();
  for (Leg leg : kAllLegs) {
    const FootTruth& foot = end.feet[index(leg)];
    EXPECT_TRUE(foot.in_contact) << toString(leg);
    EXPECT_EQ(foot.magnet_state, MagnetState::kOn);
    EXPECT_LT((foot.p_world_foot - start.feet[index(leg)].p_world_foot).norm(), 0.005);
    EXPECT_LT(foot.normal_pull_N, 0.5 * robot().magnet().normal_hold_N);
    support += foot.f_world_contact;
    for (int j = 0; j < kJointsPerLeg; ++j) {
      EXPECT_NEAR(end.q[jointIndex(leg, j)], nominal[index(leg)][j], 0.1);
    }
  }
  // Standing still, the surface carries the robot's weight.
  EXPECT_LT((support + robot().totalMass_kg() * scene.gravity_world).norm(), 0.02 * weight_N);
}

INSTANTIATE_TEST_SUITE_P(SimWorld, StandingOnStoredScene,
                         testing::Values("flat_ground", "wall", "ceiling"));

TEST(SimWorld, FallsFromTheCeilingWithEveryMagnetOffAndSaysSo) {
  const Scene scene = loadScene(kSource + "/datasets/scenes/ceiling.yaml");
  SimWorld world(scene, robot());
  world.hardware().write(holdCommand(&world, MagnetCommand::kOff));
  world.step(0.3);  // still switching off: held
  EXPECT_FALSE(world.fell()) << world.fallReason();
  world.step(1.0);
  EXPECT_TRUE(world.fell());
  EXPECT_NE(world.fallReason().find("no foot"), std::string::npos) << world.fallReason();
  const SimTruth truth = world.truth();
  EXPECT_LT(truth.T_world_base.translation().z(), 2.38 - 0.3);
  for (const FootTruth& foot : truth.feet) EXPECT_FALSE(foot.in_contact);
}

TEST(SimWorld, StandingOnTheFloorWithMagnetsOffIsNoFall) {
  const Scene scene = loadScene(kSource + "/datasets/scenes/flat_ground.yaml");
  SimWorld world(scene, robot());
  world.hardware().write(holdCommand(&world, MagnetCommand::kOff));
  world.step(2.0);
  EXPECT_FALSE(world.fell()) << world.fallReason();
  for (const FootTruth& foot : world.truth().feet) {
    EXPECT_TRUE(foot.in_contact);
    EXPECT_EQ(foot.magnet_state, MagnetState::kOff);
    EXPECT_DOUBLE_EQ(foot.adhesion_capacity_N, 0.0);
  }
}

TEST(SimWorld, BodyTouchingTheStructureIsAFall) {
  // A stance so low that the belly (half height 0.05 m) rests on the floor.
  const Scene scene = loadScene(kSource + "/datasets/scenes/flat_ground.yaml");
  SimWorld world(scene, robot());
  SceneStance low = scene.stances[0];
  low.name = "low";
  low.base_position_world.z() = 0.045;
  world.reset(low);
  EXPECT_TRUE(world.fell());
  EXPECT_TRUE(world.truth().body_contact);
  EXPECT_NE(world.fallReason().find("touches the structure"), std::string::npos)
      << world.fallReason();
}

}  // namespace
}  // namespace ferroclimb

namespace ferroclimb {
namespace {

class StandingWithPayload : public testing::TestWithParam<std::string> {};

TEST_P(StandingWithPayload, HoldsTheSevenAndAHalfKilogramPayloadForFiveSeconds) {
  const Scene scene = loadScene(kSource + "/datasets/scenes/" + GetParam() + ".yaml");
  SimConfig config;
  config.payload_kg = 7.5;
  SimWorld world(scene, robot(), config);
  // The nominal joint targets (holding the posture the payload has already pressed down would lower
  // the body once more).
  const auto nominal = robot().nominalJoints();
  RobotCommand command = holdCommand(&world, MagnetCommand::kOn);
  for (Leg leg : kAllLegs) {
    for (int j = 0; j < kJointsPerLeg; ++j) {
      command.joints[jointIndex(leg, j)].position_rad = nominal[index(leg)][j];
    }
  }
  world.hardware().write(command);
  const SimTruth start = world.truth();
  world.step(5.0);
  const SimTruth end = world.truth();
  EXPECT_LT((end.T_world_base.translation() - start.T_world_base.translation()).norm(), 0.01);
  EXPECT_FALSE(world.fell()) << world.fallReason();
  for (const FootTruth& foot : end.feet) {
    EXPECT_TRUE(foot.in_contact);
    EXPECT_LT(foot.normal_pull_N, foot.adhesion_capacity_N);
  }
}

INSTANTIATE_TEST_SUITE_P(SimWorld, StandingWithPayload,
                         testing::Values("flat_ground", "wall", "ceiling"));

}  // namespace
}  // namespace ferroclimb

// The simulated robot's read() and write(), and the physics step that runs its motor controllers
// and magnets, do not allocate after construction. The counting operator new of
// tests/common/counting_new.h replaces the global one for this test executable.

#include <gtest/gtest.h>

#include "common/counting_new.h"
#include "ferroclimb/sim/sim_world.h"

namespace ferroclimb {
namespace {

const std::string kSource = FERROCLIMB_SOURCE_DIR;

TEST(SimWorldAllocation, ReadWriteAndPhysicsStepsDoNotAllocate) {
  const RobotModel robot = RobotModel::load(kSource + "/config/magnecko.yaml");
  SimConfig config;
  config.imu_gyro_noise_rad_s = 0.01;  // the noise path too
  config.joint_torque_noise_Nm = 0.1;
  SimWorld world(loadScene(kSource + "/datasets/scenes/ceiling.yaml"), robot, config);
  RobotMeasurement measurement;
  world.hardware().read(&measurement);
  RobotCommand command;
  for (int i = 0; i < kNumJoints; ++i) {
    command.joints[i] = {measurement.joints[i].position_rad, 0.0, 0.0, 150.0, 3.0};
  }
  test::allocationCount() = 0;
  test::allocationCountingOn() = true;
  for (int i = 0; i < 1000; ++i) {
    // The left front magnet switched off and on again on the way: the EPM paths too.
    command.magnets[index(Leg::kLF)] =
        i == 100 ? MagnetCommand::kOff : (i == 400 ? MagnetCommand::kOn : MagnetCommand::kKeep);
    world.hardware().read(&measurement);
    world.hardware().write(command);
    world.step(0.0025);
  }
  test::allocationCountingOn() = false;
  EXPECT_EQ(test::allocationCount().load(), 0);
  EXPECT_FALSE(world.fell()) << world.fallReason();
}

}  // namespace
}  // namespace ferroclimb

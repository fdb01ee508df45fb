// read() and write() of the CAN backend do not allocate after construction, in normal running and
// while faults are being reported. The counting operator new of
// tests/common/counting_new.h replaces the global one for this test executable.

#include <gtest/gtest.h>

#include "common/counting_new.h"
#include "drivers/virtual_robot_bus.h"
#include "ferroclimb/drivers/can_hardware_interface.h"
#include "ferroclimb/drivers/joint_motor_protocol.h"

namespace ferroclimb {
namespace {

constexpr double kPeriod_s = 0.0025;

TEST(CanHardwareInterfaceAllocation, ReadAndWriteDoNotAllocateAfterConstruction) {
  CanHardwareConfig config;
  test::VirtualRobotBus robot(config);
  CanHardwareInterface hw(*robot.backend_port, robot.clock, config);
  hw.requestStates();
  RobotMeasurement m;
  robot.tick(kPeriod_s);
  hw.read(&m);
  RobotCommand command;
  for (int j = 0; j < kNumJoints; ++j) command.joints[j] = {m.joints[j].position_rad, 0, 0, 80, 1};

  long counted = 0;
  int faults = 0;
  for (int i = 0; i < 2000; ++i) {
    // Faults on the way: a lost frame, a silent motor, a refused release, a failed EPM switch.
    if (i == 300) {
      CanFaultInjection drop;
      drop.match_all = false;
      drop.filter = CanFilter{joint_protocol::kStateBaseId + 2, 0x7FF, false};
      drop.drop_first = 1;
      robot.bus.setFaults(drop);
    }
    if (i == 600) robot.motors[9]->setSilent(true);
    if (i == 900) robot.motors[9]->setSilent(false);
    if (i == 1200) robot.epms[1]->failNextSwitch();
    command.magnets.fill(MagnetCommand::kKeep);
    if (i == 100 || i == 1200) command.magnets[1] = MagnetCommand::kOn;
    if (i == 700) command.magnets[1] = MagnetCommand::kOff;

    test::allocationCountingOn() = true;
    const HardwareStatus written = hw.write(command);
    test::allocationCountingOn() = false;
    robot.tick(kPeriod_s);
    test::allocationCountingOn() = true;
    const HardwareStatus read = hw.read(&m);
    test::allocationCountingOn() = false;
    counted += test::allocationCount().exchange(0);
    faults += !written.ok() + !read.ok();
  }
  EXPECT_GT(faults, 10);  // the fault paths did run
  EXPECT_EQ(counted, 0);
}

}  // namespace
}  // namespace ferroclimb

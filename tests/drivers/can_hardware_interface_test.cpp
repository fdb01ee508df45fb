#include "ferroclimb/drivers/can_hardware_interface.h"

#include <gtest/gtest.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cmath>
#include <string>

#include "drivers/virtual_robot_bus.h"
#include "ferroclimb/core/errors.h"
#include "ferroclimb/drivers/dronecan_transfer.h"
#include "ferroclimb/drivers/hardpoint_codec.h"
#include "ferroclimb/drivers/joint_motor_protocol.h"
#include "ferroclimb/drivers/socket_can_transport.h"

namespace ferroclimb {
namespace {

constexpr double kPeriod_s = 0.0025;  // a 400 Hz control loop

bool contains(const char* text, const std::string& part) {
  return std::string(text).find(part) != std::string::npos;
}

RobotCommand holdCommand(const RobotMeasurement& m) {
  RobotCommand command;
  for (int j = 0; j < kNumJoints; ++j) {
    command.joints[j] = JointCommand{m.joints[j].position_rad, 0.0, 0.0, 80.0, 1.5};
  }
  return command;
}

class CanHardwareInterfaceTest : public ::testing::Test {
 protected:
  CanHardwareInterfaceTest() : hw_(*robot_.backend_port, robot_.clock, config_) {}

  /// One control period: write, the devices run, read.
  HardwareStatus cycle(const RobotCommand& command) {
    last_write_ = hw_.write(command);
    robot_.tick(kPeriod_s);
    return hw_.read(&measurement_);
  }
  /// Start-up: ask every motor for its state, wait for every device's first answer.
  void start() {
    ASSERT_TRUE(hw_.requestStates().ok());
    for (int i = 0; i < 10 && !hw_.allDevicesAnswered(); ++i) {
      robot_.tick(kPeriod_s);
      ASSERT_TRUE(hw_.read(&measurement_).ok()) << hw_.faultMessage();
    }
    ASSERT_TRUE(hw_.allDevicesAnswered());
    hold_ = holdCommand(measurement_);
  }
  /// Runs `seconds` of cycles with `command`; returns the first fault (or ok).
  HardwareStatus runFor(double seconds, const RobotCommand& command) {
    HardwareStatus first;
    const int n = static_cast<int>(std::lround(seconds / kPeriod_s));
    for (int i = 0; i < n; ++i) {
      const HardwareStatus status = cycle(command);
      if (first.ok() && !status.ok()) first = status;
    }
    return first;
  }

  CanHardwareConfig config_;
  test::VirtualRobotBus robot_{config_};
  CanHardwareInterface hw_;
  RobotMeasurement measurement_;
  RobotCommand hold_;
  HardwareStatus last_write_;
};

TEST_F(CanHardwareInterfaceTest, MeasurementsAreUnknownUntilDevicesAnswer) {
  RobotMeasurement m;
  EXPECT_TRUE(hw_.read(&m).ok());
  EXPECT_TRUE(std::isnan(m.joints[0].position_rad));
  EXPECT_EQ(m.magnets[0].state, MagnetState::kFault);
  EXPECT_TRUE(std::isinf(m.magnets[0].age_s));
  EXPECT_FALSE(hw_.allDevicesAnswered());
}

TEST_F(CanHardwareInterfaceTest, StateRequestsGiveJointPositionsBeforeAnyCommand) {
  start();
  for (int j = 0; j < kNumJoints; ++j) {
    EXPECT_NEAR(measurement_.joints[j].position_rad, 0.05 * (j - 6), 1e-4) << j;
    EXPECT_FALSE(robot_.motors[j]->enabled());
  }
  for (int leg = 0; leg < kNumLegs; ++leg) {
    EXPECT_EQ(measurement_.magnets[leg].state, MagnetState::kOff);
    EXPECT_LT(measurement_.magnets[leg].age_s, 0.01);
  }
  EXPECT_NEAR(measurement_.time_s, robot_.clock.now_s(), 1e-12);
}

TEST_F(CanHardwareInterfaceTest, CommandsReachTheMotorsAndStatesComeBack) {
  start();
  RobotCommand command = hold_;
  for (int j = 0; j < kNumJoints; ++j) {
    command.joints[j] = JointCommand{0.3 - 0.04 * j, 0.0, 0.5, 150.0, 2.0};
  }
  const HardwareStatus status = runFor(1.0, command);
  EXPECT_TRUE(status.ok()) << hw_.faultMessage();
  for (int j = 0; j < kNumJoints; ++j) {
    const JointCommand& got = robot_.motors[j]->lastCommand();
    EXPECT_NEAR(got.position_rad, command.joints[j].position_rad, 1e-4);
    EXPECT_NEAR(got.torque_ff_Nm, 0.5, 0.01);
    EXPECT_NEAR(got.kp_Nm_per_rad, 150.0, 0.25);
    EXPECT_NEAR(got.kd_Nm_s_per_rad, 2.0, 0.005);
    // The measurement is the motor's state of the previous period, within the state resolution.
    EXPECT_NEAR(measurement_.joints[j].position_rad, robot_.motors[j]->position_rad(), 1e-3);
    EXPECT_NEAR(measurement_.joints[j].position_rad, command.joints[j].position_rad + 0.5 / 150.0,
                2e-3);
    EXPECT_NEAR(measurement_.joints[j].torque_Nm, robot_.motors[j]->torque_Nm(), 0.05);
  }
  EXPECT_EQ(hw_.counters().state_frames_lost, 0u);
  EXPECT_EQ(hw_.counters().foreign_frames, 0u);
}

TEST_F(CanHardwareInterfaceTest, ADroppedStateFrameGivesLostFrameForThatJoint) {
  start();
  ASSERT_TRUE(runFor(0.1, hold_).ok()) << hw_.faultMessage();
  CanFaultInjection faults;
  faults.match_all = false;
  faults.filter = CanFilter{joint_protocol::kStateBaseId + 5, 0x7FF, false};  // joint 4's states
  faults.drop_first = 1;
  robot_.bus.setFaults(faults);
  const HardwareStatus status = runFor(0.05, hold_);
  EXPECT_EQ(status.fault, HardwareFault::kLostFrame);
  EXPECT_EQ(status.device, 4);
  EXPECT_EQ(status.device_kind, HardwareDeviceKind::kJoint);
  EXPECT_TRUE(contains(hw_.faultMessage(), "joint RF.hip_pitch (CAN node 5)"))
      << hw_.faultMessage();
  EXPECT_TRUE(contains(hw_.faultMessage(), "1 state frame(s) lost")) << hw_.faultMessage();
  EXPECT_EQ(hw_.counters().state_frames_lost, 1u);
  // One lost frame is an event: the next periods are clean again.
  EXPECT_TRUE(cycle(hold_).ok());
}

TEST_F(CanHardwareInterfaceTest, ADroppedCommandIsReportedByTheMotorAsLostFrame) {
  start();
  ASSERT_TRUE(runFor(0.1, hold_).ok());
  CanFaultInjection faults;
  faults.match_all = false;
  faults.filter = CanFilter{joint_protocol::kCommandBaseId + 3, 0x7FF, false};  // joint 2
  faults.drop_first = 1;
  robot_.bus.setFaults(faults);
  const HardwareStatus status = runFor(0.05, hold_);
  EXPECT_EQ(status.fault, HardwareFault::kLostFrame);
  EXPECT_EQ(status.device, 2);
  EXPECT_TRUE(contains(hw_.faultMessage(), "missed command frame")) << hw_.faultMessage();
  EXPECT_EQ(hw_.counters().command_gaps_reported, 1u);
}

TEST_F(CanHardwareInterfaceTest, ASilentMotorGivesBusTimeoutNamingItUntilItAnswersAgain) {
  start();
  ASSERT_TRUE(runFor(0.1, hold_).ok());
  robot_.motors[7]->setSilent(true);
  // Within the timeout nothing is reported yet.
  const int quiet = static_cast<int>(config_.joint_timeout_s / kPeriod_s) - 1;
  for (int i = 0; i < quiet; ++i) ASSERT_TRUE(cycle(hold_).ok()) << i << hw_.faultMessage();
  const HardwareStatus status = runFor(0.01, hold_);
  EXPECT_EQ(status.fault, HardwareFault::kBusTimeout);
  EXPECT_EQ(status.device, 7);
  EXPECT_EQ(status.device_kind, HardwareDeviceKind::kJoint);
  EXPECT_EQ(hw_.jointFault(7), HardwareFault::kBusTimeout);
  EXPECT_EQ(hw_.jointFault(6), HardwareFault::kNone);
  EXPECT_TRUE(contains(hw_.faultMessage(), "joint LH.hip_pitch (CAN node 8)"))
      << hw_.faultMessage();
  EXPECT_TRUE(contains(hw_.faultMessage(), "timeout 0.020 s")) << hw_.faultMessage();
  robot_.motors[7]->setSilent(false);
  // The state sequence jumped while it was silent: one lost-frame report, then clean.
  const HardwareStatus back = cycle(hold_);
  EXPECT_EQ(back.fault, HardwareFault::kLostFrame);
  EXPECT_TRUE(cycle(hold_).ok()) << hw_.faultMessage();
}

TEST_F(CanHardwareInterfaceTest, ASilentEpmGivesBusTimeoutAndAFaultState) {
  start();
  robot_.epms[2]->setSilent(true);
  const HardwareStatus status = runFor(1.5, hold_);
  EXPECT_EQ(status.fault, HardwareFault::kBusTimeout);
  EXPECT_EQ(status.device, 2);
  EXPECT_EQ(status.device_kind, HardwareDeviceKind::kMagnet);
  EXPECT_TRUE(contains(hw_.faultMessage(), "magnet LH (DroneCAN node 22, hardpoint 2)"))
      << hw_.faultMessage();
  EXPECT_EQ(measurement_.magnets[2].state, MagnetState::kFault);
  EXPECT_GT(measurement_.magnets[2].age_s, config_.magnet_timeout_s);
  EXPECT_EQ(measurement_.magnets[1].state, MagnetState::kOff);
  EXPECT_LE(measurement_.magnets[1].age_s, 0.5 + 1e-9);
}

TEST_F(CanHardwareInterfaceTest, MagnetOnAndOffGoThroughDroneCanWithTheEpmTiming) {
  auto sniffer = robot_.bus.connect("sniffer", {CanFilter{0, 0, true}});
  start();
  RobotCommand on = hold_;
  on.magnets[index(Leg::kRF)] = MagnetCommand::kOn;
  const double commanded_s = robot_.clock.now_s();
  ASSERT_TRUE(cycle(on).ok());
  ASSERT_TRUE(last_write_.ok());
  // The EPM starts its cycle when the command reaches it and says so at once.
  EXPECT_EQ(measurement_.magnets[index(Leg::kRF)].state, MagnetState::kSwitchingOn);
  EXPECT_NEAR(measurement_.time_s - commanded_s, kPeriod_s, 1e-9);

  // The command on the wire is a DroneCAN hardpoint Command from our node.
  bool seen_command = false;
  CanFrame frame;
  while (sniffer->receive(&frame, 0.0) == CanIo::kOk) {
    dronecan::MessageId id;
    ASSERT_TRUE(dronecan::decodeMessageId(frame.id, &id));
    if (id.data_type_id != hardpoint::kCommandDataTypeId) continue;
    EXPECT_EQ(id.source_node_id, config_.dronecan_node_id);
    EXPECT_EQ(id.priority, config_.magnet_command_priority);
    hardpoint::Command command;
    ASSERT_TRUE(hardpoint::deserialize(frame.data.data(), frame.dlc - 1u, &command));
    EXPECT_EQ(command.hardpoint_id, 1);
    EXPECT_EQ(command.command, hardpoint::kHold);
    EXPECT_TRUE(dronecan::decodeTail(frame.data[frame.dlc - 1]).start);
    seen_command = true;
  }
  EXPECT_TRUE(seen_command);

  double on_s = -1.0;
  for (int i = 0; i < 200 && on_s < 0.0; ++i) {
    ASSERT_TRUE(cycle(hold_).ok()) << hw_.faultMessage();
    const MagnetMeasurement& m = measurement_.magnets[index(Leg::kRF)];
    if (m.state == MagnetState::kOn) {
      on_s = measurement_.time_s;
      EXPECT_EQ(m.pulses, 2);
    } else {
      EXPECT_EQ(m.state, MagnetState::kSwitchingOn);
    }
  }
  ASSERT_GT(on_s, 0.0);
  // 0.18 s after the command reached the EPM (one period after write()), within one period.
  EXPECT_NEAR(on_s - (commanded_s + kPeriod_s), 0.18, kPeriod_s + 1e-9);
  EXPECT_EQ(measurement_.magnets[index(Leg::kLF)].state, MagnetState::kOff);

  RobotCommand off = hold_;
  off.magnets[index(Leg::kRF)] = MagnetCommand::kOff;
  const double released_s = robot_.clock.now_s();
  ASSERT_TRUE(cycle(off).ok());
  ASSERT_TRUE(last_write_.ok()) << hw_.faultMessage();
  double off_s = -1.0;
  for (int i = 0; i < 400 && off_s < 0.0; ++i) {
    ASSERT_TRUE(cycle(hold_).ok());
    if (measurement_.magnets[index(Leg::kRF)].state == MagnetState::kOff) {
      off_s = measurement_.time_s;
    } else {
      EXPECT_EQ(measurement_.magnets[index(Leg::kRF)].state, MagnetState::kSwitchingOff);
    }
  }
  EXPECT_NEAR(off_s - (released_s + kPeriod_s), 0.35, kPeriod_s + 1e-9);
  EXPECT_EQ(measurement_.magnets[index(Leg::kRF)].pulses, 0);
}

TEST_F(CanHardwareInterfaceTest, MagnetReleaseIsRefusedWhileTheBusIsFaulted) {
  start();
  RobotCommand on = hold_;
  on.magnets[0] = MagnetCommand::kOn;
  cycle(on);
  ASSERT_TRUE(runFor(0.3, hold_).ok());
  ASSERT_EQ(robot_.epms[0]->state(), MagnetState::kOn);
  const int commands_before = robot_.epms[0]->commandsReceived();

  robot_.motors[3]->setSilent(true);
  ASSERT_EQ(runFor(0.05, hold_).fault, HardwareFault::kBusTimeout);
  EXPECT_TRUE(hw_.busUnverified());
  RobotCommand off = hold_;
  off.magnets[0] = MagnetCommand::kOff;
  last_write_ = hw_.write(off);
  EXPECT_EQ(last_write_.fault, HardwareFault::kCommandRefused);
  EXPECT_EQ(last_write_.device, 0);
  EXPECT_EQ(last_write_.device_kind, HardwareDeviceKind::kMagnet);
  EXPECT_TRUE(contains(hw_.faultMessage(), "release refused")) << hw_.faultMessage();
  EXPECT_TRUE(contains(hw_.faultMessage(), "bus_timeout at joint RF.hip_yaw"))
      << hw_.faultMessage();
  robot_.tick(kPeriod_s);
  hw_.read(&measurement_);
  runFor(0.5, hold_);
  EXPECT_EQ(robot_.epms[0]->commandsReceived(), commands_before);  // nothing was sent
  EXPECT_EQ(robot_.epms[0]->state(), MagnetState::kOn);
  EXPECT_EQ(measurement_.magnets[0].state, MagnetState::kOn);

  // Switching on stays allowed during a fault (it only adds holding force).
  RobotCommand on_again = hold_;
  on_again.magnets[1] = MagnetCommand::kOn;
  cycle(on_again);
  EXPECT_NE(last_write_.fault, HardwareFault::kCommandRefused);
  runFor(0.3, hold_);
  EXPECT_EQ(robot_.epms[1]->state(), MagnetState::kOn);

  // Once the motor answers again and the recovery time has passed, the release goes through.
  robot_.motors[3]->setSilent(false);
  runFor(config_.fault_recovery_s + 2 * kPeriod_s, hold_);
  EXPECT_FALSE(hw_.busUnverified());
  cycle(off);
  EXPECT_TRUE(last_write_.ok()) << hw_.faultMessage();
  runFor(0.4, hold_);
  EXPECT_EQ(robot_.epms[0]->state(), MagnetState::kOff);
}

TEST_F(CanHardwareInterfaceTest, MagnetReleaseIsRefusedUntilEveryDeviceHasAnswered) {
  RobotCommand off;
  off.magnets[3] = MagnetCommand::kOff;
  const HardwareStatus status = hw_.write(off);
  EXPECT_EQ(status.fault, HardwareFault::kCommandRefused);
  EXPECT_EQ(status.device, 3);
  EXPECT_TRUE(contains(hw_.faultMessage(), "not every device has answered")) << hw_.faultMessage();
}

TEST_F(CanHardwareInterfaceTest, AFailedEpmSwitchGivesMagnetFault) {
  start();
  robot_.epms[3]->failNextSwitch();
  RobotCommand on = hold_;
  on.magnets[3] = MagnetCommand::kOn;
  cycle(on);
  const HardwareStatus status = runFor(0.3, hold_);
  EXPECT_EQ(status.fault, HardwareFault::kMagnetFault);
  EXPECT_EQ(status.device, 3);
  EXPECT_EQ(status.device_kind, HardwareDeviceKind::kMagnet);
  EXPECT_EQ(measurement_.magnets[3].state, MagnetState::kFault);
  EXPECT_TRUE(contains(hw_.faultMessage(), "magnet RH")) << hw_.faultMessage();
  // A magnet fault is a device problem, not a bus problem: releasing another foot is allowed.
  EXPECT_FALSE(hw_.busUnverified());
}

TEST_F(CanHardwareInterfaceTest, AMotorErrorBitGivesDeviceError) {
  start();
  ASSERT_TRUE(runFor(0.05, hold_).ok());
  robot_.motors[10]->setErrorBits(joint_protocol::kOverTemperature);
  const HardwareStatus status = runFor(0.01, hold_);
  EXPECT_EQ(status.fault, HardwareFault::kDeviceError);
  EXPECT_EQ(status.device, 10);
  EXPECT_TRUE(contains(hw_.faultMessage(), "over-temperature")) << hw_.faultMessage();
  EXPECT_TRUE(contains(hw_.faultMessage(), "joint RH.hip_pitch")) << hw_.faultMessage();
}

TEST_F(CanHardwareInterfaceTest, ANonFiniteSetPointIsRefusedAndTheMotorHolds) {
  start();
  ASSERT_TRUE(runFor(0.1, hold_).ok());
  RobotCommand bad = hold_;
  bad.joints[5].position_rad = std::nan("");
  const HardwareStatus status = hw_.write(bad);
  EXPECT_EQ(status.fault, HardwareFault::kCommandRefused);
  EXPECT_EQ(status.device, 5);
  EXPECT_EQ(status.device_kind, HardwareDeviceKind::kJoint);
  EXPECT_TRUE(contains(hw_.faultMessage(), "non-finite")) << hw_.faultMessage();
  for (int i = 0; i < 40; ++i) {
    hw_.write(bad);
    robot_.tick(kPeriod_s);
    hw_.read(&measurement_);
  }
  EXPECT_TRUE(robot_.motors[5]->inWatchdogHold());
  EXPECT_FALSE(robot_.motors[4]->inWatchdogHold());
}

TEST_F(CanHardwareInterfaceTest, RandomFrameLossIsAlwaysReported) {
  start();
  ASSERT_TRUE(runFor(0.1, hold_).ok());
  CanFaultInjection faults;
  faults.match_all = false;
  faults.filter = CanFilter{joint_protocol::kStateBaseId, 0x700, false};  // every state frame
  faults.drop_fraction = 0.01;
  faults.seed = 99;
  robot_.bus.setFaults(faults);
  int lost_reports = 0;
  for (int i = 0; i < 2000; ++i) {
    const HardwareStatus status = cycle(hold_);
    if (status.fault == HardwareFault::kLostFrame) ++lost_reports;
  }
  const auto dropped = robot_.bus.statistics().dropped;
  EXPECT_GT(dropped, 100u);
  // Every dropped state frame was counted (the last few may still be pending their next frame).
  EXPECT_GE(hw_.counters().state_frames_lost + kNumJoints, dropped);
  EXPECT_LE(hw_.counters().state_frames_lost, dropped);
  EXPECT_GT(lost_reports, 0);
}

TEST(CanHardwareInterface, ATransportThatGoesDownGivesNotConnected) {
  int fds[2];
  ASSERT_EQ(socketpair(AF_UNIX, SOCK_SEQPACKET, 0, fds), 0);
  SocketCanTransport transport = SocketCanTransport::fromOpenFd(fds[0], "pair");
  ManualClock clock;
  CanHardwareInterface hw(transport, clock, CanHardwareConfig{});
  ::close(fds[1]);
  RobotMeasurement m;
  const HardwareStatus read = hw.read(&m);
  EXPECT_EQ(read.fault, HardwareFault::kNotConnected);
  EXPECT_EQ(read.device_kind, HardwareDeviceKind::kBus);
  EXPECT_TRUE(contains(hw.faultMessage(), "CAN transport \"pair\"")) << hw.faultMessage();
  const HardwareStatus write = hw.write(RobotCommand{});
  EXPECT_EQ(write.fault, HardwareFault::kNotConnected);
  RobotCommand off;
  off.magnets[0] = MagnetCommand::kOff;
  hw.write(off);
  EXPECT_TRUE(hw.busUnverified());
}

TEST(CanHardwareInterface, InconsistentConfigurationsAreInputErrorsNamingTheField) {
  ManualClock clock;
  InProcessCanBus bus(clock);
  auto port = bus.connect("nuc");
  auto expectError = [&](const CanHardwareConfig& config, const std::string& field) {
    try {
      CanHardwareInterface hw(*port, clock, config);
      ADD_FAILURE() << "accepted a configuration with a bad " << field;
    } catch (const InputError& e) {
      EXPECT_TRUE(contains(e.what(), field)) << e.what();
    }
  };
  CanHardwareConfig config;
  config.joint_node_ids[4] = config.joint_node_ids[3];
  expectError(config, "joint_node_ids[4]");
  config = CanHardwareConfig{};
  config.joint_node_ids[0] = 0;
  expectError(config, "joint_node_ids[0]");
  config = CanHardwareConfig{};
  config.epm_node_ids[1] = config.dronecan_node_id;
  expectError(config, "epm_node_ids[1]");
  config = CanHardwareConfig{};
  config.hardpoint_ids[2] = config.hardpoint_ids[0];
  expectError(config, "hardpoint_ids[2]");
  config = CanHardwareConfig{};
  config.joint_timeout_s = 0.0;
  expectError(config, "joint_timeout_s");
  config = CanHardwareConfig{};
  config.magnet_command_priority = 40;
  expectError(config, "magnet_command_priority");
}

}  // namespace
}  // namespace ferroclimb

// VirtualJointMotor and VirtualEpm answer their protocols over a bus like the real devices.

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <vector>

#include "ferroclimb/core/errors.h"
#include "ferroclimb/drivers/dronecan_transfer.h"
#include "ferroclimb/drivers/hardpoint_codec.h"
#include "ferroclimb/drivers/in_process_can_bus.h"
#include "ferroclimb/drivers/joint_motor_protocol.h"
#include "ferroclimb/drivers/virtual_epm.h"
#include "ferroclimb/drivers/virtual_joint_motor.h"

namespace ferroclimb {
namespace {

constexpr double kTick_s = 0.001;

class VirtualJointMotorTest : public ::testing::Test {
 protected:
  VirtualJointMotorTest() : bus_(clock_), host_(bus_.connect("host")), port_(bus_.connect("m")) {
    VirtualJointMotorParams params;
    params.node_id = 4;
    params.initial_position_rad = 0.1;
    motor_ = std::make_unique<VirtualJointMotor>(*port_, clock_, params);
  }

  void command(const JointCommand& c) {
    joint_protocol::CommandFrame out;
    out.node_id = 4;
    out.sequence = sequence_;
    sequence_ = static_cast<std::uint8_t>((sequence_ + 1) % 16);
    out.command = c;
    CanFrame frame;
    ASSERT_TRUE(joint_protocol::encodeCommand(out, &frame).ok());
    host_->send(frame);
  }
  void step() {
    clock_.advance(kTick_s);
    motor_->tick();
  }
  // Every state frame the host has received since the last call.
  std::vector<joint_protocol::StateFrame> states() {
    std::vector<joint_protocol::StateFrame> out;
    CanFrame frame;
    while (host_->receive(&frame, 0.0) == CanIo::kOk) {
      joint_protocol::StateFrame state;
      if (joint_protocol::decodeState(frame, &state).ok()) out.push_back(state);
    }
    return out;
  }

  ManualClock clock_;
  InProcessCanBus bus_;
  std::unique_ptr<CanTransport> host_;
  std::unique_ptr<CanTransport> port_;
  std::unique_ptr<VirtualJointMotor> motor_;
  std::uint8_t sequence_ = 0;
};

TEST_F(VirtualJointMotorTest, AnswersEveryCommandAndTracksTheTarget) {
  const JointCommand target{0.8, 0.0, 0.0, 100.0, 2.0};
  int answered = 0;
  for (int i = 0; i < 1000; ++i) {
    command(target);
    step();
    const auto got = states();
    ASSERT_EQ(got.size(), 1u) << "tick " << i;
    EXPECT_EQ(got[0].node_id, 4);
    EXPECT_EQ(got[0].sequence, i % 16);
    EXPECT_TRUE(got[0].status & joint_protocol::kEnabled);
    ++answered;
  }
  EXPECT_EQ(answered, motor_->commandsReceived());
  EXPECT_NEAR(motor_->position_rad(), 0.8, 1e-3);
  EXPECT_NEAR(motor_->velocity_rad_s(), 0.0, 1e-2);
}

TEST_F(VirtualJointMotorTest, AnswersAStateRequestWithoutMoving) {
  CanFrame request;
  ASSERT_TRUE(joint_protocol::encodeRequest(4, &request));
  host_->send(request);
  step();
  const auto got = states();
  ASSERT_EQ(got.size(), 1u);
  EXPECT_NEAR(got[0].measurement.position_rad, 0.1, 1e-4);
  EXPECT_FALSE(got[0].status & joint_protocol::kEnabled);
  EXPECT_FALSE(motor_->enabled());
}

TEST_F(VirtualJointMotorTest, ExertsNoTorqueBeforeTheFirstCommand) {
  motor_->setLoadTorque(2.0);
  for (int i = 0; i < 200; ++i) step();
  EXPECT_GT(motor_->position_rad(), 0.2);  // the load moved the free joint
  EXPECT_EQ(motor_->torque_Nm(), 0.0);
}

TEST_F(VirtualJointMotorTest, HoldsTheLastTargetWithItsGainsWhenCommandsStop) {
  const JointCommand target{0.5, 0.0, 1.0, 200.0, 3.0};
  for (int i = 0; i < 500; ++i) {
    command(target);
    step();
  }
  states();
  // Commands stop; the motor keeps its last command for the watchdog timeout, then holds.
  motor_->setLoadTorque(-5.0);
  for (int i = 0; i < 40; ++i) step();
  EXPECT_FALSE(motor_->inWatchdogHold());
  for (int i = 0; i < 1000; ++i) step();
  EXPECT_TRUE(motor_->inWatchdogHold());
  // PD hold against the load: the offset is (load + feed-forward) / kp.
  EXPECT_NEAR(motor_->position_rad(), 0.5 + (-5.0 + 1.0) / 200.0, 2e-3);
  CanFrame request;
  joint_protocol::encodeRequest(4, &request);
  host_->send(request);
  step();
  const auto got = states();
  ASSERT_EQ(got.size(), 1u);
  EXPECT_TRUE(got[0].status & joint_protocol::kWatchdogHold);
  // A new command ends the hold.
  command(target);
  step();
  EXPECT_FALSE(motor_->inWatchdogHold());
}

TEST_F(VirtualJointMotorTest, ReportsAGapInTheCommandSequenceOnce) {
  command(JointCommand{});
  step();
  sequence_ = static_cast<std::uint8_t>(sequence_ + 2);  // two commands lost
  command(JointCommand{});
  step();
  command(JointCommand{});
  step();
  const auto got = states();
  ASSERT_EQ(got.size(), 3u);
  EXPECT_FALSE(got[0].status & joint_protocol::kCommandGap);
  EXPECT_TRUE(got[1].status & joint_protocol::kCommandGap);
  EXPECT_FALSE(got[2].status & joint_protocol::kCommandGap);
  EXPECT_EQ(motor_->commandGapsSeen(), 1);
}

TEST_F(VirtualJointMotorTest, LimitsTorqueToThePeakAndSpeedToTheMaximum) {
  const JointCommand far{3.0, 0.0, 0.0, 500.0, 0.0};
  bool limited = false;
  for (int i = 0; i < 300; ++i) {
    command(far);
    step();
    for (const auto& s : states()) {
      limited = limited || (s.status & joint_protocol::kTorqueLimited);
      EXPECT_LE(std::abs(s.measurement.torque_Nm), 40.0 + 0.01);
      EXPECT_LE(std::abs(s.measurement.velocity_rad_s), 10.47 + 0.01);
    }
  }
  EXPECT_TRUE(limited);
}

TEST_F(VirtualJointMotorTest, IgnoresOtherNodesAndCountsMalformedFrames) {
  joint_protocol::CommandFrame other;
  other.node_id = 5;
  other.command.kp_Nm_per_rad = 10.0;
  CanFrame frame;
  joint_protocol::encodeCommand(other, &frame);
  host_->send(frame);
  CanFrame bad;
  bad.id = joint_protocol::kCommandBaseId + 4;
  bad.dlc = 3;
  host_->send(bad);
  step();
  EXPECT_TRUE(states().empty());
  EXPECT_EQ(motor_->commandsReceived(), 0);
  EXPECT_EQ(motor_->malformedFramesReceived(), 1);
}

TEST(VirtualJointMotor, RejectsBadParameters) {
  ManualClock clock;
  InProcessCanBus bus(clock);
  auto port = bus.connect("m");
  VirtualJointMotorParams params;
  params.node_id = 0;
  EXPECT_THROW(VirtualJointMotor(*port, clock, params), InputError);
  params = VirtualJointMotorParams{};
  params.inertia_kg_m2 = 0.0;
  EXPECT_THROW(VirtualJointMotor(*port, clock, params), InputError);
  params = VirtualJointMotorParams{};
  params.watchdog_timeout_s = -1.0;
  EXPECT_THROW(VirtualJointMotor(*port, clock, params), InputError);
}

class VirtualEpmTest : public ::testing::Test {
 protected:
  struct Seen {
    double time_s;
    MagnetState state;
    int pulses;
    std::uint8_t transfer_id;
  };

  VirtualEpmTest() : bus_(clock_), host_(bus_.connect("host")), port_(bus_.connect("epm")) {
    VirtualEpmParams params;
    params.node_id = 21;
    params.hardpoint_id = 1;
    epm_ = std::make_unique<VirtualEpm>(*port_, clock_, params);
  }

  void send(std::uint8_t hardpoint_id, std::uint16_t value) {
    CanFrame frame;
    ASSERT_TRUE(hardpoint::encodeCommandFrame(dronecan::MessageId{8, 1070, 10}, transfer_id_++ % 32,
                                              hardpoint::Command{hardpoint_id, value}, &frame));
    host_->send(frame);
  }
  // Ticks for `duration_s`, collecting the statuses the host receives.
  void run(double duration_s) {
    const int ticks = static_cast<int>(std::lround(duration_s / kTick_s));
    for (int i = 0; i < ticks; ++i) {
      clock_.advance(kTick_s);
      epm_->tick();
      CanFrame frame;
      while (host_->receive(&frame, 0.0) == CanIo::kOk) {
        ASSERT_EQ(reassembler_.accept(frame), dronecan::TransferReassembler::Result::kComplete);
        hardpoint::Status status;
        ASSERT_TRUE(hardpoint::deserialize(reassembler_.payload(), reassembler_.size(), &status));
        EXPECT_EQ(status.hardpoint_id, 1);
        EXPECT_TRUE(std::isnan(status.payload_weight_N));
        Seen seen{clock_.now_s(), MagnetState::kFault, 0, reassembler_.transferId()};
        ASSERT_TRUE(hardpoint::magnetFromStatusWord(status.status, &seen.state, &seen.pulses));
        seen_.push_back(seen);
      }
    }
  }
  const Seen* firstSeen(MagnetState state, double after_s = 0.0) const {
    for (const Seen& s : seen_) {
      if (s.state == state && s.time_s >= after_s) return &s;
    }
    return nullptr;
  }

  ManualClock clock_;
  InProcessCanBus bus_;
  std::unique_ptr<CanTransport> host_;
  std::unique_ptr<CanTransport> port_;
  std::unique_ptr<VirtualEpm> epm_;
  dronecan::TransferReassembler reassembler_{1071, hardpoint::kStatusSignature, 21};
  std::uint8_t transfer_id_ = 0;
  std::vector<Seen> seen_;
};

TEST_F(VirtualEpmTest, SendsAStatusEveryHalfSecondWithConsecutiveTransferIds) {
  run(2.6);
  ASSERT_GE(seen_.size(), 5u);
  for (std::size_t i = 1; i < seen_.size(); ++i) {
    EXPECT_NEAR(seen_[i].time_s - seen_[i - 1].time_s, 0.5, kTick_s + 1e-9);
    EXPECT_EQ(seen_[i].transfer_id, (seen_[i - 1].transfer_id + 1) % 32);
    EXPECT_EQ(seen_[i].state, MagnetState::kOff);
  }
}

TEST_F(VirtualEpmTest, SwitchesOnInItsSwitchingTimeWithTwoPulses) {
  run(0.1);
  const double commanded_s = clock_.now_s();
  send(1, hardpoint::kHold);
  run(0.5);
  const Seen* switching = firstSeen(MagnetState::kSwitchingOn, commanded_s);
  const Seen* on = firstSeen(MagnetState::kOn, commanded_s);
  ASSERT_NE(switching, nullptr);
  ASSERT_NE(on, nullptr);
  EXPECT_NEAR(switching->time_s - commanded_s, 0.0, kTick_s + 1e-9);
  EXPECT_NEAR(on->time_s - switching->time_s, 0.18, kTick_s + 1e-9);
  EXPECT_EQ(on->pulses, 2);
  EXPECT_EQ(epm_->state(), MagnetState::kOn);
}

TEST_F(VirtualEpmTest, SwitchesOffInItsSwitchingTimeAndForgetsThePulses) {
  send(1, hardpoint::kHold);
  run(0.3);
  const double commanded_s = clock_.now_s();
  send(1, hardpoint::kRelease);
  run(0.5);
  const Seen* switching = firstSeen(MagnetState::kSwitchingOff, commanded_s);
  const Seen* off = firstSeen(MagnetState::kOff, commanded_s);
  ASSERT_NE(switching, nullptr);
  ASSERT_NE(off, nullptr);
  EXPECT_NEAR(off->time_s - switching->time_s, 0.35, kTick_s + 1e-9);
  EXPECT_EQ(off->pulses, 0);
}

TEST_F(VirtualEpmTest, AnotherHoldCommandAddsPulses) {
  send(1, hardpoint::kHold);
  run(0.3);
  send(1, 5);  // any non-zero command holds
  run(0.3);
  EXPECT_EQ(epm_->state(), MagnetState::kOn);
  EXPECT_EQ(epm_->pulses(), 4);
}

TEST_F(VirtualEpmTest, NeverSwitchesItselfOffAndIgnoresOtherHardpoints) {
  send(1, hardpoint::kHold);
  run(0.3);
  send(2, hardpoint::kRelease);
  send(0, hardpoint::kRelease);
  run(10.0);
  EXPECT_EQ(epm_->state(), MagnetState::kOn);
  EXPECT_EQ(epm_->commandsReceived(), 1);
  EXPECT_EQ(seen_.back().state, MagnetState::kOn);
}

TEST_F(VirtualEpmTest, AFailedSwitchIsReportedAsAFault) {
  epm_->failNextSwitch();
  send(1, hardpoint::kHold);
  run(0.3);
  EXPECT_EQ(epm_->state(), MagnetState::kFault);
  ASSERT_FALSE(seen_.empty());
  EXPECT_EQ(seen_.back().state, MagnetState::kFault);
  send(1, hardpoint::kHold);  // a retry works
  run(0.3);
  EXPECT_EQ(epm_->state(), MagnetState::kOn);
}

TEST(VirtualEpm, RejectsBadParameters) {
  ManualClock clock;
  InProcessCanBus bus(clock);
  auto port = bus.connect("epm");
  VirtualEpmParams params;
  params.node_id = 200;
  EXPECT_THROW(VirtualEpm(*port, clock, params), InputError);
  params = VirtualEpmParams{};
  params.initial_state = MagnetState::kSwitchingOn;
  EXPECT_THROW(VirtualEpm(*port, clock, params), InputError);
  params = VirtualEpmParams{};
  params.magnet.switch_on_s = 0.0;
  EXPECT_THROW(VirtualEpm(*port, clock, params), InputError);
}

}  // namespace
}  // namespace ferroclimb

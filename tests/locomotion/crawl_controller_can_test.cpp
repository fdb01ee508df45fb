// The crawl controller on the CAN backend: the same CrawlController that drives the simulation
// drives virtual joint motors and EPM drivers over an in-process CAN bus through
// CanHardwareInterface. Its set-points reach the motors; a lost frame puts it in the safe hold
// (joints held where they are, no magnet command sent), and the EPMs that hold stay on; a hold
// while a standing foot's magnet is being released switches it back on.

#include <gtest/gtest.h>

#include "crawl_test_support.h"
#include "drivers/virtual_robot_bus.h"
#include "ferroclimb/drivers/joint_motor_protocol.h"
#include "ferroclimb/locomotion/crawl_controller.h"

namespace ferroclimb {
namespace {

constexpr double kTick_s = 0.002;

class CrawlControllerOnCan : public ::testing::Test {
 protected:
  CrawlControllerOnCan()
      : plan_(testing::crawlOnScene(testing::storedScene("flat_ground"))),
        hw_(*bus_.backend_port, bus_.clock, can_config_) {
    config_.source = JointTargetSource::kIk;
    config_.tick_period_s = kTick_s;
    // Virtual motors without a body: the ankles move with the joints as they travel from where
    // the motors started to the stance, which the slip monitor would read as sliding feet.
    config_.slip_threshold_m = 1e3;
    controller_ = std::make_unique<CrawlController>(testing::referenceRobot(), plan_, config_,
                                                    Eigen::Vector3d(0, 0, -9.81));
    base_.T_world_base = plan_.stances.front().T_world_base;
  }

  /// Start-up like on the robot: learn the joints, switch the magnets on, start the controller.
  void start() {
    ASSERT_TRUE(hw_.requestStates().ok());
    for (int i = 0; i < 20 && !hw_.allDevicesAnswered(); ++i) {
      bus_.tick(kTick_s);
      hw_.read(&measurement_);
    }
    ASSERT_TRUE(hw_.allDevicesAnswered());
    RobotCommand on;
    for (int j = 0; j < kNumJoints; ++j) {
      on.joints[j].position_rad = measurement_.joints[j].position_rad;
      on.joints[j].kp_Nm_per_rad = 150.0;
      on.joints[j].kd_Nm_s_per_rad = 3.0;
    }
    on.magnets.fill(MagnetCommand::kOn);
    ASSERT_TRUE(hw_.write(on).ok()) << hw_.faultMessage();
    on.magnets.fill(MagnetCommand::kKeep);
    for (int i = 0; i < 500; ++i) {  // 1 s: two pulses and a status
      bus_.tick(kTick_s);
      hw_.read(&measurement_);
      hw_.write(on);
    }
    controller_->start(measurement_);
  }

  /// Drops the next state frame of motor 7 on the bus and ticks until read() reports it.
  void dropOneStateFrameAndSeeTheFault() {
    CanFaultInjection faults;
    faults.match_all = false;
    faults.filter = CanFilter{joint_protocol::kStateBaseId + 7, 0x7FF, false};
    faults.drop_first = 1;
    bus_.bus.setFaults(faults);
    bool faulted = false;
    for (int i = 0; i < 20 && !faulted; ++i) faulted = !tick().ok();
    ASSERT_TRUE(faulted) << "the dropped frame was not reported";
  }

  /// One controller tick on the bus; returns what read() said.
  HardwareStatus tick() {
    const HardwareStatus status = hw_.read(&measurement_);
    RobotCommand command;
    controller_->update(measurement_, status, &command, &base_);
    last_command_ = command;
    hw_.write(command);
    bus_.tick(kTick_s);
    return status;
  }

  FootholdPlan plan_;
  CanHardwareConfig can_config_;
  test::VirtualRobotBus bus_{can_config_};
  CanHardwareInterface hw_;
  CrawlControllerConfig config_;
  std::unique_ptr<CrawlController> controller_;
  BaseEstimate base_;
  RobotMeasurement measurement_;
  RobotCommand last_command_;
};

TEST_F(CrawlControllerOnCan, SetPointsReachTheMotorsOverTheBus) {
  start();
  for (int i = 0; i < 250; ++i) ASSERT_TRUE(tick().ok()) << hw_.faultMessage();
  // The motors moved from where they started (0.05 rad apart, far from any stance) to the
  // controller's set-points, which began at the plan's start stance.
  const PlanStance& s0 = plan_.stances.front();
  for (Leg leg : kAllLegs) {
    for (int j = 0; j < kJointsPerLeg; ++j) {
      const int k = jointIndex(leg, j);
      EXPECT_NEAR(measurement_.joints[k].position_rad, last_command_.joints[k].position_rad, 0.05)
          << toString(leg) << " joint " << j;
      EXPECT_NEAR(last_command_.joints[k].position_rad, s0.q[index(leg)][j], 0.5);
    }
  }
  EXPECT_EQ(controller_->telemetry().mode, ControllerMode::kWalking);
  // The first leg to step has been released (0.35 s ahead of its lift-off); on the ground the
  // second one's release starts during the first swing (the ground's four-feet time is shorter
  // than the switch-off); the others hold.
  const Leg first = plan_.steps.front().leg;
  const Leg second = plan_.steps[1].leg;
  for (Leg leg : kAllLegs) {
    const MagnetState state = measurement_.magnets[index(leg)].state;
    if (leg == first || leg == second) {
      EXPECT_NE(state, MagnetState::kOn) << toString(leg);
    } else {
      EXPECT_EQ(state, MagnetState::kOn) << toString(leg);
    }
  }
}

TEST_F(CrawlControllerOnCan, ALostFramePutsTheRobotInTheSafeHold) {
  start();
  for (int i = 0; i < 100; ++i) ASSERT_TRUE(tick().ok()) << hw_.faultMessage();
  dropOneStateFrameAndSeeTheFault();
  if (HasFatalFailure()) return;
  const ControllerTelemetry& t = controller_->telemetry();
  EXPECT_EQ(t.mode, ControllerMode::kHolding);
  EXPECT_EQ(t.hold_reason, HoldReason::kHardwareFault);
  EXPECT_EQ(t.hardware_fault, HardwareFault::kLostFrame);
  // Holding: the set-points stay where the joints were, no magnet is switched, for seconds.
  const RobotCommand held = last_command_;
  for (int i = 0; i < 1500; ++i) {
    tick();
    for (int j = 0; j < kNumJoints; ++j) {
      EXPECT_DOUBLE_EQ(last_command_.joints[j].position_rad, held.joints[j].position_rad);
      EXPECT_DOUBLE_EQ(last_command_.joints[j].velocity_rad_s, 0.0);
    }
    for (MagnetCommand c : last_command_.magnets) EXPECT_EQ(c, MagnetCommand::kKeep);
  }
  for (Leg leg : kAllLegs) {
    if (leg != plan_.steps.front().leg) {
      EXPECT_EQ(measurement_.magnets[index(leg)].state, MagnetState::kOn) << toString(leg);
    }
  }
}

TEST_F(CrawlControllerOnCan, AHoldSwitchesAMagnetBeingReleasedBackOn) {
  // The first leg's magnet is released 0.35 s ahead of its lift-off; a fault while it switches
  // off (the foot still stands) must not leave it off: the hold switches it on again. Both ways
  // into the hold: a lost frame (a fault the controller sees) and the operator's stop.
  for (const bool operator_stop : {false, true}) {
    SCOPED_TRACE(operator_stop ? "operator stop" : "lost frame");
    controller_ = std::make_unique<CrawlController>(testing::referenceRobot(), plan_, config_,
                                                    Eigen::Vector3d(0, 0, -9.81));
    bus_.bus.setFaults(CanFaultInjection{});
    start();
    const Leg first = plan_.steps.front().leg;
    bool releasing = false;
    for (int i = 0; i < 2000 && !releasing; ++i) {
      ASSERT_TRUE(tick().ok()) << hw_.faultMessage();
      releasing = last_command_.magnets[index(first)] == MagnetCommand::kOff;
    }
    ASSERT_TRUE(releasing) << "the first leg's magnet was never released";
    for (int i = 0; i < 10; ++i) tick();
    ASSERT_TRUE(controller_->telemetry().stance[index(first)]) << "lifted already";
    if (operator_stop) {
      controller_->hold(HoldReason::kHardwareFault);
      tick();
    } else {
      dropOneStateFrameAndSeeTheFault();
      if (HasFatalFailure()) return;
    }
    EXPECT_EQ(controller_->telemetry().mode, ControllerMode::kHolding);
    EXPECT_EQ(last_command_.magnets[index(first)], MagnetCommand::kOn);
    for (Leg leg : kAllLegs) {
      if (leg != first) EXPECT_EQ(last_command_.magnets[index(leg)], MagnetCommand::kKeep);
    }
    for (int i = 0; i < 750; ++i) tick();  // 1.5 s: its pulses and a status report
    for (Leg leg : kAllLegs) {
      EXPECT_EQ(measurement_.magnets[index(leg)].state, MagnetState::kOn) << toString(leg);
    }
  }
}

}  // namespace
}  // namespace ferroclimb

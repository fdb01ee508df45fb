// The backend on the machine's clock with the devices running in their own thread, as on the
// robot: the bus and the backend are safe to use from two threads and nothing is lost.

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <memory>
#include <thread>
#include <vector>

#include "ferroclimb/drivers/can_hardware_interface.h"
#include "ferroclimb/drivers/in_process_can_bus.h"
#include "ferroclimb/drivers/virtual_epm.h"
#include "ferroclimb/drivers/virtual_joint_motor.h"

namespace ferroclimb {
namespace {

TEST(CanHardwareInterfaceThreads, DevicesInTheirOwnThreadTrackCommandsWithoutLoss) {
  SteadyClock clock;
  InProcessCanBus bus(clock);
  CanHardwareConfig config;
  // The machine is shared: generous timeouts so that scheduling delays are not reported as faults.
  config.joint_timeout_s = 0.25;
  config.magnet_timeout_s = 2.0;
  auto backend_port = bus.connect("nuc");
  std::vector<std::unique_ptr<CanTransport>> ports;
  std::vector<std::unique_ptr<VirtualJointMotor>> motors;
  std::vector<std::unique_ptr<VirtualEpm>> epms;
  for (int j = 0; j < kNumJoints; ++j) {
    ports.push_back(bus.connect("joint"));
    VirtualJointMotorParams params;
    params.node_id = config.joint_node_ids[j];
    params.watchdog_timeout_s = 0.5;
    motors.push_back(std::make_unique<VirtualJointMotor>(*ports.back(), clock, params));
  }
  for (int leg = 0; leg < kNumLegs; ++leg) {
    ports.push_back(bus.connect("epm"));
    VirtualEpmParams params;
    params.node_id = config.epm_node_ids[leg];
    params.hardpoint_id = config.hardpoint_ids[leg];
    epms.push_back(std::make_unique<VirtualEpm>(*ports.back(), clock, params));
  }
  std::atomic<bool> running{true};
  std::thread devices([&] {
    while (running) {
      for (auto& motor : motors) motor->tick();
      for (auto& epm : epms) epm->tick();
      std::this_thread::sleep_for(std::chrono::microseconds(500));
    }
  });

  CanHardwareInterface hw(*backend_port, clock, config);
  RobotMeasurement m;
  hw.requestStates();
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (!hw.allDevicesAnswered() && std::chrono::steady_clock::now() < deadline) {
    hw.read(&m);
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  ASSERT_TRUE(hw.allDevicesAnswered());

  RobotCommand command;
  for (int j = 0; j < kNumJoints; ++j) command.joints[j] = {0.02 * j, 0.0, 0.0, 120.0, 2.0};
  command.magnets[0] = MagnetCommand::kOn;
  int faults = 0;
  for (int i = 0; i < 160; ++i) {  // 0.4 s at 400 Hz
    faults += !hw.write(command).ok();
    command.magnets[0] = MagnetCommand::kKeep;
    std::this_thread::sleep_for(std::chrono::microseconds(2500));
    faults += !hw.read(&m).ok();
  }
  running = false;
  devices.join();
  EXPECT_EQ(faults, 0) << hw.faultMessage();
  EXPECT_EQ(hw.counters().state_frames_lost, 0u);
  for (int j = 0; j < kNumJoints; ++j) EXPECT_NEAR(m.joints[j].position_rad, 0.02 * j, 0.01) << j;
  EXPECT_EQ(m.magnets[0].state, MagnetState::kOn);
}

}  // namespace
}  // namespace ferroclimb

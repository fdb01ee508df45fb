#pragma once
// The robot's CAN side for tests: 12 virtual joint motors and 4 virtual EPMs on one in-process bus
// with a manual clock, plus the endpoint the backend talks through.

#include <memory>
#include <string>
#include <vector>

#include "ferroclimb/core/legs.h"
#include "ferroclimb/drivers/can_hardware_interface.h"
#include "ferroclimb/drivers/in_process_can_bus.h"
#include "ferroclimb/drivers/virtual_epm.h"
#include "ferroclimb/drivers/virtual_joint_motor.h"

namespace ferroclimb::test {

class VirtualRobotBus {
 public:
  explicit VirtualRobotBus(const CanHardwareConfig& config = {}) : bus(clock) {
    backend_port = bus.connect("nuc");
    for (int j = 0; j < kNumJoints; ++j) {
      const int node = config.joint_node_ids[j];
      // A motor hears its own command and request identifiers only.
      motor_ports.push_back(bus.connect(
          "joint" + std::to_string(j),
          {CanFilter{0x100u + node, 0x7FF, false}, CanFilter{0x300u + node, 0x7FF, false}}));
      VirtualJointMotorParams params;
      params.node_id = node;
      params.initial_position_rad = 0.05 * (j - 6);
      motors.push_back(std::make_unique<VirtualJointMotor>(*motor_ports.back(), clock, params));
    }
    for (int leg = 0; leg < kNumLegs; ++leg) {
      epm_ports.push_back(
          bus.connect("epm" + std::to_string(leg), {CanFilter{0, 0, true}}));  // DroneCAN only
      VirtualEpmParams params;
      params.node_id = config.epm_node_ids[leg];
      params.hardpoint_id = config.hardpoint_ids[leg];
      params.magnet = config.magnet;
      epms.push_back(std::make_unique<VirtualEpm>(*epm_ports.back(), clock, params));
    }
  }

  /// Time passes; every device runs.
  void tick(double dt_s) {
    clock.advance(dt_s);
    for (auto& motor : motors) motor->tick();
    for (auto& epm : epms) epm->tick();
  }

  ManualClock clock;
  InProcessCanBus bus;
  std::unique_ptr<CanTransport> backend_port;
  std::vector<std::unique_ptr<CanTransport>> motor_ports;
  std::vector<std::unique_ptr<CanTransport>> epm_ports;
  std::vector<std::unique_ptr<VirtualJointMotor>> motors;
  std::vector<std::unique_ptr<VirtualEpm>> epms;
};

}  // namespace ferroclimb::test

#pragma once
// VirtualJointMotor: a joint actuator with its motor controller, answering the joint-motor CAN
// protocol (joint_motor_protocol.h) over a CanTransport like the real one: it answers every
// command and every state request with a state frame, runs the PID loop
// τ = kp (q* − q) + kd (q̇* − q̇) + τ_ff limited to the peak torque on a rigid joint (inertia,
// viscous damping, external load, speed limit), and when no command arrives within its watchdog
// timeout it holds the last commanded position with the last gains (velocity target zero, the
// feed-forward torque kept so that a leg on a wall does not sag). What the CAN backend is tested
// against.

#include <cstdint>

#include "ferroclimb/drivers/can_transport.h"
#include "ferroclimb/drivers/clock.h"
#include "ferroclimb/drivers/hardware_interface.h"

namespace ferroclimb {

struct VirtualJointMotorParams {
  int node_id = 1;
  double inertia_kg_m2 = 0.02;  ///< at the joint: rotor through the 18:1 gearbox plus the link
  double damping_Nm_s_per_rad = 0.1;
  double peak_torque_Nm = 40.0;
  double max_speed_rad_s = 10.47;  ///< 100 rpm
  double watchdog_timeout_s = 0.05;
  double substep_s = 0.0005;  ///< integration step of the motor model (its 2 kHz loop)
  double initial_position_rad = 0.0;
};

class VirtualJointMotor {
 public:
  /// Throws InputError on a parameter out of range. `transport` and `clock` must outlive it.
  VirtualJointMotor(CanTransport& transport, const Clock& clock,
                    const VirtualJointMotorParams& params);

  /// Integrates the model up to clock.now_s(), then answers the frames that arrived.
  void tick();

  /// External torque on the joint (gravity, contact), N·m.
  void setLoadTorque(double torque_Nm) { load_torque_Nm_ = torque_Nm; }
  /// A silent motor receives and runs, but its state frames never reach the bus (a broken wire, a
  /// dead transceiver); it still counts them, so its sequence jumps when it is heard again.
  void setSilent(bool silent) { silent_ = silent; }
  /// Error bits (joint_protocol::kOverTemperature, ...) to report from now on.
  void setErrorBits(std::uint8_t bits) { error_bits_ = bits; }

  double position_rad() const { return position_rad_; }
  double velocity_rad_s() const { return velocity_rad_s_; }
  double torque_Nm() const { return torque_Nm_; }
  const JointCommand& lastCommand() const { return command_; }
  bool enabled() const { return enabled_; }
  bool inWatchdogHold() const { return watchdog_hold_; }
  int commandsReceived() const { return commands_received_; }
  int malformedFramesReceived() const { return malformed_received_; }
  int commandGapsSeen() const { return command_gaps_seen_; }

 private:
  void integrate(double dt_s);
  void sendState();

  CanTransport& transport_;
  const Clock& clock_;
  VirtualJointMotorParams params_;
  double last_tick_s_;
  double last_command_s_ = 0.0;
  double position_rad_;
  double velocity_rad_s_ = 0.0;
  double torque_Nm_ = 0.0;
  double load_torque_Nm_ = 0.0;
  bool torque_limited_ = false;
  JointCommand command_;
  bool enabled_ = false;
  bool watchdog_hold_ = false;
  bool silent_ = false;
  std::uint8_t error_bits_ = 0;
  bool has_command_sequence_ = false;
  std::uint8_t last_command_sequence_ = 0;
  bool command_gap_pending_ = false;
  std::uint8_t state_sequence_ = 0;
  int commands_received_ = 0;
  int malformed_received_ = 0;
  int command_gaps_seen_ = 0;
};

}  // namespace ferroclimb

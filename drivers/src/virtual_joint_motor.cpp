#include "ferroclimb/drivers/virtual_joint_motor.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "ferroclimb/core/errors.h"
#include "ferroclimb/drivers/joint_motor_protocol.h"

namespace ferroclimb {
namespace {

void requirePositive(double value, const char* name, bool allow_zero = false) {
  if (!std::isfinite(value) || value < 0.0 || (!allow_zero && value == 0.0)) {
    throw InputError(std::string("VirtualJointMotorParams.") + name + " must be " +
                     (allow_zero ? ">= 0" : "> 0") + ", got " + std::to_string(value));
  }
}

}  // namespace

VirtualJointMotor::VirtualJointMotor(CanTransport& transport, const Clock& clock,
                                     const VirtualJointMotorParams& params)
    : transport_(transport),
      clock_(clock),
      params_(params),
      last_tick_s_(clock.now_s()),
      position_rad_(params.initial_position_rad) {
  if (params.node_id < joint_protocol::kMinNodeId || params.node_id > joint_protocol::kMaxNodeId) {
    throw InputError("VirtualJointMotorParams.node_id must be in 1..127, got " +
                     std::to_string(params.node_id));
  }
  requirePositive(params.inertia_kg_m2, "inertia_kg_m2");
  requirePositive(params.damping_Nm_s_per_rad, "damping_Nm_s_per_rad", true);
  requirePositive(params.peak_torque_Nm, "peak_torque_Nm");
  requirePositive(params.max_speed_rad_s, "max_speed_rad_s");
  requirePositive(params.watchdog_timeout_s, "watchdog_timeout_s");
  requirePositive(params.substep_s, "substep_s");
  if (!std::isfinite(params.initial_position_rad)) {
    throw InputError("VirtualJointMotorParams.initial_position_rad must be finite");
  }
}

void VirtualJointMotor::integrate(double dt_s) {
  double remaining_s = dt_s;
  while (remaining_s > 1e-12) {
    const double h = std::min(params_.substep_s, remaining_s);
    remaining_s -= h;
    const double now_s = clock_.now_s() - remaining_s;
    if (enabled_ && !watchdog_hold_ && now_s - last_command_s_ > params_.watchdog_timeout_s) {
      watchdog_hold_ = true;
      command_.velocity_rad_s = 0.0;  // hold the last target position with the last gains
    }
    double tau = 0.0;
    if (enabled_) {
      tau = command_.kp_Nm_per_rad * (command_.position_rad - position_rad_) +
            command_.kd_Nm_s_per_rad * (command_.velocity_rad_s - velocity_rad_s_) +
            command_.torque_ff_Nm;
    }
    torque_limited_ = std::abs(tau) > params_.peak_torque_Nm;
    tau = std::clamp(tau, -params_.peak_torque_Nm, params_.peak_torque_Nm);
    torque_Nm_ = tau;
    const double acceleration =
        (tau + load_torque_Nm_ - params_.damping_Nm_s_per_rad * velocity_rad_s_) /
        params_.inertia_kg_m2;
    velocity_rad_s_ = std::clamp(velocity_rad_s_ + acceleration * h, -params_.max_speed_rad_s,
                                 params_.max_speed_rad_s);
    position_rad_ += velocity_rad_s_ * h;
  }
}

void VirtualJointMotor::sendState() {
  if (silent_) {  // the frame is lost on the way: the motor counts it as sent
    state_sequence_ =
        static_cast<std::uint8_t>((state_sequence_ + 1) % joint_protocol::kSequenceModulo);
    command_gap_pending_ = false;
    return;
  }
  joint_protocol::StateFrame state;
  state.node_id = params_.node_id;
  state.sequence = state_sequence_;
  state.command_sequence = last_command_sequence_;
  state.measurement.position_rad = position_rad_;
  state.measurement.velocity_rad_s = velocity_rad_s_;
  state.measurement.torque_Nm = torque_Nm_;
  state.status = error_bits_;
  if (enabled_) state.status |= joint_protocol::kEnabled;
  if (watchdog_hold_) state.status |= joint_protocol::kWatchdogHold;
  if (command_gap_pending_) state.status |= joint_protocol::kCommandGap;
  if (torque_limited_) state.status |= joint_protocol::kTorqueLimited;
  CanFrame frame;
  if (!joint_protocol::encodeState(state, &frame).ok()) return;
  if (transport_.send(frame) == CanIo::kOk) {
    state_sequence_ =
        static_cast<std::uint8_t>((state_sequence_ + 1) % joint_protocol::kSequenceModulo);
    command_gap_pending_ = false;
  }
}

void VirtualJointMotor::tick() {
  const double now_s = clock_.now_s();
  if (now_s > last_tick_s_) integrate(now_s - last_tick_s_);
  last_tick_s_ = std::max(last_tick_s_, now_s);

  CanFrame frame;
  for (;;) {
    const CanIo io = transport_.receive(&frame, 0.0);
    if (io == CanIo::kTimeout || io == CanIo::kDown) break;
    if (io != CanIo::kOk) continue;
    joint_protocol::MessageKind kind;
    int node_id = 0;
    if (!joint_protocol::classify(frame, &kind, &node_id) || node_id != params_.node_id) continue;
    if (kind == joint_protocol::MessageKind::kRequest) {
      if (joint_protocol::decodeRequest(frame, &node_id).ok()) {
        sendState();
      } else {
        ++malformed_received_;
      }
      continue;
    }
    if (kind != joint_protocol::MessageKind::kCommand) continue;
    joint_protocol::CommandFrame command;
    if (!joint_protocol::decodeCommand(frame, &command).ok()) {
      ++malformed_received_;
      continue;
    }
    if (has_command_sequence_ &&
        command.sequence != (last_command_sequence_ + 1) % joint_protocol::kSequenceModulo) {
      command_gap_pending_ = true;
      ++command_gaps_seen_;
    }
    has_command_sequence_ = true;
    last_command_sequence_ = command.sequence;
    command_ = command.command;
    enabled_ = true;
    watchdog_hold_ = false;
    last_command_s_ = now_s;
    ++commands_received_;
    sendState();
  }
}

}  // namespace ferroclimb

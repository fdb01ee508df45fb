#include "ferroclimb/drivers/virtual_epm.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "ferroclimb/core/errors.h"
#include "ferroclimb/drivers/dronecan_transfer.h"
#include "ferroclimb/drivers/hardpoint_codec.h"

namespace ferroclimb {

VirtualEpm::VirtualEpm(CanTransport& transport, const Clock& clock, const VirtualEpmParams& params)
    : transport_(transport),
      clock_(clock),
      params_(params),
      state_(params.initial_state),
      next_status_s_(clock.now_s()) {
  auto fail = [](const std::string& what) { throw InputError("VirtualEpmParams." + what); };
  if (params.node_id < dronecan::kMinNodeId || params.node_id > dronecan::kMaxNodeId) {
    fail("node_id must be in 1..127, got " + std::to_string(params.node_id));
  }
  if (params.hardpoint_id < 0 || params.hardpoint_id > 255) {
    fail("hardpoint_id must be in 0..255, got " + std::to_string(params.hardpoint_id));
  }
  if (params.priority < 0 || params.priority > dronecan::kMaxPriority) {
    fail("priority must be in 0..31, got " + std::to_string(params.priority));
  }
  if (params.initial_state != MagnetState::kOff && params.initial_state != MagnetState::kOn) {
    fail(std::string("initial_state must be off or on, got ") + toString(params.initial_state));
  }
  const MagnetParams& m = params.magnet;
  if (!(m.switch_on_s > 0.0) || !(m.switch_off_s > 0.0) || !(m.status_period_s > 0.0) ||
      m.pulses_for_full_force < 1) {
    fail(
        "magnet: switch_on_s, switch_off_s, status_period_s must be > 0 and "
        "pulses_for_full_force >= 1");
  }
  if (m.dronecan_command_id < 0 || m.dronecan_command_id > 0xFFFF || m.dronecan_status_id < 0 ||
      m.dronecan_status_id > 0xFFFF) {
    fail("magnet: DroneCAN data type ids must be in 0..65535");
  }
  if (state_ == MagnetState::kOn) pulses_ = m.pulses_for_full_force;
}

void VirtualEpm::startSwitch(bool on, double now_s) {
  cycle_start_s_ = now_s;
  pulses_at_cycle_start_ = on && state_ != MagnetState::kFault ? pulses_ : 0;
  state_ = on ? MagnetState::kSwitchingOn : MagnetState::kSwitchingOff;
  state_changed_ = true;
}

void VirtualEpm::advance(double now_s) {
  const MagnetParams& m = params_.magnet;
  const double elapsed_s = now_s - cycle_start_s_;
  if (state_ == MagnetState::kSwitchingOn) {
    // Pulse k of n completes at k/n of the cycle.
    const int done = std::min(
        m.pulses_for_full_force,
        static_cast<int>(std::floor(elapsed_s / m.switch_on_s * m.pulses_for_full_force + 1e-9)));
    pulses_ = std::min(15, pulses_at_cycle_start_ + done);
    if (elapsed_s >= m.switch_on_s - 1e-9) {
      state_ = fail_next_switch_ ? MagnetState::kFault : MagnetState::kOn;
      if (fail_next_switch_) pulses_ = pulses_at_cycle_start_;
      fail_next_switch_ = false;
      state_changed_ = true;
    }
  } else if (state_ == MagnetState::kSwitchingOff) {
    if (elapsed_s >= m.switch_off_s - 1e-9) {
      state_ = fail_next_switch_ ? MagnetState::kFault : MagnetState::kOff;
      pulses_ = 0;
      fail_next_switch_ = false;
      state_changed_ = true;
    }
  }
}

void VirtualEpm::sendStatus(double now_s) {
  next_status_s_ = now_s + params_.magnet.status_period_s;
  if (silent_) return;
  hardpoint::Status status;
  status.hardpoint_id = static_cast<std::uint8_t>(params_.hardpoint_id);
  status.payload_weight_N = std::numeric_limits<float>::quiet_NaN();
  status.payload_weight_variance = std::numeric_limits<float>::quiet_NaN();
  status.status = hardpoint::statusWord(state_, pulses_);
  dronecan::MessageId id;
  id.priority = params_.priority;
  id.data_type_id = static_cast<std::uint16_t>(params_.magnet.dronecan_status_id);
  id.source_node_id = params_.node_id;
  CanFrame frames[2];
  const int count = hardpoint::encodeStatusFrames(id, transfer_id_, status, frames, 2);
  for (int i = 0; i < count; ++i) transport_.send(frames[i]);
  transfer_id_ = static_cast<std::uint8_t>((transfer_id_ + 1) % dronecan::kTransferIdModulo);
  ++statuses_sent_;
}

void VirtualEpm::tick() {
  const double now_s = clock_.now_s();
  advance(now_s);
  CanFrame frame;
  for (;;) {
    const CanIo io = transport_.receive(&frame, 0.0);
    if (io == CanIo::kTimeout || io == CanIo::kDown) break;
    if (io != CanIo::kOk || !frame.extended || frame.dlc < 1) continue;
    dronecan::MessageId id;
    if (!dronecan::decodeMessageId(frame.id, &id) ||
        id.data_type_id != params_.magnet.dronecan_command_id) {
      continue;
    }
    const dronecan::TailByte tail = dronecan::decodeTail(frame.data[frame.dlc - 1]);
    if (!tail.start || !tail.end) continue;  // a Command always fits one frame
    hardpoint::Command command;
    if (!hardpoint::deserialize(frame.data.data(), frame.dlc - 1u, &command) ||
        command.hardpoint_id != params_.hardpoint_id) {
      continue;
    }
    ++commands_received_;
    const bool on = command.command != hardpoint::kRelease;
    if (on && state_ != MagnetState::kSwitchingOn) {
      startSwitch(true, now_s);
    } else if (!on && state_ != MagnetState::kSwitchingOff && state_ != MagnetState::kOff) {
      startSwitch(false, now_s);
    }
  }
  const bool change_due = state_changed_ && params_.status_on_change;
  if (change_due || now_s >= next_status_s_ - 1e-9) {
    state_changed_ = false;
    sendStatus(now_s);
  }
}

}  // namespace ferroclimb

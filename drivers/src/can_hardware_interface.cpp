#include "ferroclimb/drivers/can_hardware_interface.h"

#include <linux/can/error.h>

#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <limits>
#include <set>
#include <string>

#include "ferroclimb/core/errors.h"
#include "ferroclimb/drivers/hardpoint_codec.h"
#include "ferroclimb/drivers/joint_motor_protocol.h"

namespace ferroclimb {
namespace {

constexpr const char* kJointNames[kJointsPerLeg] = {"hip_yaw", "hip_pitch", "knee"};
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInfinity = std::numeric_limits<double>::infinity();

// Severity: the fault a call returns when several happened.
int rank(HardwareFault fault) {
  switch (fault) {
    case HardwareFault::kNone:
      return 0;
    case HardwareFault::kCommandRefused:
      return 1;
    case HardwareFault::kLostFrame:
      return 2;
    case HardwareFault::kMagnetFault:
      return 3;
    case HardwareFault::kDeviceError:
      return 4;
    case HardwareFault::kBusTimeout:
      return 5;
    case HardwareFault::kNotConnected:
      return 6;
  }
  return 0;
}

bool isCommunicationFault(HardwareFault fault) {
  return fault == HardwareFault::kBusTimeout || fault == HardwareFault::kLostFrame ||
         fault == HardwareFault::kNotConnected;
}

// Keeps the more severe of a device's faults within one call.
void keepWorse(HardwareFault* current, HardwareFault candidate) {
  if (rank(candidate) > rank(*current)) *current = candidate;
}

const char* errorBitsText(std::uint8_t bits) {
  if (bits & joint_protocol::kOverTemperature) return "over-temperature";
  if (bits & joint_protocol::kOverCurrent) return "over-current";
  if (bits & joint_protocol::kUnderVoltage) return "under-voltage";
  return "encoder fault";
}

void checkNodeId(int id, const std::string& field) {
  if (id < 1 || id > 127) {
    throw InputError("CanHardwareConfig." + field + " must be in 1..127, got " +
                     std::to_string(id));
  }
}

void checkPositive(double value, const std::string& field, bool allow_zero = false) {
  if (!std::isfinite(value) || value < 0.0 || (!allow_zero && value == 0.0)) {
    throw InputError("CanHardwareConfig." + field + " must be " + (allow_zero ? ">= 0" : "> 0") +
                     ", got " + std::to_string(value));
  }
}

void validate(const CanHardwareConfig& c) {
  std::set<int> joint_nodes;
  for (int j = 0; j < kNumJoints; ++j) {
    const std::string field = "joint_node_ids[" + std::to_string(j) + "]";
    checkNodeId(c.joint_node_ids[j], field);
    if (!joint_nodes.insert(c.joint_node_ids[j]).second) {
      throw InputError("CanHardwareConfig." + field + ": node id " +
                       std::to_string(c.joint_node_ids[j]) + " is used by another joint");
    }
  }
  checkNodeId(c.dronecan_node_id, "dronecan_node_id");
  if (c.magnet_command_priority < 0 || c.magnet_command_priority > dronecan::kMaxPriority) {
    throw InputError("CanHardwareConfig.magnet_command_priority must be in 0..31, got " +
                     std::to_string(c.magnet_command_priority));
  }
  std::set<int> epm_nodes;
  std::set<int> hardpoints;
  for (int leg = 0; leg < kNumLegs; ++leg) {
    const std::string index = "[" + std::to_string(leg) + "]";
    checkNodeId(c.epm_node_ids[leg], "epm_node_ids" + index);
    if (c.epm_node_ids[leg] == c.dronecan_node_id) {
      throw InputError("CanHardwareConfig.epm_node_ids" + index +
                       " equals dronecan_node_id (this computer's node id)");
    }
    if (!epm_nodes.insert(c.epm_node_ids[leg]).second) {
      throw InputError("CanHardwareConfig.epm_node_ids" + index + ": node id " +
                       std::to_string(c.epm_node_ids[leg]) + " is used by another EPM");
    }
    if (c.hardpoint_ids[leg] < 0 || c.hardpoint_ids[leg] > 255) {
      throw InputError("CanHardwareConfig.hardpoint_ids" + index + " must be in 0..255, got " +
                       std::to_string(c.hardpoint_ids[leg]));
    }
    if (!hardpoints.insert(c.hardpoint_ids[leg]).second) {
      throw InputError("CanHardwareConfig.hardpoint_ids" + index + ": hardpoint " +
                       std::to_string(c.hardpoint_ids[leg]) + " is used by another EPM");
    }
  }
  checkPositive(c.joint_timeout_s, "joint_timeout_s");
  checkPositive(c.magnet_timeout_s, "magnet_timeout_s");
  checkPositive(c.fault_recovery_s, "fault_recovery_s", true);
  if (c.max_frames_per_read < 1) {
    throw InputError("CanHardwareConfig.max_frames_per_read must be >= 1, got " +
                     std::to_string(c.max_frames_per_read));
  }
  for (int id : {c.magnet.dronecan_command_id, c.magnet.dronecan_status_id}) {
    if (id < 0 || id > 0xFFFF) {
      throw InputError("CanHardwareConfig.magnet: DroneCAN data type id " + std::to_string(id) +
                       " outside 0..65535");
    }
  }
}

}  // namespace

CanHardwareInterface::CanHardwareInterface(CanTransport& transport, const Clock& clock,
                                           const CanHardwareConfig& config)
    : transport_(transport), clock_(clock), config_(config) {
  validate(config);
  start_s_ = clock.now_s();
  last_now_s_ = start_s_;
  joint_by_node_.fill(-1);
  magnet_by_node_.fill(-1);
  for (int j = 0; j < kNumJoints; ++j) {
    JointChannel& joint = joints_[j];
    joint.node_id = config.joint_node_ids[j];
    joint.measurement = JointMeasurement{kNaN, kNaN, kNaN};
    joint_by_node_[joint.node_id] = static_cast<std::int8_t>(j);
    std::snprintf(joint.name.data(), joint.name.size(), "joint %s.%s (CAN node %d)",
                  toString(kAllLegs[j / kJointsPerLeg]).c_str(), kJointNames[j % kJointsPerLeg],
                  joint.node_id);
  }
  for (int leg = 0; leg < kNumLegs; ++leg) {
    MagnetChannel& magnet = magnets_[leg];
    magnet.node_id = config.epm_node_ids[leg];
    magnet.hardpoint_id = config.hardpoint_ids[leg];
    magnet.reassembler =
        dronecan::TransferReassembler(static_cast<std::uint16_t>(config.magnet.dronecan_status_id),
                                      hardpoint::kStatusSignature, magnet.node_id);
    magnet.measurement.state = MagnetState::kFault;
    magnet.measurement.pulses = 0;
    magnet.measurement.age_s = kInfinity;
    magnet_by_node_[magnet.node_id] = static_cast<std::int8_t>(leg);
    std::snprintf(magnet.name.data(), magnet.name.size(),
                  "magnet %s (DroneCAN node %d, hardpoint %d)", toString(kAllLegs[leg]).c_str(),
                  magnet.node_id, magnet.hardpoint_id);
  }
  std::snprintf(bus_name_.data(), bus_name_.size(), "CAN transport \"%s\"", transport.name());
}

const char* CanHardwareInterface::deviceName(HardwareDeviceKind kind, int device) const {
  switch (kind) {
    case HardwareDeviceKind::kJoint:
      return joints_[device].name.data();
    case HardwareDeviceKind::kMagnet:
      return magnets_[device].name.data();
    case HardwareDeviceKind::kBus:
      break;
  }
  return bus_name_.data();
}

void CanHardwareInterface::beginCall() {
  pending_ = HardwareStatus{};
  communication_fault_in_call_ = false;
}

void CanHardwareInterface::raise(HardwareFault fault, HardwareDeviceKind kind, int device,
                                 const char* format, ...) {
  if (isCommunicationFault(fault)) {
    communication_fault_in_call_ = true;
    last_communication_fault_ = fault;
    last_communication_fault_device_ = deviceName(kind, device);
  }
  if (rank(fault) <= rank(pending_.fault)) return;
  pending_.fault = fault;
  pending_.device = kind == HardwareDeviceKind::kBus ? -1 : device;
  pending_.device_kind = kind;
  const int prefix = std::snprintf(message_.data(), message_.size(), "%s: %s: ", toString(fault),
                                   deviceName(kind, device));
  if (prefix < 0 || prefix >= static_cast<int>(message_.size())) return;
  va_list args;
  va_start(args, format);
  std::vsnprintf(message_.data() + prefix, message_.size() - prefix, format, args);
  va_end(args);
}

HardwareStatus CanHardwareInterface::finishCall(double now_s) {
  if (communication_fault_in_call_) unverified_until_s_ = now_s + config_.fault_recovery_s;
  return pending_;
}

bool CanHardwareInterface::allDevicesAnswered() const {
  for (const JointChannel& joint : joints_) {
    if (!joint.answered) return false;
  }
  for (const MagnetChannel& magnet : magnets_) {
    if (!magnet.answered) return false;
  }
  return true;
}

bool CanHardwareInterface::busUnverified() const {
  return transport_down_ || last_now_s_ < unverified_until_s_ || !allDevicesAnswered();
}

HardwareStatus CanHardwareInterface::requestStates() {
  const double now_s = clock_.now_s();
  last_now_s_ = now_s;
  beginCall();
  for (int j = 0; j < kNumJoints; ++j) {
    CanFrame frame;
    joint_protocol::encodeRequest(joints_[j].node_id, &frame);
    const CanIo io = transport_.send(frame);
    if (io != CanIo::kOk) {
      ++counters_.send_failures;
      raise(io == CanIo::kQueueFull ? HardwareFault::kBusTimeout : HardwareFault::kNotConnected,
            HardwareDeviceKind::kBus, -1, "state request to %s not sent: %s",
            joints_[j].name.data(), toString(io));
      continue;
    }
    if (joints_[j].asked_since_s < 0.0) joints_[j].asked_since_s = now_s;
  }
  return finishCall(now_s);
}

HardwareStatus CanHardwareInterface::write(const RobotCommand& command) {
  const double now_s = clock_.now_s();
  last_now_s_ = now_s;
  beginCall();
  for (int j = 0; j < kNumJoints; ++j) {
    JointChannel& joint = joints_[j];
    joint_protocol::CommandFrame out;
    out.node_id = joint.node_id;
    out.sequence = joint.tx_sequence;
    out.command = command.joints[j];
    CanFrame frame;
    const joint_protocol::EncodeResult encoded = joint_protocol::encodeCommand(out, &frame);
    if (!encoded.ok()) {
      ++counters_.refused_commands;
      raise(HardwareFault::kCommandRefused, HardwareDeviceKind::kJoint, j,
            "command not sent: %s (the motor holds after its watchdog timeout)", encoded.error);
      continue;
    }
    if (encoded.saturated != 0) ++counters_.saturated_commands;
    const CanIo io = transport_.send(frame);
    if (io != CanIo::kOk) {
      ++counters_.send_failures;
      if (io == CanIo::kDown) transport_down_ = true;
      raise(io == CanIo::kQueueFull ? HardwareFault::kBusTimeout : HardwareFault::kNotConnected,
            HardwareDeviceKind::kBus, -1, "command to %s not sent: %s", joint.name.data(),
            toString(io));
      continue;
    }
    joint.tx_sequence =
        static_cast<std::uint8_t>((joint.tx_sequence + 1) % joint_protocol::kSequenceModulo);
    if (joint.asked_since_s < 0.0) joint.asked_since_s = now_s;
  }

  for (int leg = 0; leg < kNumLegs; ++leg) {
    const MagnetCommand wanted = command.magnets[leg];
    if (wanted == MagnetCommand::kKeep) continue;
    MagnetChannel& magnet = magnets_[leg];
    if (wanted == MagnetCommand::kOff && (busUnverified() || communication_fault_in_call_)) {
      ++counters_.refused_commands;
      if (transport_down_) {
        raise(HardwareFault::kCommandRefused, HardwareDeviceKind::kMagnet, leg,
              "release refused: the transport is down");
      } else if (last_now_s_ < unverified_until_s_ || communication_fault_in_call_) {
        raise(HardwareFault::kCommandRefused, HardwareDeviceKind::kMagnet, leg,
              "release refused: the bus is unverified (%s at %s within the last %.3f s)",
              toString(last_communication_fault_), last_communication_fault_device_,
              config_.fault_recovery_s);
      } else {
        raise(HardwareFault::kCommandRefused, HardwareDeviceKind::kMagnet, leg,
              "release refused: not every device has answered yet");
      }
      continue;
    }
    dronecan::MessageId id;
    id.priority = config_.magnet_command_priority;
    id.data_type_id = static_cast<std::uint16_t>(config_.magnet.dronecan_command_id);
    id.source_node_id = config_.dronecan_node_id;
    hardpoint::Command out;
    out.hardpoint_id = static_cast<std::uint8_t>(magnet.hardpoint_id);
    out.command = wanted == MagnetCommand::kOn ? hardpoint::kHold : hardpoint::kRelease;
    CanFrame frame;
    hardpoint::encodeCommandFrame(id, command_transfer_id_, out, &frame);
    const CanIo io = transport_.send(frame);
    if (io != CanIo::kOk) {
      ++counters_.send_failures;
      if (io == CanIo::kDown) transport_down_ = true;
      raise(io == CanIo::kQueueFull ? HardwareFault::kBusTimeout : HardwareFault::kNotConnected,
            HardwareDeviceKind::kMagnet, leg, "hardpoint command not sent: %s", toString(io));
      continue;
    }
    command_transfer_id_ =
        static_cast<std::uint8_t>((command_transfer_id_ + 1) % dronecan::kTransferIdModulo);
  }
  return finishCall(now_s);
}

void CanHardwareInterface::handleErrorFrame(const CanFrame& frame) {
  ++counters_.error_frames;
  if (frame.id & CAN_ERR_BUSOFF) {
    raise(HardwareFault::kNotConnected, HardwareDeviceKind::kBus, -1,
          "the CAN controller went bus-off");
  } else if ((frame.id & CAN_ERR_CRTL) &&
             (frame.data[1] & (CAN_ERR_CRTL_RX_OVERFLOW | CAN_ERR_CRTL_TX_OVERFLOW))) {
    raise(HardwareFault::kLostFrame, HardwareDeviceKind::kBus, -1,
          "the CAN controller's %s buffer overflowed",
          (frame.data[1] & CAN_ERR_CRTL_RX_OVERFLOW) ? "receive" : "transmit");
  }
}

void CanHardwareInterface::handleJointState(const CanFrame& frame, int j, double now_s) {
  JointChannel& joint = joints_[j];
  joint_protocol::StateFrame state;
  const joint_protocol::DecodeResult decoded = joint_protocol::decodeState(frame, &state);
  if (!decoded.ok()) {
    ++counters_.malformed_frames;
    keepWorse(&joint.fault, HardwareFault::kLostFrame);
    raise(HardwareFault::kLostFrame, HardwareDeviceKind::kJoint, j, "malformed state frame: %s",
          decoded.error);
    return;
  }
  if (joint.has_rx_sequence) {
    const int gap = (state.sequence - joint.rx_sequence - 1 + joint_protocol::kSequenceModulo) %
                    joint_protocol::kSequenceModulo;
    if (gap != 0) {
      counters_.state_frames_lost += static_cast<std::uint64_t>(gap);
      keepWorse(&joint.fault, HardwareFault::kLostFrame);
      raise(HardwareFault::kLostFrame, HardwareDeviceKind::kJoint, j,
            "%d state frame(s) lost (sequence %u after %u)", gap, state.sequence,
            joint.rx_sequence);
    }
  }
  if (state.status & joint_protocol::kCommandGap) {
    ++counters_.command_gaps_reported;
    keepWorse(&joint.fault, HardwareFault::kLostFrame);
    raise(HardwareFault::kLostFrame, HardwareDeviceKind::kJoint, j,
          "the motor missed command frame(s) (gap in the command sequence)");
  }
  joint.has_rx_sequence = true;
  joint.rx_sequence = state.sequence;
  joint.last_rx_s = now_s;
  joint.answered = true;
  joint.status = state.status;
  joint.measurement = state.measurement;
}

void CanHardwareInterface::handleMagnetFrame(const CanFrame& frame, int leg, double now_s) {
  MagnetChannel& magnet = magnets_[leg];
  const auto result = magnet.reassembler.accept(frame);
  if (result == dronecan::TransferReassembler::Result::kIncomplete) return;
  if (result == dronecan::TransferReassembler::Result::kRejected) {
    ++counters_.malformed_frames;
    keepWorse(&magnet.fault, HardwareFault::kLostFrame);
    raise(HardwareFault::kLostFrame, HardwareDeviceKind::kMagnet, leg, "Status transfer: %s",
          magnet.reassembler.error());
    return;
  }
  hardpoint::Status status;
  MagnetState state = MagnetState::kFault;
  int pulses = 0;
  if (!hardpoint::deserialize(magnet.reassembler.payload(), magnet.reassembler.size(), &status) ||
      status.hardpoint_id != magnet.hardpoint_id ||
      !hardpoint::magnetFromStatusWord(status.status, &state, &pulses)) {
    ++counters_.malformed_frames;
    keepWorse(&magnet.fault, HardwareFault::kLostFrame);
    raise(HardwareFault::kLostFrame, HardwareDeviceKind::kMagnet, leg,
          "malformed hardpoint Status (%zu bytes, hardpoint %u, status word 0x%04x)",
          magnet.reassembler.size(), static_cast<unsigned>(status.hardpoint_id),
          static_cast<unsigned>(status.status));
    return;
  }
  const std::uint8_t transfer_id = magnet.reassembler.transferId();
  if (magnet.has_transfer_id) {
    const int gap = (transfer_id - magnet.last_transfer_id - 1 + dronecan::kTransferIdModulo) %
                    dronecan::kTransferIdModulo;
    if (gap != 0) {
      counters_.status_transfers_lost += static_cast<std::uint64_t>(gap);
      keepWorse(&magnet.fault, HardwareFault::kLostFrame);
      raise(HardwareFault::kLostFrame, HardwareDeviceKind::kMagnet, leg,
            "%d Status transfer(s) lost (transfer id %u after %u)", gap, transfer_id,
            magnet.last_transfer_id);
    }
  }
  magnet.has_transfer_id = true;
  magnet.last_transfer_id = transfer_id;
  magnet.last_rx_s = now_s;
  magnet.answered = true;
  magnet.measurement.state = state;
  magnet.measurement.pulses = pulses;
}

void CanHardwareInterface::handleFrame(const CanFrame& frame, double now_s) {
  if (!frame.extended) {
    joint_protocol::MessageKind kind;
    int node_id = 0;
    if (joint_protocol::classify(frame, &kind, &node_id) &&
        kind == joint_protocol::MessageKind::kState && joint_by_node_[node_id] >= 0) {
      handleJointState(frame, joint_by_node_[node_id], now_s);
      return;
    }
  } else {
    dronecan::MessageId id;
    if (dronecan::decodeMessageId(frame.id, &id) &&
        id.data_type_id == config_.magnet.dronecan_status_id &&
        magnet_by_node_[id.source_node_id] >= 0) {
      handleMagnetFrame(frame, magnet_by_node_[id.source_node_id], now_s);
      return;
    }
  }
  ++counters_.foreign_frames;
}

HardwareStatus CanHardwareInterface::read(RobotMeasurement* measurement) {
  const double now_s = clock_.now_s();
  last_now_s_ = now_s;
  beginCall();
  for (JointChannel& joint : joints_) joint.fault = HardwareFault::kNone;
  for (MagnetChannel& magnet : magnets_) magnet.fault = HardwareFault::kNone;

  CanFrame frame;
  for (int n = 0; n < config_.max_frames_per_read; ++n) {
    const CanIo io = transport_.receive(&frame, 0.0);
    if (io == CanIo::kTimeout) break;
    if (io == CanIo::kDown) {
      transport_down_ = true;
      break;
    }
    if (io == CanIo::kErrorFrame) {
      handleErrorFrame(frame);
      continue;
    }
    if (io == CanIo::kMalformed) {
      ++counters_.malformed_frames;
      continue;
    }
    if (io != CanIo::kOk) continue;
    ++counters_.frames_received;
    handleFrame(frame, now_s);
  }
  if (transport_down_) {
    raise(HardwareFault::kNotConnected, HardwareDeviceKind::kBus, -1, "the transport is down");
  }

  for (int j = 0; j < kNumJoints; ++j) {
    JointChannel& joint = joints_[j];
    if (joint.asked_since_s >= 0.0) {
      const double since_s = joint.answered && joint.last_rx_s > joint.asked_since_s
                                 ? joint.last_rx_s
                                 : joint.asked_since_s;
      if (now_s - since_s > config_.joint_timeout_s) {
        keepWorse(&joint.fault, HardwareFault::kBusTimeout);
        raise(HardwareFault::kBusTimeout, HardwareDeviceKind::kJoint, j,
              "no state frame for %.3f s (timeout %.3f s)", now_s - since_s,
              config_.joint_timeout_s);
      }
    }
    if (joint.answered && (joint.status & joint_protocol::kErrorBits)) {
      keepWorse(&joint.fault, HardwareFault::kDeviceError);
      raise(HardwareFault::kDeviceError, HardwareDeviceKind::kJoint, j,
            "the motor reports %s (status bits 0x%02x)",
            errorBitsText(joint.status & joint_protocol::kErrorBits),
            static_cast<unsigned>(joint.status));
    }
    measurement->joints[j] = joint.measurement;
  }

  for (int leg = 0; leg < kNumLegs; ++leg) {
    MagnetChannel& magnet = magnets_[leg];
    const double since_s = magnet.answered ? magnet.last_rx_s : start_s_;
    MagnetMeasurement out = magnet.measurement;
    out.age_s = magnet.answered ? now_s - magnet.last_rx_s : kInfinity;
    if (now_s - since_s > config_.magnet_timeout_s) {
      out.state = MagnetState::kFault;
      keepWorse(&magnet.fault, HardwareFault::kBusTimeout);
      raise(HardwareFault::kBusTimeout, HardwareDeviceKind::kMagnet, leg,
            "no hardpoint Status for %.3f s (timeout %.3f s)", now_s - since_s,
            config_.magnet_timeout_s);
    } else if (magnet.answered && magnet.measurement.state == MagnetState::kFault) {
      keepWorse(&magnet.fault, HardwareFault::kMagnetFault);
      raise(HardwareFault::kMagnetFault, HardwareDeviceKind::kMagnet, leg,
            "the EPM driver reports a failed switch");
    }
    measurement->magnets[leg] = out;
  }
  measurement->time_s = now_s;
  return finishCall(now_s);
}

}  // namespace ferroclimb

#include "ferroclimb/drivers/joint_motor_protocol.h"

#include <cmath>

namespace ferroclimb::joint_protocol {
namespace {

std::int64_t maxCode(const FieldScale& scale) {
  return scale.is_signed ? (std::int64_t{1} << (scale.bits - 1)) - 1
                         : (std::int64_t{1} << scale.bits) - 1;
}

// Quantises `value` into the field; sets `saturated` if it had to be clamped.
std::uint64_t quantise(const FieldScale& scale, double value, bool* saturated) {
  const std::int64_t hi = maxCode(scale);
  const std::int64_t lo = scale.is_signed ? -hi : 0;
  const double scaled = std::round(value / scale.step);
  std::int64_t code;
  if (scaled > static_cast<double>(hi)) {
    code = hi;
    *saturated = true;
  } else if (scaled < static_cast<double>(lo)) {
    code = lo;
    *saturated = true;
  } else {
    code = static_cast<std::int64_t>(scaled);
  }
  const std::uint64_t mask = (std::uint64_t{1} << scale.bits) - 1;
  return static_cast<std::uint64_t>(code) & mask;
}

// Reads a field; false if the code is the reserved most negative one of a signed field.
bool dequantise(const FieldScale& scale, std::uint64_t raw, double* value) {
  const std::uint64_t mask = (std::uint64_t{1} << scale.bits) - 1;
  raw &= mask;
  std::int64_t code = static_cast<std::int64_t>(raw);
  if (scale.is_signed && (raw >> (scale.bits - 1)) != 0) {
    code -= std::int64_t{1} << scale.bits;
    if (code < -maxCode(scale)) return false;
  }
  *value = static_cast<double>(code) * scale.step;
  return true;
}

std::uint64_t loadWord(const CanFrame& frame, int bytes) {
  std::uint64_t word = 0;
  for (int i = 0; i < bytes; ++i) word |= static_cast<std::uint64_t>(frame.data[i]) << (8 * i);
  return word;
}

void storeWord(std::uint64_t word, int bytes, CanFrame* frame) {
  frame->data.fill(0);
  for (int i = 0; i < bytes; ++i) frame->data[i] = static_cast<std::uint8_t>(word >> (8 * i));
  frame->dlc = static_cast<std::uint8_t>(bytes);
}

bool validNode(int node_id) { return node_id >= kMinNodeId && node_id <= kMaxNodeId; }

const char* checkFrame(const CanFrame& frame, std::uint32_t base_id, int dlc, int* node_id) {
  if (frame.error) return "an error frame, not a message";
  if (frame.extended) return "extended (29-bit) identifier; joint-motor frames use 11-bit ones";
  if (frame.remote) return "remote frame; joint-motor frames carry data";
  if (frame.id < base_id + kMinNodeId || frame.id > base_id + kMaxNodeId) {
    return "identifier outside this message's range";
  }
  if (frame.dlc != dlc) {
    switch (dlc) {
      case kCommandDlc:
        return "wrong DLC: a command frame has 8 data bytes";
      case kStateDlc:
        return "wrong DLC: a state frame has 7 data bytes";
      default:
        return "wrong DLC: a request frame has no data";
    }
  }
  *node_id = static_cast<int>(frame.id - base_id);
  return nullptr;
}

}  // namespace

double FieldScale::max() const { return static_cast<double>(maxCode(*this)) * step; }
double FieldScale::min() const { return is_signed ? -max() : 0.0; }

EncodeResult encodeCommand(const CommandFrame& command, CanFrame* frame) {
  EncodeResult result;
  if (!validNode(command.node_id)) {
    result.error = "node id outside 1..127";
    return result;
  }
  if (command.sequence >= kSequenceModulo) {
    result.error = "sequence outside 0..15";
    return result;
  }
  const JointCommand& c = command.command;
  if (!std::isfinite(c.position_rad) || !std::isfinite(c.velocity_rad_s) ||
      !std::isfinite(c.torque_ff_Nm) || !std::isfinite(c.kp_Nm_per_rad) ||
      !std::isfinite(c.kd_Nm_s_per_rad)) {
    result.error = "non-finite command value";
    return result;
  }
  bool sat[5] = {false, false, false, false, false};
  std::uint64_t word = quantise(kCommandPosition, c.position_rad, &sat[0]);
  word |= quantise(kCommandVelocity, c.velocity_rad_s, &sat[1]) << 16;
  word |= quantise(kCommandTorque, c.torque_ff_Nm, &sat[2]) << 28;
  word |= quantise(kCommandKp, c.kp_Nm_per_rad, &sat[3]) << 40;
  word |= quantise(kCommandKd, c.kd_Nm_s_per_rad, &sat[4]) << 50;
  word |= static_cast<std::uint64_t>(command.sequence) << 60;
  for (int i = 0; i < 5; ++i) {
    if (sat[i]) result.saturated |= static_cast<std::uint8_t>(1u << i);
  }
  *frame = CanFrame{};
  frame->id = kCommandBaseId + static_cast<std::uint32_t>(command.node_id);
  storeWord(word, kCommandDlc, frame);
  return result;
}

DecodeResult decodeCommand(const CanFrame& frame, CommandFrame* command) {
  DecodeResult result;
  int node_id = 0;
  result.error = checkFrame(frame, kCommandBaseId, kCommandDlc, &node_id);
  if (!result.ok()) return result;
  const std::uint64_t word = loadWord(frame, kCommandDlc);
  CommandFrame out;
  out.node_id = node_id;
  JointCommand& c = out.command;
  if (!dequantise(kCommandPosition, word, &c.position_rad) ||
      !dequantise(kCommandVelocity, word >> 16, &c.velocity_rad_s) ||
      !dequantise(kCommandTorque, word >> 28, &c.torque_ff_Nm)) {
    result.error = "reserved code (most negative value) in a signed field";
    return result;
  }
  dequantise(kCommandKp, word >> 40, &c.kp_Nm_per_rad);
  dequantise(kCommandKd, word >> 50, &c.kd_Nm_s_per_rad);
  out.sequence = static_cast<std::uint8_t>(word >> 60);
  *command = out;
  return result;
}

EncodeResult encodeState(const StateFrame& state, CanFrame* frame) {
  EncodeResult result;
  if (!validNode(state.node_id)) {
    result.error = "node id outside 1..127";
    return result;
  }
  if (state.sequence >= kSequenceModulo || state.command_sequence >= kSequenceModulo) {
    result.error = "sequence outside 0..15";
    return result;
  }
  const JointMeasurement& m = state.measurement;
  if (!std::isfinite(m.position_rad) || !std::isfinite(m.velocity_rad_s) ||
      !std::isfinite(m.torque_Nm)) {
    result.error = "non-finite state value";
    return result;
  }
  bool sat[3] = {false, false, false};
  std::uint64_t word = quantise(kStatePosition, m.position_rad, &sat[0]);
  word |= quantise(kStateVelocity, m.velocity_rad_s, &sat[1]) << 16;
  word |= quantise(kStateTorque, m.torque_Nm, &sat[2]) << 28;
  word |= static_cast<std::uint64_t>(state.sequence) << 40;
  word |= static_cast<std::uint64_t>(state.command_sequence) << 44;
  word |= static_cast<std::uint64_t>(state.status) << 48;
  for (int i = 0; i < 3; ++i) {
    if (sat[i]) result.saturated |= static_cast<std::uint8_t>(1u << i);
  }
  *frame = CanFrame{};
  frame->id = kStateBaseId + static_cast<std::uint32_t>(state.node_id);
  storeWord(word, kStateDlc, frame);
  return result;
}

DecodeResult decodeState(const CanFrame& frame, StateFrame* state) {
  DecodeResult result;
  int node_id = 0;
  result.error = checkFrame(frame, kStateBaseId, kStateDlc, &node_id);
  if (!result.ok()) return result;
  const std::uint64_t word = loadWord(frame, kStateDlc);
  StateFrame out;
  out.node_id = node_id;
  JointMeasurement& m = out.measurement;
  if (!dequantise(kStatePosition, word, &m.position_rad) ||
      !dequantise(kStateVelocity, word >> 16, &m.velocity_rad_s) ||
      !dequantise(kStateTorque, word >> 28, &m.torque_Nm)) {
    result.error = "reserved code (most negative value) in a signed field";
    return result;
  }
  out.sequence = static_cast<std::uint8_t>((word >> 40) & 0xF);
  out.command_sequence = static_cast<std::uint8_t>((word >> 44) & 0xF);
  out.status = static_cast<std::uint8_t>((word >> 48) & 0xFF);
  *state = out;
  return result;
}

bool encodeRequest(int node_id, CanFrame* frame) {
  if (!validNode(node_id)) return false;
  *frame = CanFrame{};
  frame->id = kRequestBaseId + static_cast<std::uint32_t>(node_id);
  frame->dlc = 0;
  return true;
}

DecodeResult decodeRequest(const CanFrame& frame, int* node_id) {
  DecodeResult result;
  result.error = checkFrame(frame, kRequestBaseId, 0, node_id);
  return result;
}

bool classify(const CanFrame& frame, MessageKind* kind, int* node_id) {
  if (frame.error || frame.extended) return false;
  const std::uint32_t base = frame.id & ~std::uint32_t{0xFF};
  const int node = static_cast<int>(frame.id & 0xFF);
  if (!validNode(node)) return false;
  switch (base) {
    case kCommandBaseId:
      *kind = MessageKind::kCommand;
      break;
    case kStateBaseId:
      *kind = MessageKind::kState;
      break;
    case kRequestBaseId:
      *kind = MessageKind::kRequest;
      break;
    default:
      return false;
  }
  *node_id = node;
  return true;
}

}  // namespace ferroclimb::joint_protocol

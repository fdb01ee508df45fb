#include "ferroclimb/drivers/hardpoint_codec.h"

#include <algorithm>

#include "ferroclimb/drivers/float16.h"

namespace ferroclimb::hardpoint {
namespace {

void putU16(std::uint16_t value, std::uint8_t* out) {
  out[0] = static_cast<std::uint8_t>(value & 0xFFu);
  out[1] = static_cast<std::uint8_t>(value >> 8);
}
std::uint16_t getU16(const std::uint8_t* in) {
  return static_cast<std::uint16_t>(in[0] | (static_cast<std::uint16_t>(in[1]) << 8));
}

}  // namespace

void serialize(const Command& command, std::uint8_t out[kCommandSize]) {
  out[0] = command.hardpoint_id;
  putU16(command.command, out + 1);
}

bool deserialize(const std::uint8_t* payload, std::size_t size, Command* command) {
  if (size != kCommandSize) return false;
  command->hardpoint_id = payload[0];
  command->command = getU16(payload + 1);
  return true;
}

void serialize(const Status& status, std::uint8_t out[kStatusSize]) {
  out[0] = status.hardpoint_id;
  putU16(float16FromFloat(status.payload_weight_N), out + 1);
  putU16(float16FromFloat(status.payload_weight_variance), out + 3);
  putU16(status.status, out + 5);
}

bool deserialize(const std::uint8_t* payload, std::size_t size, Status* status) {
  if (size != kStatusSize) return false;
  status->hardpoint_id = payload[0];
  status->payload_weight_N = floatFromFloat16(getU16(payload + 1));
  status->payload_weight_variance = floatFromFloat16(getU16(payload + 3));
  status->status = getU16(payload + 5);
  return true;
}

std::uint16_t statusWord(MagnetState state, int pulses) {
  std::uint16_t word = 0;
  switch (state) {
    case MagnetState::kOff:
      word = 0;
      break;
    case MagnetState::kSwitchingOn:
      word = kStatusHoldBit | kStatusSwitchingBit;
      break;
    case MagnetState::kOn:
      word = kStatusHoldBit;
      break;
    case MagnetState::kSwitchingOff:
      word = kStatusSwitchingBit;
      break;
    case MagnetState::kFault:
      word = kStatusFaultBit;
      break;
  }
  const int clamped = std::clamp(pulses, 0, 15);
  return static_cast<std::uint16_t>(word | (clamped << kStatusPulsesShift));
}

bool magnetFromStatusWord(std::uint16_t word, MagnetState* state, int* pulses) {
  if ((word & ~kStatusKnownBits) != 0) return false;
  *pulses = (word & kStatusPulsesMask) >> kStatusPulsesShift;
  const bool hold = (word & kStatusHoldBit) != 0;
  const bool switching = (word & kStatusSwitchingBit) != 0;
  if (word & kStatusFaultBit) {
    *state = MagnetState::kFault;
  } else if (switching) {
    *state = hold ? MagnetState::kSwitchingOn : MagnetState::kSwitchingOff;
  } else {
    *state = hold ? MagnetState::kOn : MagnetState::kOff;
  }
  return true;
}

bool encodeCommandFrame(const dronecan::MessageId& source, std::uint8_t transfer_id,
                        const Command& command, CanFrame* frame) {
  std::uint8_t payload[kCommandSize];
  serialize(command, payload);
  return dronecan::encodeMessageTransfer(source, transfer_id, kCommandSignature, payload,
                                         kCommandSize, frame, 1) == 1;
}

int encodeStatusFrames(const dronecan::MessageId& source, std::uint8_t transfer_id,
                       const Status& status, CanFrame* frames, int max_frames) {
  std::uint8_t payload[kStatusSize];
  serialize(status, payload);
  return dronecan::encodeMessageTransfer(source, transfer_id, kStatusSignature, payload,
                                         kStatusSize, frames, max_frames);
}

}  // namespace ferroclimb::hardpoint

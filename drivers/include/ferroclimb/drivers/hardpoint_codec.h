#pragma once
// The EPM drivers' messages: DroneCAN uavcan.equipment.hardpoint.Command (default data type id
// 1070, signature 0xA1A036268B0C3455: uint8 hardpoint_id, uint16 command; 0 releases, >= 1 holds)
// and uavcan.equipment.hardpoint.Status (1071, signature 0x624A519D42553D82: uint8 hardpoint_id,
// float16 payload_weight, float16 payload_weight_variance, uint16 status), with the meaning the
// feet's electronics give the status word (docs/DRIVERS.md). Pure and non-allocating.

#include <cstddef>
#include <cstdint>

#include "ferroclimb/drivers/can_frame.h"
#include "ferroclimb/drivers/dronecan_transfer.h"
#include "ferroclimb/drivers/hardware_interface.h"

namespace ferroclimb::hardpoint {

constexpr std::uint16_t kCommandDataTypeId = 1070;
constexpr std::uint64_t kCommandSignature = 0xA1A036268B0C3455ull;
constexpr std::size_t kCommandSize = 3;  ///< bytes: 24 bits
constexpr std::uint16_t kStatusDataTypeId = 1071;
constexpr std::uint64_t kStatusSignature = 0x624A519D42553D82ull;
constexpr std::size_t kStatusSize = 7;  ///< bytes: 56 bits, so a single-frame transfer

constexpr std::uint16_t kRelease = 0;
constexpr std::uint16_t kHold = 1;

struct Command {
  std::uint8_t hardpoint_id = 0;
  std::uint16_t command = kRelease;
};

struct Status {
  std::uint8_t hardpoint_id = 0;
  float payload_weight_N = 0.0f;  ///< NaN if unknown (the EPM cannot weigh)
  float payload_weight_variance = 0.0f;
  std::uint16_t status = 0;
};

/// Byte layout of the DSDL (fields byte aligned, little endian).
void serialize(const Command& command, std::uint8_t out[kCommandSize]);
bool deserialize(const std::uint8_t* payload, std::size_t size, Command* command);
void serialize(const Status& status, std::uint8_t out[kStatusSize]);
bool deserialize(const std::uint8_t* payload, std::size_t size, Status* status);

/// The status word of the feet's electronics: 0 = released, as in the DSDL, and bits for what
/// the stock message cannot say. Bit 0: magnetised or magnetising; bit 1: a switching cycle runs;
/// bits 2-5: completed magnetisation pulses since the last release (saturating at 15);
/// bit 15: the last switch failed.
constexpr std::uint16_t kStatusHoldBit = 1u << 0;
constexpr std::uint16_t kStatusSwitchingBit = 1u << 1;
constexpr int kStatusPulsesShift = 2;
constexpr std::uint16_t kStatusPulsesMask = 0xFu << kStatusPulsesShift;
constexpr std::uint16_t kStatusFaultBit = 1u << 15;
constexpr std::uint16_t kStatusKnownBits =
    kStatusHoldBit | kStatusSwitchingBit | kStatusPulsesMask | kStatusFaultBit;

std::uint16_t statusWord(MagnetState state, int pulses);
/// Reads a status word; false if it sets bits outside kStatusKnownBits.
bool magnetFromStatusWord(std::uint16_t word, MagnetState* state, int* pulses);

/// A Command as one frame from `source`.
bool encodeCommandFrame(const dronecan::MessageId& source, std::uint8_t transfer_id,
                        const Command& command, CanFrame* frame);
/// A Status as its frame(s); returns the number of frames (1), 0 on a bad id field.
int encodeStatusFrames(const dronecan::MessageId& source, std::uint8_t transfer_id,
                       const Status& status, CanFrame* frames, int max_frames);

}  // namespace ferroclimb::hardpoint

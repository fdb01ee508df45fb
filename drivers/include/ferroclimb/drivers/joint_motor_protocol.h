#pragma once
// The joint-motor CAN protocol of ferroclimb (docs/DRIVERS.md): the motor controllers' own protocol
// is proprietary, so the drivers speak this one, and a motor controller (or the firmware bridge in
// front of it) answers it. Standard 11-bit identifiers, fixed-point fields packed little-endian:
//
//   command  0x100 + node, 8 bytes: position, velocity, feed-forward torque, kp, kd, sequence
//   state    0x200 + node, 7 bytes: position, velocity, torque estimate, sequences, status bits
//   request  0x300 + node, 0 bytes: answer with a state frame, change nothing
//
// Encoding and decoding are pure functions; they never allocate and never throw. Decoders reject a
// malformed frame with a reason (a static string).

#include <cstdint>

#include "ferroclimb/drivers/can_frame.h"
#include "ferroclimb/drivers/hardware_interface.h"

namespace ferroclimb::joint_protocol {

constexpr std::uint32_t kCommandBaseId = 0x100;
constexpr std::uint32_t kStateBaseId = 0x200;
constexpr std::uint32_t kRequestBaseId = 0x300;
constexpr int kMinNodeId = 1;
constexpr int kMaxNodeId = 127;
constexpr int kCommandDlc = 8;
constexpr int kStateDlc = 7;
constexpr int kSequenceModulo = 16;  ///< 4-bit sequence counters

/// One fixed-point field: value = code * step_, code a `bits`-wide integer (two's complement if
/// signed). Values beyond the code range saturate to its ends.
struct FieldScale {
  double step;
  int bits;
  bool is_signed;
  double max() const;  ///< largest representable value
  double min() const;  ///< smallest representable value (0 for unsigned fields)
};

// Command fields (bit offset in the little-endian 64-bit payload).
constexpr FieldScale kCommandPosition{1e-4, 16, true};  ///< rad, bits 0-15: ±3.2767 rad
constexpr FieldScale kCommandVelocity{0.01, 12, true};  ///< rad/s, bits 16-27: ±20.47 rad/s
constexpr FieldScale kCommandTorque{0.02, 12, true};    ///< N·m, bits 28-39: ±40.94 N·m
constexpr FieldScale kCommandKp{0.5, 10, false};        ///< N·m/rad, bits 40-49: 0..511.5
constexpr FieldScale kCommandKd{0.01, 10, false};       ///< N·m·s/rad, bits 50-59: 0..10.23
// bits 60-63: command sequence.

// State fields.
constexpr FieldScale kStatePosition{1e-4, 16, true};  ///< rad, bits 0-15
constexpr FieldScale kStateVelocity{0.01, 12, true};  ///< rad/s, bits 16-27
constexpr FieldScale kStateTorque{0.02, 12, true};    ///< N·m, bits 28-39
// bits 40-43: state sequence (the motor's own counter, +1 per state frame),
// bits 44-47: sequence of the last command the motor received, bits 48-55: status bits.

/// Status bits of a state frame.
enum StatusBit : std::uint8_t {
  kEnabled = 1u << 0,          ///< a command has been received since power-up; the PID loop runs
  kWatchdogHold = 1u << 1,     ///< no command within the watchdog timeout: holding position
  kCommandGap = 1u << 2,       ///< the command sequence skipped since the previous state frame
  kTorqueLimited = 1u << 3,    ///< the PID output was clamped to the peak torque
  kOverTemperature = 1u << 4,  ///< error
  kOverCurrent = 1u << 5,      ///< error
  kUnderVoltage = 1u << 6,     ///< error
  kEncoderFault = 1u << 7,     ///< error
};
constexpr std::uint8_t kErrorBits = kOverTemperature | kOverCurrent | kUnderVoltage | kEncoderFault;

/// Which command fields an encoder saturated (bit set = the value was outside the field's range
/// and was sent as the nearest end of it).
enum SaturatedField : std::uint8_t {
  kPositionSaturated = 1u << 0,
  kVelocitySaturated = 1u << 1,
  kTorqueSaturated = 1u << 2,
  kKpSaturated = 1u << 3,
  kKdSaturated = 1u << 4,
};

struct CommandFrame {
  int node_id = kMinNodeId;
  std::uint8_t sequence = 0;  ///< 0..15
  JointCommand command;
};

struct StateFrame {
  int node_id = kMinNodeId;
  std::uint8_t sequence = 0;          ///< 0..15
  std::uint8_t command_sequence = 0;  ///< 0..15
  std::uint8_t status = 0;            ///< StatusBit
  JointMeasurement measurement;
};

/// Result of an encoder: `error` is null on success, else why nothing was encoded.
struct EncodeResult {
  const char* error = nullptr;
  std::uint8_t saturated = 0;  ///< SaturatedField bits
  bool ok() const { return error == nullptr; }
};

/// Result of a decoder: `error` is null on success, else why the frame was rejected.
struct DecodeResult {
  const char* error = nullptr;
  bool ok() const { return error == nullptr; }
};

/// Encodes a command. Rejects a node id outside 1..127, a sequence above 15 and non-finite values;
/// saturates finite values outside a field's range and reports which.
EncodeResult encodeCommand(const CommandFrame& command, CanFrame* frame);
DecodeResult decodeCommand(const CanFrame& frame, CommandFrame* command);

/// Encodes a state; same rules as encodeCommand (saturated bits name position, velocity, torque).
EncodeResult encodeState(const StateFrame& state, CanFrame* frame);
DecodeResult decodeState(const CanFrame& frame, StateFrame* state);

/// The state request frame for `node_id` (1..127; returns false otherwise).
bool encodeRequest(int node_id, CanFrame* frame);
DecodeResult decodeRequest(const CanFrame& frame, int* node_id);

/// Which message a standard frame identifier is, and for which node; false if none of ours.
enum class MessageKind : std::uint8_t { kCommand, kState, kRequest };
bool classify(const CanFrame& frame, MessageKind* kind, int* node_id);

}  // namespace ferroclimb::joint_protocol

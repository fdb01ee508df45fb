#pragma once
// DroneCAN (UAVCAN v0) message framing on CAN 2.0B: the 29-bit identifier (priority, message data
// type id, source node id), the tail byte (start/end/toggle bits, 5-bit transfer id), the transfer
// CRC (CRC-16-CCITT seeded with the data type signature) and the split of a transfer into frames;
// TransferReassembler puts one source's frames back together. Pure and non-allocating.

#include <array>
#include <cstddef>
#include <cstdint>

#include "ferroclimb/drivers/can_frame.h"

namespace ferroclimb::dronecan {

constexpr int kMaxPriority = 31;  ///< 5 bits, 0 = highest
constexpr int kMinNodeId = 1;     ///< 0 is anonymous
constexpr int kMaxNodeId = 127;   ///< 7 bits
constexpr int kTransferIdModulo = 32;
constexpr int kMaxFramePayload = 7;  ///< data bytes before the tail byte

/// The identifier fields of a message frame (not a service frame, not anonymous).
struct MessageId {
  int priority = 16;
  std::uint16_t data_type_id = 0;
  int source_node_id = kMinNodeId;
};

/// Bits 28-24 priority, 23-8 data type id, 7 = 0 (message), 6-0 source node id. Returns false and
/// leaves *id alone if a field is out of range.
bool encodeMessageId(const MessageId& message, std::uint32_t* id);
/// Parses a message frame identifier; false for service frames and anonymous (node 0) frames.
bool decodeMessageId(std::uint32_t id, MessageId* message);

struct TailByte {
  bool start = true;
  bool end = true;
  bool toggle = false;
  std::uint8_t transfer_id = 0;  ///< 0..31
};
std::uint8_t encodeTail(const TailByte& tail);
TailByte decodeTail(std::uint8_t byte);

/// CRC-16-CCITT-FALSE (polynomial 0x1021, initial value 0xFFFF, no reflection, no final XOR),
/// continued from `crc`.
std::uint16_t crc16(const std::uint8_t* data, std::size_t size, std::uint16_t crc = 0xFFFF);
/// The transfer CRC of a multi-frame transfer: crc16 over the data type signature (8 bytes, little
/// endian), then the payload.
std::uint16_t transferCrc(std::uint64_t data_type_signature, const std::uint8_t* payload,
                          std::size_t size);

/// Frames needed for a payload of `size` bytes: 1 up to 7 bytes, else ceil((size + 2) / 7).
int framesForPayload(std::size_t size);

/// Splits one message transfer into frames: a single frame for up to 7 bytes; otherwise the first
/// frame starts with the transfer CRC (little endian) and the toggle bit alternates from 0.
/// Returns the number of frames written, 0 if an id field is out of range, `transfer_id` > 31 or
/// more than `max_frames` frames would be needed.
int encodeMessageTransfer(const MessageId& message, std::uint8_t transfer_id,
                          std::uint64_t data_type_signature, const std::uint8_t* payload,
                          std::size_t size, CanFrame* frames, int max_frames);

/// Reassembles the transfers of one data type from one source node. Feed it that source's frames
/// in arrival order; it reports each complete payload (CRC checked for multi-frame transfers) and
/// rejects inconsistent frames with a reason.
class TransferReassembler {
 public:
  static constexpr std::size_t kCapacity = 256;  ///< largest payload it reassembles, bytes

  enum class Result : std::uint8_t { kIncomplete, kComplete, kRejected };

  /// A reassembler that accepts nothing (source node 0); assign a configured one.
  TransferReassembler() : TransferReassembler(0, 0, 0) {}
  TransferReassembler(std::uint16_t data_type_id, std::uint64_t data_type_signature,
                      int source_node_id);

  /// Takes one frame. Frames of another data type or source are rejected ("not this session").
  Result accept(const CanFrame& frame);
  /// After kComplete: the payload and its transfer id; valid until the next accept().
  const std::uint8_t* payload() const { return buffer_.data(); }
  std::size_t size() const { return size_; }
  std::uint8_t transferId() const { return transfer_id_; }
  /// After kRejected: why.
  const char* error() const { return error_; }

 private:
  Result reject(const char* why);

  std::uint16_t data_type_id_;
  std::uint64_t signature_;
  int source_node_id_;
  std::array<std::uint8_t, kCapacity + 2> buffer_{};
  std::size_t size_ = 0;
  bool in_progress_ = false;
  bool expected_toggle_ = false;
  std::uint8_t transfer_id_ = 0;
  const char* error_ = nullptr;
};

}  // namespace ferroclimb::dronecan

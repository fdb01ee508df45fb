#include "ferroclimb/drivers/dronecan_transfer.h"

#include <algorithm>
#include <cstring>

namespace ferroclimb::dronecan {

bool encodeMessageId(const MessageId& message, std::uint32_t* id) {
  if (message.priority < 0 || message.priority > kMaxPriority ||
      message.source_node_id < kMinNodeId || message.source_node_id > kMaxNodeId) {
    return false;
  }
  *id = (static_cast<std::uint32_t>(message.priority) << 24) |
        (static_cast<std::uint32_t>(message.data_type_id) << 8) |
        static_cast<std::uint32_t>(message.source_node_id);
  return true;
}

bool decodeMessageId(std::uint32_t id, MessageId* message) {
  if (id > kCanExtendedIdMask) return false;
  if ((id & 0x80u) != 0) return false;  // service frame
  const int source = static_cast<int>(id & 0x7Fu);
  if (source == 0) return false;  // anonymous message
  message->priority = static_cast<int>((id >> 24) & 0x1Fu);
  message->data_type_id = static_cast<std::uint16_t>((id >> 8) & 0xFFFFu);
  message->source_node_id = source;
  return true;
}

std::uint8_t encodeTail(const TailByte& tail) {
  return static_cast<std::uint8_t>((tail.start ? 0x80u : 0u) | (tail.end ? 0x40u : 0u) |
                                   (tail.toggle ? 0x20u : 0u) | (tail.transfer_id & 0x1Fu));
}

TailByte decodeTail(std::uint8_t byte) {
  TailByte tail;
  tail.start = (byte & 0x80u) != 0;
  tail.end = (byte & 0x40u) != 0;
  tail.toggle = (byte & 0x20u) != 0;
  tail.transfer_id = static_cast<std::uint8_t>(byte & 0x1Fu);
  return tail;
}

std::uint16_t crc16(const std::uint8_t* data, std::size_t size, std::uint16_t crc) {
  for (std::size_t i = 0; i < size; ++i) {
    crc = static_cast<std::uint16_t>(crc ^ (static_cast<std::uint16_t>(data[i]) << 8));
    for (int bit = 0; bit < 8; ++bit) {
      crc = (crc & 0x8000u) ? static_cast<std::uint16_t>((crc << 1) ^ 0x1021u)
                            : static_cast<std::uint16_t>(crc << 1);
    }
  }
  return crc;
}

std::uint16_t transferCrc(std::uint64_t data_type_signature, const std::uint8_t* payload,
                          std::size_t size) {
  std::uint8_t signature[8];
  for (int i = 0; i < 8; ++i)
    signature[i] = static_cast<std::uint8_t>(data_type_signature >> (8 * i));
  return crc16(payload, size, crc16(signature, sizeof(signature)));
}

int framesForPayload(std::size_t size) {
  if (size <= static_cast<std::size_t>(kMaxFramePayload)) return 1;
  return static_cast<int>((size + 2 + kMaxFramePayload - 1) / kMaxFramePayload);
}

int encodeMessageTransfer(const MessageId& message, std::uint8_t transfer_id,
                          std::uint64_t data_type_signature, const std::uint8_t* payload,
                          std::size_t size, CanFrame* frames, int max_frames) {
  std::uint32_t id = 0;
  if (!encodeMessageId(message, &id) || transfer_id >= kTransferIdModulo) return 0;
  const int count = framesForPayload(size);
  if (count > max_frames) return 0;
  auto frameAt = [&](int index) -> CanFrame& {
    CanFrame& frame = frames[index];
    frame = CanFrame{};
    frame.id = id;
    frame.extended = true;
    return frame;
  };
  if (count == 1) {
    CanFrame& frame = frameAt(0);
    if (size > 0) std::memcpy(frame.data.data(), payload, size);
    frame.data[size] = encodeTail(TailByte{true, true, false, transfer_id});
    frame.dlc = static_cast<std::uint8_t>(size + 1);
    return 1;
  }
  // Multi-frame: the byte stream is CRC (low byte first) followed by the payload.
  const std::uint16_t crc = transferCrc(data_type_signature, payload, size);
  const std::size_t stream_size = size + 2;
  auto streamByte = [&](std::size_t i) -> std::uint8_t {
    if (i == 0) return static_cast<std::uint8_t>(crc & 0xFFu);
    if (i == 1) return static_cast<std::uint8_t>(crc >> 8);
    return payload[i - 2];
  };
  std::size_t offset = 0;
  for (int index = 0; index < count; ++index) {
    CanFrame& frame = frameAt(index);
    const std::size_t chunk = std::min<std::size_t>(kMaxFramePayload, stream_size - offset);
    for (std::size_t i = 0; i < chunk; ++i) frame.data[i] = streamByte(offset + i);
    offset += chunk;
    frame.data[chunk] =
        encodeTail(TailByte{index == 0, index == count - 1, (index % 2) == 1, transfer_id});
    frame.dlc = static_cast<std::uint8_t>(chunk + 1);
  }
  return count;
}

TransferReassembler::TransferReassembler(std::uint16_t data_type_id,
                                         std::uint64_t data_type_signature, int source_node_id)
    : data_type_id_(data_type_id),
      signature_(data_type_signature),
      source_node_id_(source_node_id) {}

TransferReassembler::Result TransferReassembler::reject(const char* why) {
  error_ = why;
  in_progress_ = false;
  size_ = 0;
  return Result::kRejected;
}

TransferReassembler::Result TransferReassembler::accept(const CanFrame& frame) {
  MessageId message;
  if (frame.error || !frame.extended || frame.remote || !decodeMessageId(frame.id, &message) ||
      message.data_type_id != data_type_id_ || message.source_node_id != source_node_id_) {
    error_ = "not this session (data type or source node differ, or not a message frame)";
    return Result::kRejected;  // leaves a transfer in progress alone
  }
  if (frame.dlc < 1 || frame.dlc > kCanMaxDataBytes) return reject("no tail byte (DLC 0)");
  const TailByte tail = decodeTail(frame.data[frame.dlc - 1]);
  const std::size_t chunk = static_cast<std::size_t>(frame.dlc - 1);
  if (tail.start) {
    if (tail.toggle) return reject("first frame of a transfer with the toggle bit set");
    if (tail.end) {  // single-frame transfer
      std::memcpy(buffer_.data(), frame.data.data(), chunk);
      size_ = chunk;
      transfer_id_ = tail.transfer_id;
      in_progress_ = false;
      error_ = nullptr;
      return Result::kComplete;
    }
    if (chunk < 3) return reject("first frame of a multi-frame transfer shorter than CRC + 1 byte");
    std::memcpy(buffer_.data(), frame.data.data(), chunk);
    size_ = chunk;
    transfer_id_ = tail.transfer_id;
    in_progress_ = true;
    expected_toggle_ = true;
    error_ = nullptr;
    return Result::kIncomplete;
  }
  if (!in_progress_) return reject("continuation frame without a start frame");
  if (tail.transfer_id != transfer_id_) return reject("transfer id changed within a transfer");
  if (tail.toggle != expected_toggle_) return reject("toggle bit out of order (frame lost)");
  if (chunk == 0) return reject("continuation frame without data");
  if (size_ + chunk > buffer_.size()) return reject("transfer longer than the reassembly buffer");
  std::memcpy(buffer_.data() + size_, frame.data.data(), chunk);
  size_ += chunk;
  expected_toggle_ = !expected_toggle_;
  if (!tail.end) return Result::kIncomplete;
  in_progress_ = false;
  const std::uint16_t received = static_cast<std::uint16_t>(buffer_[0] | (buffer_[1] << 8));
  const std::size_t payload_size = size_ - 2;
  std::memmove(buffer_.data(), buffer_.data() + 2, payload_size);
  size_ = payload_size;
  if (received != transferCrc(signature_, buffer_.data(), size_)) {
    return reject("transfer CRC mismatch");
  }
  error_ = nullptr;
  return Result::kComplete;
}

}  // namespace ferroclimb::dronecan

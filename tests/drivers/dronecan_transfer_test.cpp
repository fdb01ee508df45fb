#include "ferroclimb/drivers/dronecan_transfer.h"

#include <gtest/gtest.h>

#include <random>
#include <string>
#include <vector>

namespace ferroclimb::dronecan {
namespace {

std::vector<CanFrame> encode(const std::vector<std::uint8_t>& payload, std::uint8_t transfer_id,
                             std::uint64_t signature, MessageId id = {16, 1071, 20}) {
  std::vector<CanFrame> frames(64);
  const int count = encodeMessageTransfer(id, transfer_id, signature, payload.data(),
                                          payload.size(), frames.data(), 64);
  frames.resize(static_cast<std::size_t>(count));
  return frames;
}

TEST(DroneCanTransfer, Crc16IsCcittFalse) {
  const std::string check = "123456789";
  EXPECT_EQ(crc16(reinterpret_cast<const std::uint8_t*>(check.data()), check.size()), 0x29B1);
  EXPECT_EQ(crc16(nullptr, 0), 0xFFFF);
}

// Published values of the CRC over the data type signature alone (libcanard's tests of the seed
// of the transfer CRC): the signature enters little-endian first.
TEST(DroneCanTransfer, TransferCrcSeedMatchesPublishedSignatureVectors) {
  EXPECT_EQ(transferCrc(0xA1A036268B0C3455ull, nullptr, 0), 0x3004);  // hardpoint.Command
  EXPECT_EQ(transferCrc(0x624A519D42553D82ull, nullptr, 0), 0xAEE4);  // hardpoint.Status
}

TEST(DroneCanTransfer, MessageIdHasTheSpecifiedBitLayout) {
  std::uint32_t id = 0;
  ASSERT_TRUE(encodeMessageId(MessageId{16, 1070, 10}, &id));
  EXPECT_EQ(id, (16u << 24) | (1070u << 8) | 10u);
  EXPECT_EQ(id & 0x80u, 0u);  // message, not service
  EXPECT_LE(id, kCanExtendedIdMask);
  MessageId back;
  ASSERT_TRUE(decodeMessageId(id, &back));
  EXPECT_EQ(back.priority, 16);
  EXPECT_EQ(back.data_type_id, 1070);
  EXPECT_EQ(back.source_node_id, 10);

  EXPECT_FALSE(encodeMessageId(MessageId{32, 1070, 10}, &id));
  EXPECT_FALSE(encodeMessageId(MessageId{16, 1070, 0}, &id));
  EXPECT_FALSE(encodeMessageId(MessageId{16, 1070, 128}, &id));
  EXPECT_FALSE(decodeMessageId((16u << 24) | 0x80u | 10u, &back));   // service frame
  EXPECT_FALSE(decodeMessageId((16u << 24) | (1070u << 8), &back));  // anonymous

  std::mt19937 rng(3);
  for (int i = 0; i < 10000; ++i) {
    const MessageId in{static_cast<int>(rng() % 32), static_cast<std::uint16_t>(rng()),
                       static_cast<int>(1 + rng() % 127)};
    ASSERT_TRUE(encodeMessageId(in, &id));
    ASSERT_TRUE(decodeMessageId(id, &back));
    EXPECT_EQ(back.priority, in.priority);
    EXPECT_EQ(back.data_type_id, in.data_type_id);
    EXPECT_EQ(back.source_node_id, in.source_node_id);
  }
}

TEST(DroneCanTransfer, TailByteRoundTripsEveryValue) {
  for (int byte = 0; byte < 256; ++byte) {
    EXPECT_EQ(encodeTail(decodeTail(static_cast<std::uint8_t>(byte))), byte);
  }
  EXPECT_EQ(encodeTail(TailByte{true, true, false, 5}), 0xC5);
  EXPECT_EQ(encodeTail(TailByte{false, false, true, 31}), 0x3F);
}

TEST(DroneCanTransfer, ShortPayloadIsOneFrameWithTailAndNoCrc) {
  const std::vector<CanFrame> frames =
      encode({0x02, 0x01, 0x00}, 5, 0xA1A036268B0C3455ull, MessageId{8, 1070, 10});
  ASSERT_EQ(frames.size(), 1u);
  const CanFrame& f = frames[0];
  EXPECT_TRUE(f.extended);
  EXPECT_EQ(f.id, (8u << 24) | (1070u << 8) | 10u);
  ASSERT_EQ(f.dlc, 4);
  EXPECT_EQ(f.data[0], 0x02);
  EXPECT_EQ(f.data[1], 0x01);
  EXPECT_EQ(f.data[2], 0x00);
  EXPECT_EQ(f.data[3], 0xC5);  // start, end, toggle 0, transfer id 5
}

TEST(DroneCanTransfer, LongPayloadIsSplitWithCrcFirstAndAlternatingToggle) {
  std::vector<std::uint8_t> payload(20);
  for (std::size_t i = 0; i < payload.size(); ++i) payload[i] = static_cast<std::uint8_t>(i + 1);
  const std::uint64_t signature = 0x624A519D42553D82ull;
  const std::vector<CanFrame> frames = encode(payload, 9, signature);
  ASSERT_EQ(frames.size(), 4u);  // 22 bytes of CRC + payload in 7-byte pieces: 7, 7, 7, 1
  EXPECT_EQ(framesForPayload(20), 4);
  EXPECT_EQ(framesForPayload(19), 3);
  EXPECT_EQ(framesForPayload(7), 1);
  EXPECT_EQ(framesForPayload(8), 2);
  const std::uint16_t crc = transferCrc(signature, payload.data(), payload.size());
  EXPECT_EQ(frames[0].data[0], crc & 0xFF);
  EXPECT_EQ(frames[0].data[1], crc >> 8);
  EXPECT_EQ(frames[0].data[2], 1);
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const TailByte tail = decodeTail(frames[i].data[frames[i].dlc - 1]);
    EXPECT_EQ(tail.start, i == 0);
    EXPECT_EQ(tail.end, i == frames.size() - 1);
    EXPECT_EQ(tail.toggle, i % 2 == 1);
    EXPECT_EQ(tail.transfer_id, 9);
  }
  EXPECT_EQ(frames[0].dlc, 8);
  EXPECT_EQ(frames[1].dlc, 8);
  EXPECT_EQ(frames[2].dlc, 8);
  EXPECT_EQ(frames[3].dlc, 2);
  EXPECT_EQ(frames[3].data[0], 20);
}

TEST(DroneCanTransfer, RandomPayloadsReassembleExactly) {
  std::mt19937 rng(5);
  const std::uint64_t signature = 0x0123456789ABCDEFull;
  TransferReassembler reassembler(1071, signature, 20);
  for (int i = 0; i < 3000; ++i) {
    std::vector<std::uint8_t> payload(rng() % (TransferReassembler::kCapacity + 1));
    for (auto& b : payload) b = static_cast<std::uint8_t>(rng());
    const std::uint8_t transfer_id = static_cast<std::uint8_t>(i % 32);
    const std::vector<CanFrame> frames = encode(payload, transfer_id, signature);
    ASSERT_EQ(static_cast<int>(frames.size()), framesForPayload(payload.size()));
    for (std::size_t f = 0; f < frames.size(); ++f) {
      const auto result = reassembler.accept(frames[f]);
      if (f + 1 < frames.size()) {
        ASSERT_EQ(result, TransferReassembler::Result::kIncomplete) << reassembler.error();
      } else {
        ASSERT_EQ(result, TransferReassembler::Result::kComplete) << reassembler.error();
      }
    }
    ASSERT_EQ(reassembler.size(), payload.size());
    EXPECT_EQ(std::vector<std::uint8_t>(reassembler.payload(),
                                        reassembler.payload() + reassembler.size()),
              payload);
    EXPECT_EQ(reassembler.transferId(), transfer_id);
  }
}

TEST(DroneCanTransfer, TooManyFramesOrBadFieldsEncodeNothing) {
  std::vector<std::uint8_t> payload(30);
  CanFrame frames[4];
  EXPECT_EQ(encodeMessageTransfer(MessageId{}, 0, 0, payload.data(), payload.size(), frames, 4), 0);
  EXPECT_EQ(encodeMessageTransfer(MessageId{}, 32, 0, payload.data(), 3, frames, 4), 0);
  EXPECT_EQ(encodeMessageTransfer(MessageId{40, 1, 1}, 0, 0, payload.data(), 3, frames, 4), 0);
}

TEST(DroneCanTransfer, ReassemblerRejectsLostCorruptedAndForeignFrames) {
  std::vector<std::uint8_t> payload(30, 0xAB);
  const std::uint64_t signature = 0x624A519D42553D82ull;
  const std::vector<CanFrame> frames = encode(payload, 3, signature);
  ASSERT_EQ(frames.size(), 5u);

  TransferReassembler lost(1071, signature, 20);
  EXPECT_EQ(lost.accept(frames[0]), TransferReassembler::Result::kIncomplete);
  EXPECT_EQ(lost.accept(frames[2]), TransferReassembler::Result::kRejected);
  EXPECT_STREQ(lost.error(), "toggle bit out of order (frame lost)");
  EXPECT_EQ(lost.accept(frames[3]), TransferReassembler::Result::kRejected);
  EXPECT_STREQ(lost.error(), "continuation frame without a start frame");

  TransferReassembler corrupt(1071, signature, 20);
  std::vector<CanFrame> bad = frames;
  bad[1].data[2] ^= 0x10;
  for (std::size_t i = 0; i + 1 < bad.size(); ++i) corrupt.accept(bad[i]);
  EXPECT_EQ(corrupt.accept(bad.back()), TransferReassembler::Result::kRejected);
  EXPECT_STREQ(corrupt.error(), "transfer CRC mismatch");

  TransferReassembler wrong_signature(1071, signature ^ 1, 20);
  for (std::size_t i = 0; i + 1 < frames.size(); ++i) wrong_signature.accept(frames[i]);
  EXPECT_EQ(wrong_signature.accept(frames.back()), TransferReassembler::Result::kRejected);

  TransferReassembler other_node(1071, signature, 21);
  EXPECT_EQ(other_node.accept(frames[0]), TransferReassembler::Result::kRejected);
  TransferReassembler other_type(1070, signature, 20);
  EXPECT_EQ(other_type.accept(frames[0]), TransferReassembler::Result::kRejected);

  TransferReassembler mixed(1071, signature, 20);
  const std::vector<CanFrame> next = encode(payload, 4, signature);
  mixed.accept(frames[0]);
  EXPECT_EQ(mixed.accept(next[1]), TransferReassembler::Result::kRejected);
  EXPECT_STREQ(mixed.error(), "transfer id changed within a transfer");

  // A new start frame abandons a transfer that lost its end.
  TransferReassembler restart(1071, signature, 20);
  restart.accept(frames[0]);
  restart.accept(frames[1]);
  for (std::size_t i = 0; i < next.size(); ++i) restart.accept(next[i]);
  EXPECT_EQ(restart.size(), payload.size());
  EXPECT_EQ(restart.transferId(), 4);
}

TEST(DroneCanTransfer, RandomFramesNeverCrashTheReassembler) {
  std::mt19937 rng(17);
  TransferReassembler reassembler(1071, 0x624A519D42553D82ull, 20);
  int completed = 0;
  for (int i = 0; i < 300000; ++i) {
    CanFrame frame;
    frame.extended = (rng() % 8) != 0;
    frame.id = (static_cast<std::uint32_t>(rng() % 32) << 24) | (1071u << 8) | 20u;
    if (rng() % 4 == 0) frame.id = static_cast<std::uint32_t>(rng()) & 0x1FFFFFFFu;
    frame.dlc = static_cast<std::uint8_t>(rng() % 10);
    for (auto& b : frame.data) b = static_cast<std::uint8_t>(rng());
    if (reassembler.accept(frame) == TransferReassembler::Result::kComplete) {
      ++completed;
      ASSERT_LE(reassembler.size(), TransferReassembler::kCapacity);
    }
  }
  EXPECT_GT(completed, 0);
}

}  // namespace
}  // namespace ferroclimb::dronecan

#include "ferroclimb/drivers/hardpoint_codec.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>

#include "ferroclimb/core/robot_model.h"
#include "ferroclimb/drivers/float16.h"

namespace ferroclimb {
namespace {

TEST(Float16, EveryNonNanCodeRoundTrips) {
  for (int code = 0; code < 65536; ++code) {
    const std::uint16_t bits = static_cast<std::uint16_t>(code);
    const float value = floatFromFloat16(bits);
    if (std::isnan(value)) {
      EXPECT_EQ(bits & 0x7C00, 0x7C00);
      EXPECT_NE(bits & 0x03FF, 0);
      EXPECT_TRUE(std::isnan(floatFromFloat16(float16FromFloat(value))));
      continue;
    }
    EXPECT_EQ(float16FromFloat(value), bits) << "code " << code;
  }
}

TEST(Float16, KnownValues) {
  EXPECT_EQ(float16FromFloat(1.0f), 0x3C00);
  EXPECT_EQ(float16FromFloat(-2.0f), 0xC000);
  EXPECT_EQ(float16FromFloat(65504.0f), 0x7BFF);
  EXPECT_EQ(float16FromFloat(1e6f), 0x7C00);  // overflow to infinity
  EXPECT_EQ(float16FromFloat(-1e6f), 0xFC00);
  EXPECT_EQ(float16FromFloat(std::ldexp(1.0f, -24)), 0x0001);  // smallest subnormal
  EXPECT_EQ(float16FromFloat(std::ldexp(1.0f, -26)), 0x0000);  // rounds to zero
  EXPECT_EQ(float16FromFloat(-0.0f), 0x8000);
  EXPECT_EQ(floatFromFloat16(0x3555), 0.333251953125f);
}

// The conversion picks the nearest binary16 value, ties to the even code.
TEST(Float16, RoundsToNearestEven) {
  std::mt19937 rng(23);
  std::uniform_real_distribution<float> exponent(-26.0f, 16.5f);
  for (int i = 0; i < 20000; ++i) {
    const float x = (rng() % 2 ? -1.0f : 1.0f) * std::exp2(exponent(rng));
    const std::uint16_t h = float16FromFloat(x);
    const float hv = floatFromFloat16(h);
    if (std::isinf(hv)) {
      EXPECT_GE(std::abs(x), 65520.0f);
      continue;
    }
    // Neighbours of h: no other code is closer.
    for (int d : {-1, 1}) {
      const std::uint16_t n = static_cast<std::uint16_t>(h + d);
      const float nv = floatFromFloat16(n);
      if (std::isnan(nv) || std::isinf(nv) || (n & 0x7FFF) == 0x7FFF) continue;
      if ((n ^ h) & 0x8000) continue;  // crossed the sign
      const double dh = std::abs(static_cast<double>(hv) - x);
      const double dn = std::abs(static_cast<double>(nv) - x);
      EXPECT_TRUE(dh < dn || (dh == dn && (h & 1) == 0)) << x;
    }
  }
}

TEST(HardpointCodec, DataTypesMatchTheRobotConfiguration) {
  const RobotModel robot = RobotModel::load(FERROCLIMB_SOURCE_DIR "/config/magnecko.yaml");
  EXPECT_EQ(robot.magnet().dronecan_command_id, hardpoint::kCommandDataTypeId);
  EXPECT_EQ(robot.magnet().dronecan_status_id, hardpoint::kStatusDataTypeId);
}

TEST(HardpointCodec, CommandLayoutIsIdThenLittleEndianCommand) {
  std::uint8_t bytes[hardpoint::kCommandSize];
  hardpoint::serialize(hardpoint::Command{3, 0x1234}, bytes);
  EXPECT_EQ(bytes[0], 3);
  EXPECT_EQ(bytes[1], 0x34);
  EXPECT_EQ(bytes[2], 0x12);
  hardpoint::Command back;
  ASSERT_TRUE(hardpoint::deserialize(bytes, 3, &back));
  EXPECT_EQ(back.hardpoint_id, 3);
  EXPECT_EQ(back.command, 0x1234);
  EXPECT_FALSE(hardpoint::deserialize(bytes, 2, &back));
  EXPECT_FALSE(hardpoint::deserialize(bytes, 4, &back));
}

TEST(HardpointCodec, StatusLayoutAndRoundTrip) {
  hardpoint::Status status;
  status.hardpoint_id = 2;
  status.payload_weight_N = 1.0f;
  status.payload_weight_variance = -2.0f;
  status.status = 0x8005;
  std::uint8_t bytes[hardpoint::kStatusSize];
  hardpoint::serialize(status, bytes);
  const std::uint8_t expected[] = {0x02, 0x00, 0x3C, 0x00, 0xC0, 0x05, 0x80};
  EXPECT_EQ(std::memcmp(bytes, expected, sizeof(expected)), 0);

  std::mt19937 rng(29);
  for (int i = 0; i < 5000; ++i) {
    hardpoint::Status in;
    in.hardpoint_id = static_cast<std::uint8_t>(rng());
    in.payload_weight_N = floatFromFloat16(static_cast<std::uint16_t>(rng() & 0x7BFF));
    in.payload_weight_variance = floatFromFloat16(static_cast<std::uint16_t>(rng() & 0x7BFF));
    in.status = static_cast<std::uint16_t>(rng());
    hardpoint::serialize(in, bytes);
    hardpoint::Status out;
    ASSERT_TRUE(hardpoint::deserialize(bytes, sizeof(bytes), &out));
    EXPECT_EQ(out.hardpoint_id, in.hardpoint_id);
    EXPECT_EQ(out.payload_weight_N, in.payload_weight_N);
    EXPECT_EQ(out.payload_weight_variance, in.payload_weight_variance);
    EXPECT_EQ(out.status, in.status);
  }
}

TEST(HardpointCodec, StatusIsASingleFrameTransfer) {
  hardpoint::Status status;
  status.payload_weight_N = std::numeric_limits<float>::quiet_NaN();
  CanFrame frames[2];
  const dronecan::MessageId id{16, hardpoint::kStatusDataTypeId, 20};
  ASSERT_EQ(hardpoint::encodeStatusFrames(id, 7, status, frames, 2), 1);
  EXPECT_EQ(frames[0].dlc, 8);
  EXPECT_EQ(frames[0].data[7], 0xC7);
  dronecan::TransferReassembler reassembler(hardpoint::kStatusDataTypeId,
                                            hardpoint::kStatusSignature, 20);
  ASSERT_EQ(reassembler.accept(frames[0]), dronecan::TransferReassembler::Result::kComplete);
  hardpoint::Status back;
  ASSERT_TRUE(hardpoint::deserialize(reassembler.payload(), reassembler.size(), &back));
  EXPECT_TRUE(std::isnan(back.payload_weight_N));
}

TEST(HardpointCodec, StatusWordRoundTripsEveryStateAndPulseCount) {
  for (MagnetState state : {MagnetState::kOff, MagnetState::kSwitchingOn, MagnetState::kOn,
                            MagnetState::kSwitchingOff, MagnetState::kFault}) {
    for (int pulses = 0; pulses <= 15; ++pulses) {
      const std::uint16_t word = hardpoint::statusWord(state, pulses);
      MagnetState back;
      int back_pulses = -1;
      ASSERT_TRUE(hardpoint::magnetFromStatusWord(word, &back, &back_pulses));
      EXPECT_EQ(back, state);
      EXPECT_EQ(back_pulses, pulses);
    }
  }
  EXPECT_EQ(hardpoint::statusWord(MagnetState::kOff, 0), hardpoint::kRelease);  // as the DSDL
  EXPECT_NE(hardpoint::statusWord(MagnetState::kOn, 2), hardpoint::kRelease);
  EXPECT_EQ(hardpoint::statusWord(MagnetState::kOn, 40),
            hardpoint::statusWord(MagnetState::kOn, 15));
  MagnetState state;
  int pulses;
  EXPECT_FALSE(hardpoint::magnetFromStatusWord(0x0100, &state, &pulses));
}

TEST(HardpointCodec, RandomPayloadsNeverCrashTheDeserializers) {
  std::mt19937 rng(31);
  std::uint8_t bytes[16];
  for (int i = 0; i < 100000; ++i) {
    for (auto& b : bytes) b = static_cast<std::uint8_t>(rng());
    const std::size_t size = rng() % 17;
    hardpoint::Status status;
    EXPECT_EQ(hardpoint::deserialize(bytes, size, &status), size == hardpoint::kStatusSize);
    hardpoint::Command command;
    EXPECT_EQ(hardpoint::deserialize(bytes, size, &command), size == hardpoint::kCommandSize);
    MagnetState state;
    int pulses;
    if (hardpoint::magnetFromStatusWord(status.status, &state, &pulses)) {
      EXPECT_LE(pulses, 15);
    }
  }
}

}  // namespace
}  // namespace ferroclimb

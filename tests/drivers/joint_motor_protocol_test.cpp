#include "ferroclimb/drivers/joint_motor_protocol.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <string>

#include "ferroclimb/core/robot_model.h"

namespace ferroclimb::joint_protocol {
namespace {

double uniform(std::mt19937& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

JointCommand randomCommand(std::mt19937& rng) {
  JointCommand c;
  c.position_rad = uniform(rng, kCommandPosition.min(), kCommandPosition.max());
  c.velocity_rad_s = uniform(rng, kCommandVelocity.min(), kCommandVelocity.max());
  c.torque_ff_Nm = uniform(rng, kCommandTorque.min(), kCommandTorque.max());
  c.kp_Nm_per_rad = uniform(rng, kCommandKp.min(), kCommandKp.max());
  c.kd_Nm_s_per_rad = uniform(rng, kCommandKd.min(), kCommandKd.max());
  return c;
}

TEST(JointMotorProtocol, FieldRangesCoverTheRobotsLimits) {
  const RobotModel robot = RobotModel::load(FERROCLIMB_SOURCE_DIR "/config/magnecko.yaml");
  const JointLimits& limits = robot.legGeometry().limits;
  for (int j = 0; j < 3; ++j) {
    EXPECT_GE(kCommandPosition.max(), limits.upper_rad[j]);
    EXPECT_LE(kCommandPosition.min(), limits.lower_rad[j]);
    EXPECT_GE(kStatePosition.max(), limits.upper_rad[j]);
  }
  EXPECT_GE(kCommandVelocity.max(), robot.actuator().max_speed_rad_s);
  EXPECT_GE(kStateVelocity.max(), robot.actuator().max_speed_rad_s);
  EXPECT_GE(kCommandTorque.max(), robot.actuator().peak_torque_Nm);
  EXPECT_GE(kStateTorque.max(), robot.actuator().peak_torque_Nm);
  EXPECT_EQ(kCommandKp.min(), 0.0);
  EXPECT_EQ(kCommandKd.min(), 0.0);
}

TEST(JointMotorProtocol, CommandsRoundTripWithinHalfAStep) {
  std::mt19937 rng(7);
  for (int i = 0; i < 20000; ++i) {
    CommandFrame in;
    in.node_id = std::uniform_int_distribution<int>(kMinNodeId, kMaxNodeId)(rng);
    in.sequence = static_cast<std::uint8_t>(i % kSequenceModulo);
    in.command = randomCommand(rng);
    CanFrame frame;
    const EncodeResult encoded = encodeCommand(in, &frame);
    ASSERT_TRUE(encoded.ok()) << encoded.error;
    EXPECT_EQ(encoded.saturated, 0);
    EXPECT_EQ(frame.id, kCommandBaseId + static_cast<std::uint32_t>(in.node_id));
    EXPECT_FALSE(frame.extended);
    EXPECT_EQ(frame.dlc, kCommandDlc);
    CommandFrame out;
    const DecodeResult decoded = decodeCommand(frame, &out);
    ASSERT_TRUE(decoded.ok()) << decoded.error;
    EXPECT_EQ(out.node_id, in.node_id);
    EXPECT_EQ(out.sequence, in.sequence);
    const double tolerance = 1e-9;
    EXPECT_LE(std::abs(out.command.position_rad - in.command.position_rad),
              kCommandPosition.step / 2 + tolerance);
    EXPECT_LE(std::abs(out.command.velocity_rad_s - in.command.velocity_rad_s),
              kCommandVelocity.step / 2 + tolerance);
    EXPECT_LE(std::abs(out.command.torque_ff_Nm - in.command.torque_ff_Nm),
              kCommandTorque.step / 2 + tolerance);
    EXPECT_LE(std::abs(out.command.kp_Nm_per_rad - in.command.kp_Nm_per_rad),
              kCommandKp.step / 2 + tolerance);
    EXPECT_LE(std::abs(out.command.kd_Nm_s_per_rad - in.command.kd_Nm_s_per_rad),
              kCommandKd.step / 2 + tolerance);
  }
}

TEST(JointMotorProtocol, ZeroIsExactAndEndsOfRangeAreRepresentable) {
  CommandFrame in;
  in.command = JointCommand{};
  CanFrame frame;
  ASSERT_TRUE(encodeCommand(in, &frame).ok());
  CommandFrame out;
  ASSERT_TRUE(decodeCommand(frame, &out).ok());
  EXPECT_EQ(out.command.position_rad, 0.0);
  EXPECT_EQ(out.command.velocity_rad_s, 0.0);
  EXPECT_EQ(out.command.torque_ff_Nm, 0.0);
  in.command = JointCommand{kCommandPosition.min(), kCommandVelocity.max(), kCommandTorque.min(),
                            kCommandKp.max(), kCommandKd.max()};
  const EncodeResult encoded = encodeCommand(in, &frame);
  ASSERT_TRUE(encoded.ok());
  EXPECT_EQ(encoded.saturated, 0);
  ASSERT_TRUE(decodeCommand(frame, &out).ok());
  EXPECT_NEAR(out.command.position_rad, kCommandPosition.min(), 1e-12);
  EXPECT_NEAR(out.command.kp_Nm_per_rad, kCommandKp.max(), 1e-12);
}

TEST(JointMotorProtocol, OutOfRangeValuesSaturateAndSayWhich) {
  CommandFrame in;
  in.command.torque_ff_Nm = 100.0;
  in.command.kp_Nm_per_rad = -3.0;
  CanFrame frame;
  EncodeResult encoded = encodeCommand(in, &frame);
  ASSERT_TRUE(encoded.ok());
  EXPECT_EQ(encoded.saturated, kTorqueSaturated | kKpSaturated);
  CommandFrame out;
  ASSERT_TRUE(decodeCommand(frame, &out).ok());
  EXPECT_NEAR(out.command.torque_ff_Nm, kCommandTorque.max(), 1e-12);
  EXPECT_EQ(out.command.kp_Nm_per_rad, 0.0);

  in.command = JointCommand{};
  in.command.position_rad = -10.0;
  in.command.velocity_rad_s = 1e300;
  in.command.kd_Nm_s_per_rad = 50.0;
  encoded = encodeCommand(in, &frame);
  ASSERT_TRUE(encoded.ok());
  EXPECT_EQ(encoded.saturated, kPositionSaturated | kVelocitySaturated | kKdSaturated);
  ASSERT_TRUE(decodeCommand(frame, &out).ok());
  EXPECT_NEAR(out.command.position_rad, kCommandPosition.min(), 1e-12);
  EXPECT_NEAR(out.command.velocity_rad_s, kCommandVelocity.max(), 1e-12);
}

TEST(JointMotorProtocol, NonFiniteValuesBadNodesAndSequencesAreRejected) {
  CanFrame frame;
  frame.id = 0x55;
  const CanFrame untouched = frame;
  CommandFrame in;
  in.command.velocity_rad_s = std::numeric_limits<double>::quiet_NaN();
  EXPECT_STREQ(encodeCommand(in, &frame).error, "non-finite command value");
  in.command = JointCommand{};
  in.command.torque_ff_Nm = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(encodeCommand(in, &frame).ok());
  in.command = JointCommand{};
  in.node_id = 0;
  EXPECT_STREQ(encodeCommand(in, &frame).error, "node id outside 1..127");
  in.node_id = 128;
  EXPECT_FALSE(encodeCommand(in, &frame).ok());
  in.node_id = 1;
  in.sequence = 16;
  EXPECT_STREQ(encodeCommand(in, &frame).error, "sequence outside 0..15");
  EXPECT_EQ(frame, untouched);  // nothing written on failure

  StateFrame state;
  state.measurement.position_rad = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(encodeState(state, &frame).ok());
  EXPECT_FALSE(encodeRequest(0, &frame));
}

TEST(JointMotorProtocol, StatesRoundTripWithStatusAndSequences) {
  std::mt19937 rng(11);
  for (int i = 0; i < 20000; ++i) {
    StateFrame in;
    in.node_id = std::uniform_int_distribution<int>(kMinNodeId, kMaxNodeId)(rng);
    in.sequence = static_cast<std::uint8_t>(rng() % 16);
    in.command_sequence = static_cast<std::uint8_t>(rng() % 16);
    in.status = static_cast<std::uint8_t>(rng() % 256);
    in.measurement.position_rad = uniform(rng, kStatePosition.min(), kStatePosition.max());
    in.measurement.velocity_rad_s = uniform(rng, kStateVelocity.min(), kStateVelocity.max());
    in.measurement.torque_Nm = uniform(rng, kStateTorque.min(), kStateTorque.max());
    CanFrame frame;
    const EncodeResult encoded = encodeState(in, &frame);
    ASSERT_TRUE(encoded.ok());
    EXPECT_EQ(encoded.saturated, 0);
    EXPECT_EQ(frame.dlc, kStateDlc);
    StateFrame out;
    ASSERT_TRUE(decodeState(frame, &out).ok());
    EXPECT_EQ(out.node_id, in.node_id);
    EXPECT_EQ(out.sequence, in.sequence);
    EXPECT_EQ(out.command_sequence, in.command_sequence);
    EXPECT_EQ(out.status, in.status);
    EXPECT_LE(std::abs(out.measurement.position_rad - in.measurement.position_rad),
              kStatePosition.step / 2 + 1e-9);
    EXPECT_LE(std::abs(out.measurement.velocity_rad_s - in.measurement.velocity_rad_s),
              kStateVelocity.step / 2 + 1e-9);
    EXPECT_LE(std::abs(out.measurement.torque_Nm - in.measurement.torque_Nm),
              kStateTorque.step / 2 + 1e-9);
  }
}

TEST(JointMotorProtocol, MalformedFramesAreRejectedWithAReason) {
  CommandFrame command;
  command.node_id = 5;
  CanFrame good;
  ASSERT_TRUE(encodeCommand(command, &good).ok());
  CommandFrame out;

  CanFrame frame = good;
  frame.dlc = 7;
  EXPECT_STREQ(decodeCommand(frame, &out).error, "wrong DLC: a command frame has 8 data bytes");
  frame = good;
  frame.dlc = 12;  // a CAN FD length code must not make the decoder read past the data
  EXPECT_FALSE(decodeCommand(frame, &out).ok());
  frame = good;
  frame.id = kStateBaseId + 5;
  EXPECT_STREQ(decodeCommand(frame, &out).error, "identifier outside this message's range");
  frame = good;
  frame.id = kCommandBaseId;  // node 0
  EXPECT_FALSE(decodeCommand(frame, &out).ok());
  frame = good;
  frame.extended = true;
  EXPECT_NE(std::string(decodeCommand(frame, &out).error).find("extended"), std::string::npos);
  frame = good;
  frame.remote = true;
  EXPECT_FALSE(decodeCommand(frame, &out).ok());
  frame = good;
  frame.error = true;
  EXPECT_FALSE(decodeCommand(frame, &out).ok());
  // The most negative code of a signed field is reserved.
  frame = good;
  frame.data[0] = 0x00;
  frame.data[1] = 0x80;
  EXPECT_STREQ(decodeCommand(frame, &out).error,
               "reserved code (most negative value) in a signed field");

  StateFrame state;
  state.node_id = 9;
  CanFrame state_frame;
  ASSERT_TRUE(encodeState(state, &state_frame).ok());
  state_frame.dlc = 8;
  StateFrame state_out;
  EXPECT_STREQ(decodeState(state_frame, &state_out).error,
               "wrong DLC: a state frame has 7 data bytes");

  CanFrame request;
  ASSERT_TRUE(encodeRequest(3, &request));
  int node = 0;
  ASSERT_TRUE(decodeRequest(request, &node).ok());
  EXPECT_EQ(node, 3);
  request.dlc = 1;
  EXPECT_FALSE(decodeRequest(request, &node).ok());
}

TEST(JointMotorProtocol, ClassifyFindsKindAndNode) {
  MessageKind kind;
  int node = 0;
  CanFrame frame;
  frame.id = 0x17F;
  ASSERT_TRUE(classify(frame, &kind, &node));
  EXPECT_EQ(kind, MessageKind::kCommand);
  EXPECT_EQ(node, 127);
  frame.id = 0x20C;
  ASSERT_TRUE(classify(frame, &kind, &node));
  EXPECT_EQ(kind, MessageKind::kState);
  EXPECT_EQ(node, 12);
  frame.id = 0x301;
  ASSERT_TRUE(classify(frame, &kind, &node));
  EXPECT_EQ(kind, MessageKind::kRequest);
  frame.id = 0x180;  // node 128
  EXPECT_FALSE(classify(frame, &kind, &node));
  frame.id = 0x400 + 1;
  EXPECT_FALSE(classify(frame, &kind, &node));
  frame.id = 0x101;
  frame.extended = true;
  EXPECT_FALSE(classify(frame, &kind, &node));
}

// Random frames never crash a decoder; whatever decodes re-encodes to the same bytes (the encoding
// is canonical) with in-range values.
TEST(JointMotorProtocol, RandomBytesNeverCrashAndDecodedFramesReencodeIdentically) {
  std::mt19937 rng(2024);
  int commands = 0;
  int states = 0;
  for (int i = 0; i < 200000; ++i) {
    CanFrame frame;
    frame.extended = (rng() % 8) == 0;
    frame.remote = (rng() % 16) == 0;
    frame.error = (rng() % 32) == 0;
    frame.id = static_cast<std::uint32_t>(rng()) & (frame.extended ? 0x1FFFFFFFu : 0x3FFu);
    if (!frame.extended && (rng() % 2)) frame.id = 0x100 + rng() % 0x300;
    frame.dlc = static_cast<std::uint8_t>(rng() % 16);
    for (auto& byte : frame.data) byte = static_cast<std::uint8_t>(rng());
    CommandFrame command;
    if (decodeCommand(frame, &command).ok()) {
      ++commands;
      EXPECT_LE(std::abs(command.command.position_rad), kCommandPosition.max());
      EXPECT_GE(command.command.kp_Nm_per_rad, 0.0);
      CanFrame again;
      ASSERT_TRUE(encodeCommand(command, &again).ok());
      EXPECT_EQ(again, frame);
    }
    StateFrame state;
    if (decodeState(frame, &state).ok()) {
      ++states;
      CanFrame again;
      ASSERT_TRUE(encodeState(state, &again).ok());
      EXPECT_EQ(again, frame);
    }
    int node = 0;
    decodeRequest(frame, &node);
    MessageKind kind;
    classify(frame, &kind, &node);
  }
  EXPECT_GT(commands, 100);  // the fuzzing reached the decoders' success paths
  EXPECT_GT(states, 100);
}

}  // namespace
}  // namespace ferroclimb::joint_protocol

#pragma once
// CanHardwareInterface: the HardwareInterface of the real robot, over one CanTransport (SocketCAN
// on can0, or an InProcessCanBus endpoint in tests). write() sends every joint its command frame
// (joint_motor_protocol.h) and each magnet that is not kKeep a DroneCAN hardpoint Command;
// read() drains the received frames and reports what went wrong: a device silent for longer than
// its timeout (kBusTimeout), a gap in a sequence or transfer id (kLostFrame), a motor error bit
// (kDeviceError), an EPM that reported a failed switch (kMagnetFault), a transport that is down
// (kNotConnected). While the bus is unverified (a communication fault within fault_recovery_s, or a
// device that has not answered yet) a magnet release is refused: not sent, reported as
// kCommandRefused, because an unverified bus must not release a foot. The IMU is not on CAN: the
// measurement's imu field is left as the caller passed it. read() and write() do not allocate.

#include <array>
#include <cstdint>

#include "ferroclimb/core/legs.h"
#include "ferroclimb/core/robot_model.h"
#include "ferroclimb/drivers/can_transport.h"
#include "ferroclimb/drivers/clock.h"
#include "ferroclimb/drivers/dronecan_transfer.h"
#include "ferroclimb/drivers/hardware_interface.h"

namespace ferroclimb {

struct CanHardwareConfig {
  /// Joint-motor node ids, [3 * leg + joint], 1..127, distinct.
  std::array<int, kNumJoints> joint_node_ids = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12};
  /// A motor that was commanded (or asked) and has sent no state frame for this long is reported.
  /// Must exceed the controller's write period plus the motor's answer time.
  double joint_timeout_s = 0.02;
  int dronecan_node_id = 10;        ///< this computer's DroneCAN node id, 1..127
  int magnet_command_priority = 8;  ///< DroneCAN priority of hardpoint Commands, 0..31
  /// DroneCAN node id and hardpoint id of each leg's EPM driver, [leg].
  std::array<int, kNumLegs> epm_node_ids = {20, 21, 22, 23};
  std::array<int, kNumLegs> hardpoint_ids = {0, 1, 2, 3};
  /// An EPM that has sent no Status for this long is reported (they send one every
  /// MagnetParams::status_period_s).
  double magnet_timeout_s = 1.25;
  /// After a communication fault the bus counts as unverified this long.
  double fault_recovery_s = 0.1;
  /// Frames read() takes per call at most (bounds its time).
  int max_frames_per_read = 512;
  MagnetParams magnet;  ///< DroneCAN data type ids
};

/// Counters since construction.
struct CanBackendCounters {
  std::uint64_t frames_received = 0;
  std::uint64_t state_frames_lost = 0;      ///< gaps in the motors' state sequences
  std::uint64_t command_gaps_reported = 0;  ///< motors that saw a gap in the command sequence
  std::uint64_t status_transfers_lost = 0;  ///< gaps in the EPMs' transfer ids
  std::uint64_t malformed_frames = 0;       ///< from our devices, rejected by a decoder
  std::uint64_t foreign_frames = 0;         ///< not from any configured device
  std::uint64_t error_frames = 0;
  std::uint64_t saturated_commands = 0;  ///< joint commands with a value beyond its field's range
  std::uint64_t refused_commands = 0;
  std::uint64_t send_failures = 0;
};

class CanHardwareInterface : public HardwareInterface {
 public:
  /// Throws InputError naming the field if `config` is inconsistent. `transport` and `clock` must
  /// outlive it.
  CanHardwareInterface(CanTransport& transport, const Clock& clock,
                       const CanHardwareConfig& config);

  /// Joint positions, velocities and torques are NaN until that motor's first state frame; a magnet
  /// is kFault with age_s = infinity until its first Status.
  HardwareStatus read(RobotMeasurement* measurement) override;
  HardwareStatus write(const RobotCommand& command) override;

  /// Asks every motor for a state frame without commanding it (start-up: learn the joint positions
  /// before the first write()). The motors' answer timeouts start now.
  HardwareStatus requestStates();
  /// Every motor and every EPM has answered at least once.
  bool allDevicesAnswered() const;
  /// Whether a magnet release would be refused now.
  bool busUnverified() const;

  /// Which device and what happened, for the last non-ok status returned by read(), write() or
  /// requestStates() ("" if none yet).
  const char* faultMessage() const { return message_.data(); }
  /// The fault of each device found by the last read().
  HardwareFault jointFault(int joint) const { return joints_[joint].fault; }
  HardwareFault magnetFault(int leg) const { return magnets_[leg].fault; }
  const CanBackendCounters& counters() const { return counters_; }

 private:
  struct JointChannel {
    int node_id = 0;
    std::uint8_t tx_sequence = 0;
    bool has_rx_sequence = false;
    std::uint8_t rx_sequence = 0;
    double asked_since_s = -1.0;  ///< first command or request; < 0: never asked
    double last_rx_s = 0.0;
    bool answered = false;
    std::uint8_t status = 0;
    JointMeasurement measurement;
    HardwareFault fault = HardwareFault::kNone;
    int lost_in_read = 0;
    std::array<char, 64> name{};
  };
  struct MagnetChannel {
    int node_id = 0;
    int hardpoint_id = 0;
    dronecan::TransferReassembler reassembler;
    bool has_transfer_id = false;
    std::uint8_t last_transfer_id = 0;
    double last_rx_s = 0.0;
    bool answered = false;
    MagnetMeasurement measurement;
    HardwareFault fault = HardwareFault::kNone;
    std::array<char, 64> name{};
  };

  void handleFrame(const CanFrame& frame, double now_s);
  void handleErrorFrame(const CanFrame& frame);
  void handleJointState(const CanFrame& frame, int joint, double now_s);
  void handleMagnetFrame(const CanFrame& frame, int leg, double now_s);
  /// Records a fault of this call; the most severe one is returned and described in message_.
  void raise(HardwareFault fault, HardwareDeviceKind kind, int device, const char* format, ...)
      __attribute__((format(printf, 5, 6)));
  void beginCall();
  HardwareStatus finishCall(double now_s);
  const char* deviceName(HardwareDeviceKind kind, int device) const;

  CanTransport& transport_;
  const Clock& clock_;
  CanHardwareConfig config_;
  std::array<JointChannel, kNumJoints> joints_;
  std::array<MagnetChannel, kNumLegs> magnets_;
  std::array<std::int8_t, 128> joint_by_node_{};
  std::array<std::int8_t, 128> magnet_by_node_{};
  double start_s_;
  double unverified_until_s_ = -1.0;
  double last_now_s_;
  bool transport_down_ = false;
  std::uint8_t command_transfer_id_ = 0;
  // The status being assembled by the current call, and its bus-level faults.
  HardwareStatus pending_;
  bool communication_fault_in_call_ = false;
  HardwareFault last_communication_fault_ = HardwareFault::kNone;
  const char* last_communication_fault_device_ = "bus";
  std::array<char, 64> bus_name_{};
  std::array<char, 320> message_{};
  CanBackendCounters counters_;
};

}  // namespace ferroclimb

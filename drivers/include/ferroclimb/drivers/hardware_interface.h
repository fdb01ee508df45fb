#pragma once
// HardwareInterface: the boundary between the controller and the robot, like ros2_control's
// SystemInterface. The controller reads what the real robot can measure (joint encoders, torque
// estimated from phase current, IMU, EPM status) and writes what its devices accept (joint
// position/velocity targets with PID gains and a feed-forward torque; magnet on/off). The MuJoCo
// simulation (sim/) and the CAN backend (drivers/) implement it, so nothing above drivers/ can
// tell them apart.
//
// Joint order everywhere: leg-major, [3 * index(leg) + j] with j = hip yaw, hip pitch, knee; legs
// LF, RF, LH, RH (core/legs.h). Angles in rad, speeds in rad/s, torques in N·m at the joint
// (after the gearbox). Real-time: read() and write() do not allocate.

#include <Eigen/Geometry>
#include <array>
#include <cstdint>

#include "ferroclimb/core/legs.h"

namespace ferroclimb {

/// What a joint's motor controller reports.
struct JointMeasurement {
  double position_rad = 0.0;
  double velocity_rad_s = 0.0;
  double torque_Nm = 0.0;  ///< estimated from the motor's phase current
};

/// The body IMU. Orientation is the IMU's own fused estimate relative to a gravity-aligned world
/// frame (z up); the IMU frame is the base frame.
struct ImuMeasurement {
  Eigen::Quaterniond q_world_base = Eigen::Quaterniond::Identity();
  Eigen::Vector3d w_base_rad_s = Eigen::Vector3d::Zero();  ///< angular velocity, base axes
  Eigen::Vector3d a_base_m_s2 = Eigen::Vector3d::Zero();   ///< specific force (accelerometer)
};

/// State of one electro-permanent magnet as its driver reports it (DroneCAN hardpoint status).
enum class MagnetState : std::uint8_t {
  kOff,           ///< demagnetised: no holding force
  kSwitchingOn,   ///< magnetisation pulses under way
  kOn,            ///< magnetised (the driver cannot tell whether the foot touches steel)
  kSwitchingOff,  ///< demagnetisation under way
  kFault,         ///< driver reported an error or stopped answering
};
const char* toString(MagnetState state);

struct MagnetMeasurement {
  MagnetState state = MagnetState::kOff;
  /// Completed magnetisation pulses since the last switch-off (full force after
  /// MagnetParams::pulses_for_full_force of them).
  int pulses = 0;
  double age_s = 0.0;  ///< time since this status was received
};

/// Faults a backend reports from read() or write(). The controller answers any of them with a safe
/// hold: joints hold position, magnets keep their state.
enum class HardwareFault : std::uint8_t {
  kNone,
  kBusTimeout,    ///< a device did not answer within its timeout
  kLostFrame,     ///< a frame was dropped or arrived out of sequence
  kDeviceError,   ///< a device reported an error (over-temperature, over-current, …)
  kMagnetFault,   ///< an EPM driver reported a failed switch
  kNotConnected,  ///< the transport is down
  /// A command was not sent because sending it now is unsafe: a magnet release while the bus is
  /// unverified, or a non-finite set-point.
  kCommandRefused,
};
const char* toString(HardwareFault fault);

/// What HardwareStatus::device counts.
enum class HardwareDeviceKind : std::uint8_t {
  kBus,     ///< the whole bus or transport (device = -1)
  kJoint,   ///< device = joint index 0..11
  kMagnet,  ///< device = magnet (leg) index 0..3
};
const char* toString(HardwareDeviceKind kind);

struct HardwareStatus {
  HardwareFault fault = HardwareFault::kNone;
  /// Joint index (0..11) or magnet (leg) index the fault concerns, -1 if none or the whole bus.
  int device = -1;
  bool ok() const { return fault == HardwareFault::kNone; }
  /// Whether `device` is a joint or a magnet (joint 2 and magnet 2 are different devices).
  HardwareDeviceKind device_kind = HardwareDeviceKind::kBus;
};

struct RobotMeasurement {
  double time_s = 0.0;  ///< backend clock: simulation time, or monotonic time on hardware
  std::array<JointMeasurement, kNumJoints> joints{};
  ImuMeasurement imu;
  std::array<MagnetMeasurement, kNumLegs> magnets{};
};

/// One joint's set-point for its motor controller's PID loop:
/// τ = kp (q_target − q) + kd (q̇_target − q̇) + τ_ff, limited to the actuator's peak torque.
struct JointCommand {
  double position_rad = 0.0;
  double velocity_rad_s = 0.0;
  double torque_ff_Nm = 0.0;
  double kp_Nm_per_rad = 0.0;
  double kd_Nm_s_per_rad = 0.0;
};

enum class MagnetCommand : std::uint8_t {
  kKeep,  ///< no change (nothing is sent)
  kOn,    ///< magnetise
  kOff,   ///< demagnetise
};

struct RobotCommand {
  std::array<JointCommand, kNumJoints> joints{};
  std::array<MagnetCommand, kNumLegs> magnets{};
};

inline int jointIndex(Leg leg, int joint) { return kJointsPerLeg * index(leg) + joint; }

class HardwareInterface {
 public:
  virtual ~HardwareInterface() = default;
  /// Latest measurements of every device.
  virtual HardwareStatus read(RobotMeasurement* measurement) = 0;
  /// Sends the set-points. Backends keep the last command until the next write(); a backend whose
  /// writes stop for longer than its watchdog timeout puts the devices into their safe hold.
  virtual HardwareStatus write(const RobotCommand& command) = 0;
};

}  // namespace ferroclimb

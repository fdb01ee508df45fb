#pragma once
// StateEstimator: the body's pose and twist from what the robot measures — IMU, joint encoders,
// the magnets' states — and where the stance feet stand. Two sources:
//   - kEkf (the default): BaseEkf, an error-state Kalman filter that propagates with the IMU and
//     corrects with each fixed foot's kinematics, each held foot's zero velocity and the plane each
//     held foot stands on (locomotion/base_ekf.h);
//   - kLegOdometry (a baseline): the base position where the measured leg kinematics put it
//     relative to the fixed feet, averaged over them, with the orientation the IMU's own AHRS
//     reports (on steel its magnetometer, hence its heading, is of no use on the robot).
// A foot's world position is recorded when it becomes a fixed point (touchdown()) from the
// estimate itself, so slip and drift accumulate as on the real robot.

#include <Eigen/Geometry>
#include <array>
#include <memory>

#include "ferroclimb/core/robot_model.h"
#include "ferroclimb/drivers/hardware_interface.h"
#include "ferroclimb/locomotion/base_ekf.h"

namespace ferroclimb {

enum class BaseStateSource { kEkf, kLegOdometry };
const char* toString(BaseStateSource source);

struct BaseEstimate {
  Eigen::Isometry3d T_world_base = Eigen::Isometry3d::Identity();
  Eigen::Vector3d v_world_base = Eigen::Vector3d::Zero();
  Eigen::Vector3d w_base = Eigen::Vector3d::Zero();  ///< body rate, base axes
  std::array<Eigen::Vector3d, kNumLegs> q_legs{};    ///< [leg] joint angles
  std::array<Eigen::Vector3d, kNumLegs> dq_legs{};
};

class StateEstimator {
 public:
  StateEstimator(const RobotModel& robot, BaseStateSource source, const BaseEkfConfig& ekf,
                 const Eigen::Vector3d& gravity_world);

  /// Starts on stance ankles at known world positions (the plan's start stance), at rest.
  void reset(const RobotMeasurement& m,
             const std::array<Eigen::Vector3d, kNumLegs>& p_world_ankles);
  /// Updates from a measurement; `feet[leg].fixed` says which feet hold still.
  const BaseEstimate& update(const RobotMeasurement& m, const std::array<EkfFoot, kNumLegs>& feet);
  /// Records a touchdown: the ankle becomes a fixed point where the estimate puts it now.
  void touchdown(Leg leg);
  /// Replaces the body pose and twist by an external source (a simulator's ground truth, a
  /// motion-capture system); joint states stay those of the last update(), and the estimator's
  /// own estimate (estimatorPose()) runs on beside it.
  void setBaseState(const Eigen::Isometry3d& T_world_base, const Eigen::Vector3d& v_world_base,
                    const Eigen::Vector3d& w_base) {
    estimate_.T_world_base = T_world_base;
    estimate_.v_world_base = v_world_base;
    estimate_.w_base = w_base;
  }
  /// What the controller uses: the estimator's own, or the external source's.
  const BaseEstimate& estimate() const { return estimate_; }
  /// The estimator's own pose, whatever setBaseState() said.
  const Eigen::Isometry3d& estimatorPose() const { return own_pose_; }
  BaseStateSource source() const { return source_; }
  /// The filter (kEkf): its statistics, covariance, biases.
  const BaseEkf& filter() const { return ekf_; }
  /// The ankle of `leg` in the world by the current estimate and its measured joints.
  Eigen::Vector3d ankle_world(Leg leg) const;
  /// CPU time (this thread's) of the last update(), µs: the filter's propagation and every foot's
  /// corrections (kEkf), or the leg odometry's (kLegOdometry).
  double lastUpdate_us() const { return last_update_us_; }

 private:
  const RobotModel* robot_;
  BaseStateSource source_;
  BaseEkf ekf_;
  std::array<Eigen::Vector3d, kNumLegs> p_world_ankle_{};  ///< kLegOdometry's fixed points
  RobotMeasurement last_;
  BaseEstimate estimate_;
  Eigen::Isometry3d own_pose_ = Eigen::Isometry3d::Identity();
  double last_update_us_ = 0.0;
};

}  // namespace ferroclimb

#pragma once
// StateEstimator: the body's pose and twist from what the robot measures — IMU orientation and
// rate, joint encoders — and where the stance feet stand (leg odometry). Each ankle in stance is a
// fixed point in the world, so the base position is where the measured leg kinematics put it
// relative to those points, averaged over the stance legs; the base velocity follows from the
// joint velocities the same way. A foot's world position is recorded at its touchdown from the
// estimate itself, so slip accumulates as drift, as on the real robot.

#include <Eigen/Geometry>
#include <array>

#include "ferroclimb/core/robot_model.h"
#include "ferroclimb/drivers/hardware_interface.h"

namespace ferroclimb {

struct BaseEstimate {
  Eigen::Isometry3d T_world_base = Eigen::Isometry3d::Identity();
  Eigen::Vector3d v_world_base = Eigen::Vector3d::Zero();
  Eigen::Vector3d w_base = Eigen::Vector3d::Zero();  ///< body rate, base axes
  std::array<Eigen::Vector3d, kNumLegs> q_legs{};    ///< [leg] joint angles
  std::array<Eigen::Vector3d, kNumLegs> dq_legs{};
};

class StateEstimator {
 public:
  explicit StateEstimator(const RobotModel& robot) : robot_(&robot) {}

  /// Starts from stance ankles at known world positions (the plan's start stance).
  void reset(const std::array<Eigen::Vector3d, kNumLegs>& p_world_ankles);
  /// Updates from a measurement; `stance[leg]` says which feet hold still.
  const BaseEstimate& update(const RobotMeasurement& m, const std::array<bool, kNumLegs>& stance);
  /// Records a touchdown: the ankle's world position from the current estimate.
  void touchdown(Leg leg);
  /// Replaces the body pose and twist by an external source (a simulator's ground truth, a
  /// motion-capture system); joint states stay those of the last update().
  void setBaseState(const Eigen::Isometry3d& T_world_base, const Eigen::Vector3d& v_world_base,
                    const Eigen::Vector3d& w_base) {
    estimate_.T_world_base = T_world_base;
    estimate_.v_world_base = v_world_base;
    estimate_.w_base = w_base;
  }
  const BaseEstimate& estimate() const { return estimate_; }
  const Eigen::Vector3d& stanceAnkle_world(Leg leg) const { return p_world_ankle_[index(leg)]; }
  /// The ankle of `leg` in the world by the current estimate and its measured joints.
  Eigen::Vector3d ankle_world(Leg leg) const;

 private:
  const RobotModel* robot_;
  std::array<Eigen::Vector3d, kNumLegs> p_world_ankle_{};
  BaseEstimate estimate_;
};

}  // namespace ferroclimb

#include "ferroclimb/locomotion/state_estimator.h"

namespace ferroclimb {

void StateEstimator::reset(const std::array<Eigen::Vector3d, kNumLegs>& p_world_ankles) {
  p_world_ankle_ = p_world_ankles;
}

const BaseEstimate& StateEstimator::update(const RobotMeasurement& m,
                                           const std::array<bool, kNumLegs>& stance) {
  const Eigen::Matrix3d R = m.imu.q_world_base.normalized().toRotationMatrix();
  estimate_.T_world_base.linear() = R;
  estimate_.w_base = m.imu.w_base_rad_s;
  Eigen::Vector3d p_sum = Eigen::Vector3d::Zero(), v_sum = Eigen::Vector3d::Zero();
  int n = 0;
  for (Leg leg : kAllLegs) {
    const int i = index(leg);
    for (int j = 0; j < kJointsPerLeg; ++j) {
      estimate_.q_legs[i][j] = m.joints[jointIndex(leg, j)].position_rad;
      estimate_.dq_legs[i][j] = m.joints[jointIndex(leg, j)].velocity_rad_s;
    }
    if (!stance[i]) continue;
    const LegKinematics& kin = robot_->leg(leg);
    const Eigen::Vector3d p_base_ankle = kin.ankle_base(estimate_.q_legs[i]);
    p_sum += p_world_ankle_[i] - R * p_base_ankle;
    // The ankle is still: 0 = v + R (ω × p + J q̇).
    v_sum += -R * (estimate_.w_base.cross(p_base_ankle) +
                   kin.jacobian(estimate_.q_legs[i]) * estimate_.dq_legs[i]);
    ++n;
  }
  if (n > 0) {
    estimate_.T_world_base.translation() = p_sum / n;
    estimate_.v_world_base = v_sum / n;
  }
  return estimate_;
}

Eigen::Vector3d StateEstimator::ankle_world(Leg leg) const {
  return estimate_.T_world_base * robot_->leg(leg).ankle_base(estimate_.q_legs[index(leg)]);
}

void StateEstimator::touchdown(Leg leg) { p_world_ankle_[index(leg)] = ankle_world(leg); }

}  // namespace ferroclimb

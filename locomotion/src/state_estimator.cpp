#include "ferroclimb/locomotion/state_estimator.h"

#include "ferroclimb/core/thread_cpu_time.h"

namespace ferroclimb {

const char* toString(BaseStateSource source) {
  switch (source) {
    case BaseStateSource::kEkf:
      return "ekf";
    case BaseStateSource::kLegOdometry:
      return "legs";
  }
  return "?";
}

StateEstimator::StateEstimator(const RobotModel& robot, BaseStateSource source,
                               const BaseEkfConfig& ekf, const Eigen::Vector3d& gravity_world)
    : robot_(&robot), source_(source), ekf_(robot, ekf, gravity_world) {}

void StateEstimator::reset(const RobotMeasurement& m,
                           const std::array<Eigen::Vector3d, kNumLegs>& p_world_ankles) {
  p_world_ankle_ = p_world_ankles;
  ekf_.reset(m, p_world_ankles);
  last_ = m;
}

const BaseEstimate& StateEstimator::update(const RobotMeasurement& m,
                                           const std::array<EkfFoot, kNumLegs>& feet) {
  const double cpu_start_s = threadCpu_s();
  last_ = m;
  for (Leg leg : kAllLegs) {
    const int i = index(leg);
    for (int j = 0; j < kJointsPerLeg; ++j) {
      estimate_.q_legs[i][j] = m.joints[jointIndex(leg, j)].position_rad;
      estimate_.dq_legs[i][j] = m.joints[jointIndex(leg, j)].velocity_rad_s;
    }
  }
  if (source_ == BaseStateSource::kEkf) {
    ekf_.update(m, feet);
    estimate_.T_world_base = ekf_.pose();
    estimate_.v_world_base = ekf_.velocity();
    estimate_.w_base = ekf_.angularVelocity();
    own_pose_ = estimate_.T_world_base;
    last_update_us_ = 1e6 * (threadCpu_s() - cpu_start_s);
    return estimate_;
  }
  const Eigen::Matrix3d R = m.imu.q_world_base.normalized().toRotationMatrix();
  estimate_.T_world_base.linear() = R;
  estimate_.w_base = m.imu.w_base_rad_s;
  Eigen::Vector3d p_sum = Eigen::Vector3d::Zero(), v_sum = Eigen::Vector3d::Zero();
  int n = 0;
  for (Leg leg : kAllLegs) {
    const int i = index(leg);
    if (!feet[i].fixed) continue;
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
  own_pose_ = estimate_.T_world_base;
  last_update_us_ = 1e6 * (threadCpu_s() - cpu_start_s);
  return estimate_;
}

Eigen::Vector3d StateEstimator::ankle_world(Leg leg) const {
  return estimate_.T_world_base * robot_->leg(leg).ankle_base(estimate_.q_legs[index(leg)]);
}

void StateEstimator::touchdown(Leg leg) {
  p_world_ankle_[index(leg)] = ankle_world(leg);
  ekf_.anchor(leg, last_);
}

}  // namespace ferroclimb

#pragma once
// Reference trajectories of the crawl: the body's shift between two poses and a foot's swing from
// one foothold to the next, both smooth (minimum jerk in time: zero velocity and acceleration at
// both ends), with their velocities. Used by both controllers (MPC and the IK baseline).

#include <Eigen/Geometry>

namespace ferroclimb {

/// Minimum-jerk progress s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ on τ ∈ [0, 1] (clamped) and ds/dτ.
struct MinJerk {
  double s = 0.0;
  double ds_dtau = 0.0;
};
MinJerk minJerk(double tau);

/// A body pose and its twist, world frame.
struct BodyReference {
  Eigen::Isometry3d T_world_base = Eigen::Isometry3d::Identity();
  Eigen::Vector3d v_world_base = Eigen::Vector3d::Zero();
  Eigen::Vector3d w_world_base = Eigen::Vector3d::Zero();
};

/// Body shift from `from` to `to` over `duration_s`: position lerp, orientation slerp, both with
/// minimum-jerk timing. `t_s` is time since the start of the shift.
BodyReference bodyShift(const Eigen::Isometry3d& from, const Eigen::Isometry3d& to,
                        double duration_s, double t_s);

/// A point's position and velocity.
struct PointReference {
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  Eigen::Vector3d v = Eigen::Vector3d::Zero();
};

/// The swing of one ankle centre: it leaves `p_from` along `n_from` (the old surface's normal),
/// peaks about `clearance_m` off the surfaces and comes down onto `p_to` along `n_to`: a cubic
/// Bézier curve whose end tangents are the normals, traversed with minimum-jerk timing. Past the
/// end (a late touchdown) the ankle keeps descending along −n_to at `search_speed_m_s`, for at
/// most `search_depth_m`.
class SwingTrajectory {
 public:
  SwingTrajectory() = default;
  SwingTrajectory(const Eigen::Vector3d& p_from, const Eigen::Vector3d& n_from,
                  const Eigen::Vector3d& p_to, const Eigen::Vector3d& n_to, double clearance_m,
                  double duration_s);

  /// `t_s` since lift-off; beyond duration_s() the touchdown search.
  PointReference at(double t_s, double search_speed_m_s = 0.05, double search_depth_m = 0.03) const;
  double duration_s() const { return duration_s_; }
  const Eigen::Vector3d& target() const { return control_[3]; }
  const Eigen::Vector3d& targetNormal() const { return n_to_; }

 private:
  Eigen::Vector3d control_[4];
  Eigen::Vector3d n_to_ = Eigen::Vector3d::UnitZ();
  double duration_s_ = 1.0;
};

}  // namespace ferroclimb

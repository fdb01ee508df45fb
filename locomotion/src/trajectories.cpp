#include "ferroclimb/locomotion/trajectories.h"

#include <algorithm>
#include <cmath>

namespace ferroclimb {

MinJerk minJerk(double tau) {
  const double t = std::clamp(tau, 0.0, 1.0);
  const double t2 = t * t, t3 = t2 * t;
  MinJerk m;
  m.s = t3 * (10.0 - 15.0 * t + 6.0 * t2);
  m.ds_dtau = 30.0 * t2 * (1.0 - 2.0 * t + t2);
  return m;
}

BodyReference bodyShift(const Eigen::Isometry3d& from, const Eigen::Isometry3d& to,
                        double duration_s, double t_s) {
  BodyReference ref;
  const double duration = std::max(duration_s, 1e-6);
  const MinJerk m = minJerk(t_s / duration);
  const double ds_dt = (t_s >= 0.0 && t_s <= duration) ? m.ds_dtau / duration : 0.0;
  const Eigen::Quaterniond qa(from.linear()), qb(to.linear());
  ref.T_world_base.translation() = (1.0 - m.s) * from.translation() + m.s * to.translation();
  ref.T_world_base.linear() = qa.slerp(m.s, qb).normalized().toRotationMatrix();
  ref.v_world_base = (to.translation() - from.translation()) * ds_dt;
  // Slerp turns at a constant rate about the fixed world axis of qb·qa⁻¹.
  const Eigen::AngleAxisd delta(qb * qa.conjugate());
  double angle = delta.angle();
  Eigen::Vector3d axis = delta.axis();
  if (angle > M_PI) {
    angle -= 2.0 * M_PI;
  }
  ref.w_world_base = axis * angle * ds_dt;
  return ref;
}

SwingTrajectory::SwingTrajectory(const Eigen::Vector3d& p_from, const Eigen::Vector3d& n_from,
                                 const Eigen::Vector3d& p_to, const Eigen::Vector3d& n_to,
                                 double clearance_m, double duration_s)
    : n_to_(n_to.normalized()), duration_s_(std::max(duration_s, 1e-3)) {
  // A cubic Bézier peaks at 3/4 of its handles' offset when both point the same way.
  const double handle = clearance_m * 4.0 / 3.0;
  control_[0] = p_from;
  control_[1] = p_from + handle * n_from.normalized();
  control_[2] = p_to + handle * n_to_;
  control_[3] = p_to;
}

PointReference SwingTrajectory::at(double t_s, double search_speed_m_s,
                                   double search_depth_m) const {
  PointReference ref;
  if (t_s >= duration_s_) {
    const double depth = std::min(search_depth_m, (t_s - duration_s_) * search_speed_m_s);
    ref.p = control_[3] - depth * n_to_;
    ref.v = depth < search_depth_m ? Eigen::Vector3d(-search_speed_m_s * n_to_)
                                   : Eigen::Vector3d::Zero();
    return ref;
  }
  const MinJerk m = minJerk(t_s / duration_s_);
  const double s = m.s, u = 1.0 - s;
  ref.p = u * u * u * control_[0] + 3.0 * u * u * s * control_[1] + 3.0 * u * s * s * control_[2] +
          s * s * s * control_[3];
  const Eigen::Vector3d dp_ds = 3.0 * u * u * (control_[1] - control_[0]) +
                                6.0 * u * s * (control_[2] - control_[1]) +
                                3.0 * s * s * (control_[3] - control_[2]);
  ref.v = t_s >= 0.0 ? Eigen::Vector3d(dp_ds * m.ds_dtau / duration_s_) : Eigen::Vector3d::Zero();
  if (t_s < 0.0) ref.p = control_[0];
  return ref;
}

}  // namespace ferroclimb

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

MinJerk smoothTrapezoid(double tau, double ramp) {
  const double a = std::clamp(ramp, 1e-3, 0.5);
  const double rate = 1.0 / (1.0 - a);
  // First ramp: rate·(1 − cos(πτ/a))/2, integrated.
  auto rising = [&](double t) {
    MinJerk m;
    m.ds_dtau = rate * 0.5 * (1.0 - std::cos(M_PI * t / a));
    m.s = rate * (0.5 * t - a / (2.0 * M_PI) * std::sin(M_PI * t / a));
    return m;
  };
  const double t = std::clamp(tau, 0.0, 1.0);
  if (t <= a) return rising(t);
  if (t >= 1.0 - a) {
    MinJerk m = rising(1.0 - t);
    m.s = 1.0 - m.s;
    return m;
  }
  MinJerk m;
  m.ds_dtau = rate;
  m.s = rate * (0.5 * a + (t - a));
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
                                 double clearance_m, double duration_s, SwingTiming timing,
                                 double approach_m, double approach_s)
    : path_(p_from, n_from, p_to, n_to, clearance_m),  // the planner checks the same path
      n_to_(n_to.normalized()),
      duration_s_(std::max(duration_s, 1e-3)),
      timing_(timing) {
  arc_m_[0] = 0.0;
  for (int i = 0; i < kArcSamples; ++i) {
    const double u0 = static_cast<double>(i) / kArcSamples;
    const double u1 = static_cast<double>(i + 1) / kArcSamples;
    const double speed_integral =
        (path_.tangent(u0).norm() + 4.0 * path_.tangent(0.5 * (u0 + u1)).norm() +
         path_.tangent(u1).norm()) /
        6.0 * (u1 - u0);
    arc_m_[i + 1] = arc_m_[i] + speed_integral;
  }
  end_ = path_.controlPoints()[3];
  if (approach_m > 0.0 && approach_s > 0.0) {
    approach_m_ = std::min(approach_m, 0.5 * arc_m_[kArcSamples]);
    approach_s_ = approach_s;
  }
}

PointReference SwingTrajectory::onCurve(double l_m, double dl_dt) const {
  double du_dl = 0.0;
  const double u = parameterAt(l_m, &du_dl);
  PointReference ref;
  ref.p = path_.point(u);
  // The derivative of the position above (the parameter is linear in arc length between samples).
  ref.v = path_.tangent(u) * du_dl * dl_dt;
  return ref;
}

void SwingTrajectory::setRoll(const Eigen::Vector3d& pivot, const Eigen::Vector3d& axis,
                              double angle_rad, double duration_s) {
  roll_pivot_ = pivot;
  roll_axis_ = axis.normalized();
  roll_angle_rad_ = angle_rad;
  roll_s_ = std::max(duration_s, 0.0);
  end_ = pivot + Eigen::AngleAxisd(angle_rad, roll_axis_) * (path_.controlPoints()[3] - pivot);
}

double SwingTrajectory::parameterAt(double l_m, double* du_dl) const {
  const auto it = std::upper_bound(arc_m_.begin(), arc_m_.end(), l_m);
  const int i = std::clamp(static_cast<int>(it - arc_m_.begin()) - 1, 0, kArcSamples - 1);
  const double span = arc_m_[i + 1] - arc_m_[i];
  if (span <= 0.0) {
    *du_dl = 0.0;
    return static_cast<double>(i) / kArcSamples;
  }
  *du_dl = 1.0 / (kArcSamples * span);
  const double f = std::clamp((l_m - arc_m_[i]) / span, 0.0, 1.0);
  return (i + f) / kArcSamples;
}

PointReference SwingTrajectory::at(double t_s, double search_speed_m_s,
                                   double search_depth_m) const {
  PointReference ref;
  const double length = arc_m_[kArcSamples];
  if (approach_s_ > 0.0) {
    if (t_s >= duration_s_ && t_s < duration_s_ + approach_s_) {
      const MinJerk m = minJerk((t_s - duration_s_) / approach_s_);
      return onCurve(length - approach_m_ * (1.0 - m.s), approach_m_ * m.ds_dtau / approach_s_);
    }
    // After the approach, as without one.
    if (t_s >= duration_s_ + approach_s_) t_s -= approach_s_;
  }
  if (t_s >= duration_s_ && t_s < duration_s_ + roll_s_) {
    const MinJerk m = minJerk((t_s - duration_s_) / roll_s_);
    const Eigen::Vector3d r = Eigen::AngleAxisd(m.s * roll_angle_rad_, roll_axis_) *
                              (path_.controlPoints()[3] - roll_pivot_);
    ref.p = roll_pivot_ + r;
    ref.v = (m.ds_dtau / roll_s_ * roll_angle_rad_) * roll_axis_.cross(r);
    return ref;
  }
  if (t_s >= duration_s_ + roll_s_) {
    const double depth = std::min(search_depth_m, (t_s - duration_s_ - roll_s_) * search_speed_m_s);
    ref.p = end_ - depth * n_to_;
    ref.v = depth < search_depth_m ? Eigen::Vector3d(-search_speed_m_s * n_to_)
                                   : Eigen::Vector3d::Zero();
    return ref;
  }
  if (t_s <= 0.0) {
    ref.p = path_.controlPoints()[0];
    return ref;
  }
  if (timing_ == SwingTiming::kMinJerkParameter) {
    const MinJerk m = minJerk(t_s / duration_s_);
    if (approach_s_ > 0.0) {
      // The parameter runs to where the approach starts.
      double du_dl = 0.0;
      const double u_end = parameterAt(length - approach_m_, &du_dl);
      ref.p = path_.point(u_end * m.s);
      ref.v = path_.tangent(u_end * m.s) * (u_end * m.ds_dtau / duration_s_);
      return ref;
    }
    ref.p = path_.point(m.s);
    ref.v = path_.tangent(m.s) * (m.ds_dtau / duration_s_);
    return ref;
  }
  const double reach = length - approach_m_;
  const MinJerk m = smoothTrapezoid(t_s / duration_s_, kSwingRamp);
  return onCurve(m.s * reach, reach * m.ds_dtau / duration_s_);
}

}  // namespace ferroclimb

#include "ferroclimb/core/leg_kinematics.h"

#include <algorithm>
#include <cmath>

namespace ferroclimb {
namespace {

constexpr double kPi = 3.14159265358979323846;

double wrapAngle(double a) {
  a = std::fmod(a + kPi, 2.0 * kPi);
  if (a <= 0.0) a += 2.0 * kPi;
  return a - kPi;
}

}  // namespace

std::string toString(IkStatus status) {
  switch (status) {
    case IkStatus::kOk:
      return "ok";
    case IkStatus::kUnreachable:
      return "unreachable";
    case IkStatus::kOutOfLimits:
      return "out_of_limits";
    case IkStatus::kSingular:
      return "singular";
  }
  return "unknown";
}

LegKinematics::LegKinematics(const LegGeometry& geometry, const Eigen::Vector3d& p_base_hip,
                             double zero_yaw_rad)
    : geometry_(geometry), p_base_hip_(p_base_hip), zero_yaw_rad_(zero_yaw_rad) {}

Eigen::Vector3d LegKinematics::hipPitch_base(const Eigen::Vector3d& q) const {
  const double yaw = zero_yaw_rad_ + q[0];
  return p_base_hip_ + geometry_.coxa_length_m * Eigen::Vector3d(std::cos(yaw), std::sin(yaw), 0.0);
}

Eigen::Vector3d LegKinematics::knee_base(const Eigen::Vector3d& q) const {
  const double yaw = zero_yaw_rad_ + q[0];
  const Eigen::Vector3d x_leg(std::cos(yaw), std::sin(yaw), 0.0);
  const double l1 = geometry_.femur_length_m;
  return hipPitch_base(q) + l1 * std::cos(q[1]) * x_leg -
         l1 * std::sin(q[1]) * Eigen::Vector3d::UnitZ();
}

Eigen::Vector3d LegKinematics::ankle_base(const Eigen::Vector3d& q) const {
  const double yaw = zero_yaw_rad_ + q[0];
  const Eigen::Vector3d x_leg(std::cos(yaw), std::sin(yaw), 0.0);
  const double l1 = geometry_.femur_length_m;
  const double l2 = geometry_.tibia_length_m;
  const double u = geometry_.coxa_length_m + l1 * std::cos(q[1]) + l2 * std::cos(q[1] + q[2]);
  const double v = -(l1 * std::sin(q[1]) + l2 * std::sin(q[1] + q[2]));
  return p_base_hip_ + u * x_leg + v * Eigen::Vector3d::UnitZ();
}

Eigen::Vector3d LegKinematics::foot_base(const Eigen::Vector3d& q,
                                         const Eigen::Vector3d& n_base) const {
  return ankle_base(q) - geometry_.foot_length_m * n_base.normalized();
}

Eigen::Matrix3d LegKinematics::jacobian(const Eigen::Vector3d& q) const {
  const double yaw = zero_yaw_rad_ + q[0];
  const Eigen::Vector3d x_leg(std::cos(yaw), std::sin(yaw), 0.0);
  const Eigen::Vector3d dx_leg(-std::sin(yaw), std::cos(yaw), 0.0);
  const Eigen::Vector3d z = Eigen::Vector3d::UnitZ();
  const double l1 = geometry_.femur_length_m;
  const double l2 = geometry_.tibia_length_m;
  const double s2 = std::sin(q[1]), c2 = std::cos(q[1]);
  const double s23 = std::sin(q[1] + q[2]), c23 = std::cos(q[1] + q[2]);
  const double u = geometry_.coxa_length_m + l1 * c2 + l2 * c23;
  Eigen::Matrix3d J;
  J.col(0) = u * dx_leg;
  J.col(1) = (-l1 * s2 - l2 * s23) * x_leg - (l1 * c2 + l2 * c23) * z;
  J.col(2) = (-l2 * s23) * x_leg - (l2 * c23) * z;
  return J;
}

bool LegKinematics::withinLimits(const Eigen::Vector3d& q) const {
  const JointLimits& lim = geometry_.limits;
  return (q.array() >= lim.lower_rad.array()).all() && (q.array() <= lim.upper_rad.array()).all();
}

IkResult LegKinematics::inverse(const Eigen::Vector3d& p_base_ankle) const {
  IkResult result;
  const Eigen::Vector3d d = p_base_ankle - p_base_hip_;
  const double rho = std::hypot(d.x(), d.y());
  const double l1 = geometry_.femur_length_m;
  const double l2 = geometry_.tibia_length_m;
  if (rho < 1e-9) {
    // On the yaw axis every yaw reaches the target equally: the posture is undetermined.
    result.status = IkStatus::kSingular;
    return result;
  }
  const double heading = std::atan2(d.y(), d.x());
  for (bool reach_over : {false, true}) {
    // Reaching over turns the leg plane by π; the target then lies at negative radial distance.
    const double u = reach_over ? -rho : rho;
    const double q1 = wrapAngle(heading + (reach_over ? kPi : 0.0) - zero_yaw_rad_);
    const double a = u - geometry_.coxa_length_m;
    const double w = -d.z();
    const double c3 = (a * a + w * w - l1 * l1 - l2 * l2) / (2.0 * l1 * l2);
    if (c3 > 1.0 + 1e-12 || c3 < -1.0 - 1e-12) continue;
    const double q3_abs = std::acos(std::clamp(c3, -1.0, 1.0));
    for (double q3 : {q3_abs, -q3_abs}) {
      const double q2 =
          wrapAngle(std::atan2(w, a) - std::atan2(l2 * std::sin(q3), l1 + l2 * std::cos(q3)));
      IkSolution s;
      s.q = Eigen::Vector3d(q1, q2, q3);
      s.knee_up = q3 >= 0.0;
      s.reach_over = reach_over;
      s.within_limits = withinLimits(s.q);
      result.solutions.push_back(s);
      if (q3_abs == 0.0) break;  // fully stretched: both knee branches coincide
    }
  }
  if (result.solutions.empty()) {
    result.status = IkStatus::kUnreachable;
    return result;
  }
  // Preference: the insect posture (knee up, not reaching over), then any knee-up, then anything
  // within limits.
  auto rank = [](const IkSolution& s) { return (s.knee_up ? 0 : 2) + (s.reach_over ? 1 : 0); };
  const IkSolution* best = nullptr;
  for (const auto& s : result.solutions) {
    if (s.within_limits && (!best || rank(s) < rank(*best))) best = &s;
  }
  if (best) {
    result.status = IkStatus::kOk;
    result.q = best->q;
  } else {
    result.status = IkStatus::kOutOfLimits;
    result.q = result.solutions.front().q;
  }
  return result;
}

IkResult LegKinematics::inverseFoot(const Eigen::Vector3d& p_base_foot,
                                    const Eigen::Vector3d& n_base) const {
  return inverse(p_base_foot + geometry_.foot_length_m * n_base.normalized());
}

bool LegKinematics::kneeUp(const Eigen::Vector3d& q) const { return q[2] >= 0.0; }

bool LegKinematics::reachesOver(const Eigen::Vector3d& q) const {
  // The ankle's radial distance from the yaw axis along the leg's plane (inverse(): u < 0).
  const double yaw = zero_yaw_rad_ + q[0];
  const Eigen::Vector3d d = ankle_base(q) - p_base_hip_;
  return d.x() * std::cos(yaw) + d.y() * std::sin(yaw) < 0.0;
}

bool LegKinematics::sameBranch(const Eigen::Vector3d& q, const IkSolution& s) const {
  return kneeUp(q) == s.knee_up && reachesOver(q) == s.reach_over;
}

IkResult LegKinematics::inverseOnBranch(const Eigen::Vector3d& p_base_ankle,
                                        const Eigen::Vector3d& q_branch) const {
  IkResult result = inverse(p_base_ankle);
  if (result.status == IkStatus::kSingular) return result;
  result.status = IkStatus::kUnreachable;
  for (const IkSolution& s : result.solutions) {
    if (!sameBranch(q_branch, s)) continue;
    result.q = s.q;
    result.status = s.within_limits ? IkStatus::kOk : IkStatus::kOutOfLimits;
    break;
  }
  return result;
}

Eigen::Vector3d LegKinematics::reachOnBranch(const Eigen::Vector3d& p_base_ankle,
                                             const Eigen::Vector3d& q_branch,
                                             double min_knee_bend_rad) const {
  const Eigen::Vector3d d = p_base_ankle - p_base_hip_;
  const double rho = std::hypot(d.x(), d.y());
  const bool reach_over = reachesOver(q_branch);
  // The leg's plane: the yaw towards the target (as inverse() chooses it), or q_branch's on the
  // yaw axis.
  const double q1 =
      rho < 1e-9 ? q_branch[0]
                 : wrapAngle(std::atan2(d.y(), d.x()) + (reach_over ? kPi : 0.0) - zero_yaw_rad_);
  const double u = rho < 1e-9 ? 0.0 : (reach_over ? -rho : rho);
  const double l1 = geometry_.femur_length_m, l2 = geometry_.tibia_length_m;
  const double a = u - geometry_.coxa_length_m, w = -d.z();
  const double c3 = std::clamp((a * a + w * w - l1 * l1 - l2 * l2) / (2.0 * l1 * l2), -1.0,
                               std::cos(std::max(min_knee_bend_rad, 0.0)));
  const double q3 = (kneeUp(q_branch) ? 1.0 : -1.0) * std::acos(c3);
  const double q2 =
      wrapAngle(std::atan2(w, a) - std::atan2(l2 * std::sin(q3), l1 + l2 * std::cos(q3)));
  return Eigen::Vector3d(q1, q2, q3);
}

Eigen::Vector3d LegKinematics::tibiaDirection_base(const Eigen::Vector3d& q) const {
  const double yaw = zero_yaw_rad_ + q[0];
  const Eigen::Vector3d x_leg(std::cos(yaw), std::sin(yaw), 0.0);
  return std::cos(q[1] + q[2]) * x_leg - std::sin(q[1] + q[2]) * Eigen::Vector3d::UnitZ();
}

double LegKinematics::ankleTilt_rad(const Eigen::Vector3d& q, const Eigen::Vector3d& n_base) const {
  const double c = tibiaDirection_base(q).dot(-n_base.normalized());
  return std::acos(std::clamp(c, -1.0, 1.0));
}

bool LegKinematics::withinPlanningLimits(const Eigen::Vector3d& q) const {
  const double m = geometry_.joint_limit_margin_rad;
  return ((q - geometry_.limits.lower_rad).array() >= m).all() &&
         ((geometry_.limits.upper_rad - q).array() >= m).all();
}

std::array<LegCollisionShape, 4> LegKinematics::collisionShapes_base(
    const Eigen::Vector3d& q) const {
  const Eigen::Vector3d hip = hipPitch_base(q), knee = knee_base(q), ankle = ankle_base(q);
  return {LegCollisionShape{hip, knee, geometry_.femur_radius_m},
          LegCollisionShape{knee, ankle, geometry_.tibia_radius_m},
          LegCollisionShape{hip, hip, geometry_.joint_actuator_radius_m},
          LegCollisionShape{knee, knee, geometry_.joint_actuator_radius_m}};
}

bool LegKinematics::ankleTiltOk(const Eigen::Vector3d& q, const Eigen::Vector3d& n_base) const {
  return ankleTilt_rad(q, n_base) <= geometry_.ankle_tilt_limit_rad;
}

Eigen::Vector3d LegKinematics::jointTorques(const Eigen::Vector3d& q,
                                            const Eigen::Vector3d& f_base) const {
  return jacobian(q).transpose() * f_base;
}

bool LegKinematics::torquesWithinLimits(const Eigen::Vector3d& tau) const {
  return (tau.array().abs() <= geometry_.limits.max_torque_Nm.array()).all();
}

}  // namespace ferroclimb

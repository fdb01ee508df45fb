#include "planner_checks.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>

namespace ferroclimb::planner_detail {
namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr std::array<bool, kNumLegs> kAllContinuous = {true, true, true, true};

double rotationAngle(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle();
}
}  // namespace

MapWorld::MapWorld(const RobotModel& robot, const SurfaceMap& map,
                   const FootholdPlannerConfig& config)
    : robot_(robot), map_(map), config_(config) {}

LegEvaluation MapWorld::legAt(const Eigen::Isometry3d& T, Leg leg, const Foothold& f,
                              const Eigen::Vector3d* q_prev) const {
  LegEvaluation ev = legKinematics(T, leg, f, q_prev);
  if (ev.ok && !legFree(T, leg, ev.q)) {
    ev.ok = false;
    ev.reason = RejectReason::kCollision;
  }
  return ev;
}

bool MapWorld::legFree(const Eigen::Isometry3d& T, Leg leg, const Eigen::Vector3d& q) const {
  const LegKinematics& kin = robot_.leg(leg);
  const Eigen::Vector3d hip = T * kin.hipPitch_base(q);
  const Eigen::Vector3d knee = T * kin.knee_base(q);
  const Eigen::Vector3d ankle = T * kin.ankle_base(q);
  return map_.segmentFree(hip, knee) && map_.segmentFree(knee, ankle);
}

LegEvaluation MapWorld::legKinematics(const Eigen::Isometry3d& T, Leg leg, const Foothold& f,
                                      const Eigen::Vector3d* q_prev) const {
  LegEvaluation ev;
  const LegKinematics& kin = robot_.leg(leg);
  const Eigen::Matrix3d Rt = T.linear().transpose();
  const Eigen::Vector3d n_base = Rt * f.n_world;
  const Eigen::Vector3d p_base = Rt * (f.p_world - T.translation());
  const IkResult ik = kin.inverseFoot(p_base, n_base);
  if (ik.status != IkStatus::kOk) {
    ev.reason = RejectReason::kUnreachable;
    return ev;
  }
  const double limit = kin.geometry().ankle_tilt_limit_rad;
  const Eigen::Vector3d* chosen = nullptr;
  double tilt = 0.0;
  if (q_prev) {
    // A leg in stance keeps its branch: the valid solution nearest to where it was.
    double best = std::numeric_limits<double>::infinity();
    bool tilt_only = false;
    for (const IkSolution& s : ik.solutions) {
      if (!s.within_limits) continue;
      const double t = kin.ankleTilt_rad(s.q, n_base);
      if (t > limit) {
        tilt_only = true;
        continue;
      }
      const double d = (s.q - *q_prev).norm();
      if (d < best) {
        best = d;
        chosen = &s.q;
        tilt = t;
      }
    }
    if (!chosen || best > config_.max_joint_jump_rad) {
      ev.reason = !chosen && tilt_only ? RejectReason::kTilt : RejectReason::kUnreachable;
      return ev;
    }
  } else {
    // The preferred branch first, then any other within limits whose tilt is fine.
    tilt = kin.ankleTilt_rad(ik.q, n_base);
    if (tilt <= limit) {
      chosen = &ik.q;
    } else {
      for (const IkSolution& s : ik.solutions) {
        if (!s.within_limits) continue;
        const double t = kin.ankleTilt_rad(s.q, n_base);
        if (t <= limit) {
          chosen = &s.q;
          tilt = t;
          break;
        }
      }
    }
  }
  if (!chosen) {
    ev.reason = RejectReason::kTilt;
    return ev;
  }
  ev.q = *chosen;
  ev.tilt_margin_rad = limit - tilt;
  ev.ok = true;
  return ev;
}

bool MapWorld::legReachable(const Eigen::Isometry3d& T, Leg leg, const Foothold& f) const {
  const LegKinematics& kin = robot_.leg(leg);
  const Eigen::Matrix3d Rt = T.linear().transpose();
  const Eigen::Vector3d n_base = Rt * f.n_world;
  const IkResult ik = kin.inverseFoot(Rt * (f.p_world - T.translation()), n_base);
  if (ik.status != IkStatus::kOk) return false;
  for (const IkSolution& s : ik.solutions) {
    if (s.within_limits && kin.ankleTilt_rad(s.q, n_base) <= kin.geometry().ankle_tilt_limit_rad)
      return true;
  }
  return false;
}

bool MapWorld::liftReachable(const Eigen::Isometry3d& T, Leg leg, const Foothold& f) const {
  const double up = robot_.legGeometry().foot_length_m + config_.swing_clearance_m;
  return robot_.leg(leg).inverse(T.inverse() * (f.p_world + up * f.n_world)).status ==
         IkStatus::kOk;
}

bool MapWorld::bodyFree(const Eigen::Isometry3d& T) const {
  return map_.boxFree(
      T, robot_.bodySize_m() + Eigen::Vector3d::Constant(2 * config_.body_clearance_m));
}

StanceEvaluation MapWorld::evaluateStance(const PlanStance& stance,
                                          const std::array<bool, kNumLegs>& support,
                                          const Eigen::Vector3d& gravity_world,
                                          const StaticStabilityChecker& stability,
                                          const std::array<bool, kNumLegs>& continuous) const {
  return evaluate(stance, support, gravity_world, stability, continuous, true);
}

StanceEvaluation MapWorld::evaluateStart(const PlanStance& stance,
                                         const Eigen::Vector3d& gravity_world,
                                         const StaticStabilityChecker& stability) const {
  return evaluate(stance, {true, true, true, true}, gravity_world, stability, {}, false);
}

StanceEvaluation MapWorld::evaluate(const PlanStance& stance,
                                    const std::array<bool, kNumLegs>& support,
                                    const Eigen::Vector3d& gravity_world,
                                    const StaticStabilityChecker& stability,
                                    const std::array<bool, kNumLegs>& continuous,
                                    bool margin_floors) const {
  StanceEvaluation ev;
  ev.q = stance.q;
  ev.tilt_margin_rad = std::numeric_limits<double>::infinity();
  if (!bodyFree(stance.T_world_base)) {
    ev.failure = RejectReason::kCollision;
    ev.reason = "body collides with the structure";
    return ev;
  }
  std::array<FootContact, kNumLegs> contacts;
  for (int i = 0; i < kNumLegs; ++i) {
    contacts[i] = {stance.feet[i].p_world, stance.feet[i].n_world, stance.feet[i].quality};
    if (!support[i]) continue;
    const LegEvaluation leg = legAt(stance.T_world_base, kAllLegs[i], stance.feet[i],
                                    continuous[i] ? &stance.q[i] : nullptr);
    if (!leg.ok) {
      ev.failure = leg.reason;
      ev.reason = "leg " + toString(kAllLegs[i]) + ": " + toString(leg.reason);
      return ev;
    }
    ev.q[i] = leg.q;
    ev.tilt_margin_rad = std::min(ev.tilt_margin_rad, leg.tilt_margin_rad);
  }
  const StaticStabilityResult f =
      stability.evaluate(stance.T_world_base, ev.q, contacts, support, gravity_world);
  ev.stability_margin = f.stability_margin;
  ev.adhesion_margin = f.adhesion_margin;
  const bool below_floors = margin_floors && (f.stability_margin < config_.min_stability_margin ||
                                              f.adhesion_margin < config_.min_adhesion_margin);
  if (!f.feasible || below_floors) {
    ev.failure = RejectReason::kForce;
    ev.reason = !f.feasible ? "no static force distribution (" + toString(f.failure) + ")"
                            : "margins too small (stability " + std::to_string(f.stability_margin) +
                                  ", adhesion " + std::to_string(f.adhesion_margin) + ")";
    return ev;
  }
  ev.ok = true;
  return ev;
}

StanceEvaluation MapWorld::evaluateShift(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b,
                                         const PlanStance& feet,
                                         const Eigen::Vector3d& gravity_world,
                                         const StaticStabilityChecker& stability) const {
  const double dist = (b.translation() - a.translation()).norm();
  const double angle = rotationAngle(a, b);
  // Every centimetre / 2°, as the checker samples (at 2 cm / 3° an ankle tilt past its limit
  // between two samples slipped through on a long corner shift).
  const int n =
      std::max(1, static_cast<int>(std::ceil(std::max(dist / 0.01, angle / (2.0 * kPi / 180)))));
  StanceEvaluation worst;
  worst.ok = true;
  worst.stability_margin = worst.adhesion_margin = worst.tilt_margin_rad =
      std::numeric_limits<double>::infinity();
  PlanStance s = feet;
  for (int k = 1; k <= n; ++k) {
    s.T_world_base = interpolateBodyPose(a, b, static_cast<double>(k) / n);
    const StanceEvaluation ev =
        evaluateStance(s, {true, true, true, true}, gravity_world, stability, kAllContinuous);
    if (!ev.ok) return ev;
    s.q = ev.q;
    worst.q = ev.q;
    worst.stability_margin = std::min(worst.stability_margin, ev.stability_margin);
    worst.adhesion_margin = std::min(worst.adhesion_margin, ev.adhesion_margin);
    worst.tilt_margin_rad = std::min(worst.tilt_margin_rad, ev.tilt_margin_rad);
  }
  return worst;
}

std::optional<RejectReason> MapWorld::swingProblem(const Eigen::Isometry3d& T, Leg leg,
                                                   const Foothold& from, const Foothold& to,
                                                   double clearance_m) const {
  const double L = robot_.legGeometry().foot_length_m;
  const double h = clearance_m;
  const Eigen::Vector3d a0 = from.p_world + L * from.n_world;
  const Eigen::Vector3d a1 = a0 + h * from.n_world;
  const Eigen::Vector3d b0 = to.p_world + L * to.n_world;
  const Eigen::Vector3d b1 = b0 + h * to.n_world;
  // The magnet face clears the surfaces on the way across.
  if (!map_.segmentFree(from.p_world + h * from.n_world, to.p_world + h * to.n_world))
    return RejectReason::kCollision;
  const LegKinematics& kin = robot_.leg(leg);
  const Eigen::Isometry3d Tinv = T.inverse();
  const std::array<std::pair<Eigen::Vector3d, Eigen::Vector3d>, 3> segments = {
      std::make_pair(a0, a1), std::make_pair(a1, b1), std::make_pair(b1, b0)};
  for (const auto& [p, q] : segments) {
    if (!map_.segmentFree(p, q)) return RejectReason::kCollision;
    // Every centimetre, as the checker samples (at 2 cm a joint limit between two samples slipped
    // through).
    const int n = std::max(1, static_cast<int>(std::ceil((q - p).norm() / 0.01)));
    for (int k = 0; k <= n; ++k) {
      const Eigen::Vector3d x = p + (q - p) * (static_cast<double>(k) / n);
      const IkResult ik = kin.inverse(Tinv * x);
      if (ik.status != IkStatus::kOk) return RejectReason::kUnreachable;
      // The leg's links clear the structure too (a knee swung into the wall of a corner).
      if (!legFree(T, leg, ik.q)) return RejectReason::kCollision;
    }
  }
  return std::nullopt;
}

}  // namespace ferroclimb::planner_detail

#include "ferroclimb/core/pad_landing.h"

#include <cmath>
#include <limits>

namespace ferroclimb {
namespace {

/// The IK solution within the limits closest to `near`; false if there is none.
bool closestSolution(const LegKinematics& leg, const Eigen::Vector3d& p_base_ankle,
                     const Eigen::Vector3d& near, Eigen::Vector3d* q) {
  const IkResult ik = leg.inverse(p_base_ankle);
  double best = std::numeric_limits<double>::infinity();
  for (const IkSolution& s : ik.solutions) {
    if (!s.within_limits) continue;
    const double d = (s.q - near).squaredNorm();
    if (d < best) {
      best = d;
      *q = s.q;
    }
  }
  return std::isfinite(best);
}

}  // namespace

PadLanding padRoll(const Eigen::Vector3d& ankle_world, const Eigen::Vector3d& pad_axis_world,
                   const Eigen::Vector3d& n_world, double pad_radius_m, double foot_length_m) {
  PadLanding out;
  out.ok = true;
  out.ankle_world = ankle_world;
  const Eigen::Vector3d n = n_world.normalized();
  const Eigen::Vector3d a = pad_axis_world.normalized();
  const Eigen::Vector3d k = a.cross(n);
  out.tilt_rad = std::atan2(k.norm(), a.dot(n));
  const Eigen::Vector3d face = ankle_world - foot_length_m * a;
  if (k.norm() < 1e-9) {  // flat (or upside down: no edge is lowest)
    out.pivot_world = face;
    return out;
  }
  out.axis_world = k.normalized();
  // The face's direction most against n: towards the edge that touches.
  const Eigen::Vector3d low = -(n - n.dot(a) * a).normalized();
  out.pivot_world = face + pad_radius_m * low;
  return out;
}

PadLanding padLanding(const LegKinematics& leg, const Eigen::Isometry3d& T_world_base,
                      const Eigen::Vector3d& p_foot_world, const Eigen::Vector3d& n_world,
                      double pad_radius_m, const Eigen::Vector3d& q_flat) {
  const double L = leg.geometry().foot_length_m;
  const Eigen::Vector3d n = n_world.normalized();
  const Eigen::Vector3d flat = p_foot_world + L * n;
  const Eigen::Isometry3d T_base_world = T_world_base.inverse();
  const Eigen::Matrix3d& R = T_world_base.linear();
  PadLanding out;
  out.ankle_world = flat;
  out.q = q_flat;
  // The touchdown posture decides the tilt, which decides the touchdown posture: a fixed point a
  // few centimetres from the flat stance, settled here to a micrometre (the tilt changes little
  // over those centimetres, so a handful of iterations do).
  Eigen::Vector3d q = q_flat;
  if (!closestSolution(leg, T_base_world * flat, q_flat, &q)) return out;
  auto rollOf = [&](const Eigen::Vector3d& q_now, PadLanding* r) {
    const Eigen::Vector3d a = -(R * leg.tibiaDirection_base(q_now)).normalized();
    const Eigen::Vector3d k = a.cross(n);
    r->tilt_rad = std::atan2(k.norm(), a.dot(n));
    r->axis_world.setZero();
    r->pivot_world = p_foot_world;
    if (k.norm() < 1e-9) return flat;
    r->axis_world = k.normalized();
    // Flat, the touching edge lies on the side the roll comes from: n × axis.
    r->pivot_world = p_foot_world + pad_radius_m * n.cross(r->axis_world);
    return Eigen::Vector3d(r->pivot_world + Eigen::AngleAxisd(-r->tilt_rad, r->axis_world) *
                                                (flat - r->pivot_world));
  };
  Eigen::Vector3d ankle = flat;
  for (int iteration = 0; iteration < 30; ++iteration) {
    const Eigen::Vector3d next = rollOf(q, &out);
    Eigen::Vector3d q_next = q;
    if (!closestSolution(leg, T_base_world * next, q, &q_next)) return out;
    const double moved = (next - ankle).norm();
    ankle = next;
    q = q_next;
    if (moved < 1e-6) {
      // The roll as the touchdown posture itself gives it.
      rollOf(q, &out);
      out.ankle_world = ankle;
      out.q = q;
      out.ok = true;
      return out;
    }
  }
  return out;  // no fixed point: not a landing the gait can aim at
}

PadLanding padLanding(const LegKinematics& leg, const Eigen::Isometry3d& T_world_base,
                      const Eigen::Vector3d& p_foot_world, const Eigen::Vector3d& n_world,
                      double pad_radius_m) {
  const Eigen::Vector3d flat = p_foot_world + leg.geometry().foot_length_m * n_world.normalized();
  const IkResult ik = leg.inverse(T_world_base.inverse() * flat);
  if (ik.status != IkStatus::kOk) return PadLanding{};
  return padLanding(leg, T_world_base, p_foot_world, n_world, pad_radius_m, ik.q);
}

}  // namespace ferroclimb

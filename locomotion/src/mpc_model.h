#pragma once
// The MPC's residuals, written once as templates: evaluated with doubles by the hand-written
// cost functions (which add their own Jacobians) and with ceres::Jet by the autodiff ones, so
// both variants minimise exactly the same cost.
//
// Parameter layout. State (ambient 25): p_world_base (3), q_world_base as Eigen coefficients
// x, y, z, w (4), v_world_base (3), w_base (3), joints (12). Its tangent (24) is p, δ, v, w,
// joints, where δ is Ceres' EigenQuaternionManifold increment: q ← [cos|δ|, sin|δ| δ/|δ|] ⊗ q, a
// world-frame rotation by 2δ. Input (24): contact forces on the feet, world frame (4 × 3), joint
// velocities (12).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cmath>

#include "ferroclimb/core/legs.h"

namespace ferroclimb::mpc {

constexpr int kStateSize = 25;
constexpr int kStateTangentSize = 24;
constexpr int kInputSize = 24;
constexpr int kDynamicsRows = 24;
constexpr int kKnotRows = 108;
// Offsets in the state and its tangent.
constexpr int kP = 0, kQuat = 3, kV = 7, kW = 10, kJ = 13;   // ambient
constexpr int kTP = 0, kTR = 3, kTV = 6, kTW = 9, kTJ = 12;  // tangent
constexpr int kUF = 0, kUDq = 12;                            // input
// Rows of the knot residual.
constexpr int kRowTrack = 0;        // 24: state tracking, in tangent order
constexpr int kRowForce = 24;       // 12: force tracking (target or zero in swing)
constexpr int kRowJointVel = 36;    // 12: joint velocity towards zero
constexpr int kRowFoot = 48;        // 12: ankle on its foothold / trajectory
constexpr int kRowCone = 60;        // 4: friction cone with adhesion
constexpr int kRowPull = 64;        // 4: normal pull within adhesion
constexpr int kRowTouchdown = 68;   // 4: minimum push after touchdown
constexpr int kRowTorque = 72;      // 12
constexpr int kRowSpeed = 84;       // 12
constexpr int kRowJointRange = 96;  // 12

/// One leg's kinematics as the templates need it (mirrors LegKinematics).
struct LegParams {
  Eigen::Vector3d p_base_hip = Eigen::Vector3d::Zero();
  double zero_yaw_rad = 0.0;
  double coxa_m = 0.0, femur_m = 0.0, tibia_m = 0.0, foot_m = 0.0;
};

/// Robot data shared by every knot.
struct ModelParams {
  std::array<LegParams, kNumLegs> legs;
  Eigen::Matrix<double, 12, 1> q_lower, q_upper;  ///< joint range shrunk by the margin
  Eigen::Matrix<double, 12, 1> dq_max;            ///< speed limit less the margin
  Eigen::Matrix<double, 12, 1> tau_max;           ///< torque limit less the margin
};

struct KnotLeg {
  bool stance = true;
  Eigen::Vector3d p_world_ankle_target = Eigen::Vector3d::Zero();
  Eigen::Vector3d n_world = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d n_base_ref = Eigen::Vector3d::UnitZ();  ///< for the contact point's lever arm
  Eigen::Vector3d f_ref = Eigen::Vector3d::Zero();
  double adhesion_N = 0.0;       ///< allowed normal pull
  double cone_adhesion_N = 0.0;  ///< the friction cone's shift (the magnet's holding force)
  double mu = 0.5;
  double min_push_N = 0.0;  ///< touchdown bound (used when s_touchdown > 0)
  double s_force = 0.0, s_foot = 0.0, s_cone = 0.0, s_touchdown = 0.0;
};

/// Everything one knot's residuals need; rewritten in place every tick.
struct KnotData {
  double dt = 0.0;  ///< to the next knot (0 at the terminal knot)
  // Composite rigid body (robot + payload) at this knot's reference joints.
  double mass_kg = 1.0;
  Eigen::Vector3d com_base = Eigen::Vector3d::Zero();
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d inertia_inv = Eigen::Matrix3d::Identity();
  Eigen::Vector3d gravity = Eigen::Vector3d(0, 0, -9.81);
  // Reference state.
  Eigen::Vector3d p_ref = Eigen::Vector3d::Zero();
  Eigen::Vector4d q_ref = Eigen::Vector4d(0, 0, 0, 1);  ///< x, y, z, w
  Eigen::Vector3d v_ref = Eigen::Vector3d::Zero(), w_ref = Eigen::Vector3d::Zero();
  Eigen::Matrix<double, 12, 1> qj_ref = Eigen::Matrix<double, 12, 1>::Zero();
  std::array<KnotLeg, kNumLegs> legs;
  // Square roots of the weights, the stage ones times sqrt(dt).
  double s_p = 0, s_r = 0, s_v = 0, s_w = 0, s_j = 0, s_dq = 0;
  double s_tau = 0, s_speed = 0, s_range = 0;
  double d_p = 0, d_r = 0, d_v = 0, d_w = 0, d_j = 0;  ///< dynamics defects
  double friction_eps_N = 1.0;
  double cone_margin_N = 0.0;
};

template <typename T>
using Vec3 = Eigen::Matrix<T, 3, 1>;

/// Hamilton product of quaternions stored x, y, z, w.
template <typename T>
void quatMultiply(const T* a, const T* b, T* out) {
  out[0] = a[3] * b[0] + a[0] * b[3] + a[1] * b[2] - a[2] * b[1];
  out[1] = a[3] * b[1] - a[0] * b[2] + a[1] * b[3] + a[2] * b[0];
  out[2] = a[3] * b[2] + a[0] * b[1] - a[1] * b[0] + a[2] * b[3];
  out[3] = a[3] * b[3] - a[0] * b[0] - a[1] * b[1] - a[2] * b[2];
}

/// Rotation matrix of a unit quaternion stored x, y, z, w.
template <typename T>
Eigen::Matrix<T, 3, 3> quatToMatrix(const T* q) {
  const T x = q[0], y = q[1], z = q[2], w = q[3];
  Eigen::Matrix<T, 3, 3> R;
  R(0, 0) = T(1) - T(2) * (y * y + z * z);
  R(0, 1) = T(2) * (x * y - z * w);
  R(0, 2) = T(2) * (x * z + y * w);
  R(1, 0) = T(2) * (x * y + z * w);
  R(1, 1) = T(1) - T(2) * (x * x + z * z);
  R(1, 2) = T(2) * (y * z - x * w);
  R(2, 0) = T(2) * (x * z - y * w);
  R(2, 1) = T(2) * (y * z + x * w);
  R(2, 2) = T(1) - T(2) * (x * x + y * y);
  return R;
}

/// Quaternion of the rotation vector theta (angle |theta|), stored x, y, z, w.
template <typename T>
void quatExp(const Vec3<T>& theta, T* q) {
  const T phi2 = theta.squaredNorm();
  T s, c;
  if (phi2 < T(1e-12)) {
    s = T(0.5) - phi2 / T(48.0);
    c = T(1) - phi2 / T(8.0);
  } else {
    using std::cos;
    using std::sin;
    using std::sqrt;
    const T phi = sqrt(phi2);
    s = sin(phi / T(2)) / phi;
    c = cos(phi / T(2));
  }
  q[0] = s * theta[0];
  q[1] = s * theta[1];
  q[2] = s * theta[2];
  q[3] = c;
}

/// 2·vec(a ⊗ b⁻¹) on the hemisphere w ≥ 0: the rotation vector of a b⁻¹ to first order.
template <typename T>
Vec3<T> quatError(const T* a, const T* b) {
  const T b_inv[4] = {-b[0], -b[1], -b[2], b[3]};
  T e[4];
  quatMultiply(a, b_inv, e);
  const T sign = e[3] < T(0) ? T(-2) : T(2);
  return Vec3<T>(sign * e[0], sign * e[1], sign * e[2]);
}

/// Ankle centre in the base frame (LegKinematics::ankle_base).
template <typename T>
Vec3<T> ankleBase(const LegParams& leg, const T* q) {
  using std::cos;
  using std::sin;
  const T yaw = T(leg.zero_yaw_rad) + q[0];
  const T u = T(leg.coxa_m) + T(leg.femur_m) * cos(q[1]) + T(leg.tibia_m) * cos(q[1] + q[2]);
  const T v = -(T(leg.femur_m) * sin(q[1]) + T(leg.tibia_m) * sin(q[1] + q[2]));
  return Vec3<T>(T(leg.p_base_hip.x()) + u * cos(yaw), T(leg.p_base_hip.y()) + u * sin(yaw),
                 T(leg.p_base_hip.z()) + v);
}

/// Joint torques τ = J(q)ᵀ g for the force g (base frame) the foot exerts on the environment.
template <typename T>
Vec3<T> legTorques(const LegParams& leg, const T* q, const Vec3<T>& g) {
  using std::cos;
  using std::sin;
  const T yaw = T(leg.zero_yaw_rad) + q[0];
  const T cy = cos(yaw), sy = sin(yaw);
  const T s2 = sin(q[1]), c2 = cos(q[1]), s23 = sin(q[1] + q[2]), c23 = cos(q[1] + q[2]);
  const T l1(leg.femur_m), l2(leg.tibia_m);
  const T u = T(leg.coxa_m) + l1 * c2 + l2 * c23;
  const T gx = cy * g[0] + sy * g[1];   // along the leg
  const T gd = -sy * g[0] + cy * g[1];  // across it
  return Vec3<T>(u * gd, (-l1 * s2 - l2 * s23) * gx - (l1 * c2 + l2 * c23) * g[2],
                 -l2 * s23 * gx - l2 * c23 * g[2]);
}

/// `v − clamp(v, lo, hi)`: how far v is outside [lo, hi].
template <typename T>
T outside(const T& v, double lo, double hi) {
  if (v > T(hi)) return v - T(hi);
  if (v < T(lo)) return v - T(lo);
  return T(0);
}

/// max(0, bound − h): how far h falls short of bound.
template <typename T>
T shortfall(const T& h, double bound) {
  return h < T(bound) ? T(bound) - h : T(0);
}

/// Dynamics defect of the interval from x to x1 under input u (multiple shooting): x1 ⊟ F(x, u).
template <typename T>
void dynamicsResidual(const ModelParams& model, const KnotData& k, const T* x, const T* u,
                      const T* x1, T* r) {
  const T dt(k.dt);
  const Eigen::Matrix<T, 3, 3> R = quatToMatrix(x + kQuat);
  Vec3<T> f_sum = Vec3<T>::Zero();
  Vec3<T> torque = Vec3<T>::Zero();
  for (int i = 0; i < kNumLegs; ++i) {
    const Vec3<T> f(u[kUF + 3 * i], u[kUF + 3 * i + 1], u[kUF + 3 * i + 2]);
    f_sum += f;
    const Vec3<T> lever = ankleBase(model.legs[i], x + kJ + 3 * i) -
                          (model.legs[i].foot_m * k.legs[i].n_base_ref + k.com_base).cast<T>();
    torque += lever.cross(R.transpose() * f);
  }
  const Vec3<T> a = f_sum / T(k.mass_kg) + k.gravity.cast<T>();
  const Vec3<T> p(x[kP], x[kP + 1], x[kP + 2]), v(x[kV], x[kV + 1], x[kV + 2]);
  const Vec3<T> w(x[kW], x[kW + 1], x[kW + 2]);
  const Vec3<T> p_pred = p + dt * v + T(0.5) * dt * dt * a;
  const Vec3<T> v_pred = v + dt * a;
  const Eigen::Matrix<T, 3, 3> I = k.inertia.cast<T>();
  const Vec3<T> w_pred = w + dt * (k.inertia_inv.cast<T>() * (torque - w.cross(I * w)));
  T dq_rot[4], q_pred[4];
  quatExp<T>(dt * w, dq_rot);
  quatMultiply(x + kQuat, dq_rot, q_pred);
  const Vec3<T> e_rot = quatError(x1 + kQuat, q_pred);
  for (int j = 0; j < 3; ++j) {
    r[kTP + j] = T(k.d_p) * (x1[kP + j] - p_pred[j]);
    r[kTR + j] = T(k.d_r) * e_rot[j];
    r[kTV + j] = T(k.d_v) * (x1[kV + j] - v_pred[j]);
    r[kTW + j] = T(k.d_w) * (x1[kW + j] - w_pred[j]);
  }
  for (int j = 0; j < kNumJoints; ++j) {
    r[kTJ + j] = T(k.d_j) * (x1[kJ + j] - x[kJ + j] - dt * u[kUDq + j]);
  }
}

/// Stage cost and barriers of one knot. `u` may be null (terminal knot: input rows are zero).
template <typename T>
void knotResidual(const ModelParams& model, const KnotData& k, const T* x, const T* u, T* r) {
  for (int i = 0; i < kKnotRows; ++i) r[i] = T(0);
  const Eigen::Matrix<T, 3, 3> R = quatToMatrix(x + kQuat);
  const Vec3<T> p(x[kP], x[kP + 1], x[kP + 2]);
  const T q_ref[4] = {T(k.q_ref[0]), T(k.q_ref[1]), T(k.q_ref[2]), T(k.q_ref[3])};
  const Vec3<T> e_rot = quatError(x + kQuat, q_ref);
  for (int j = 0; j < 3; ++j) {
    r[kRowTrack + kTP + j] = T(k.s_p) * (x[kP + j] - T(k.p_ref[j]));
    r[kRowTrack + kTR + j] = T(k.s_r) * e_rot[j];
    r[kRowTrack + kTV + j] = T(k.s_v) * (x[kV + j] - T(k.v_ref[j]));
    r[kRowTrack + kTW + j] = T(k.s_w) * (x[kW + j] - T(k.w_ref[j]));
  }
  for (int j = 0; j < kNumJoints; ++j) {
    r[kRowTrack + kTJ + j] = T(k.s_j) * (x[kJ + j] - T(k.qj_ref[j]));
    r[kRowJointRange + j] = T(k.s_range) * outside(x[kJ + j], model.q_lower[j], model.q_upper[j]);
  }
  for (int i = 0; i < kNumLegs; ++i) {
    const KnotLeg& leg = k.legs[i];
    const Vec3<T> ankle = p + R * ankleBase(model.legs[i], x + kJ + 3 * i);
    for (int j = 0; j < 3; ++j) {
      r[kRowFoot + 3 * i + j] = T(leg.s_foot) * (ankle[j] - T(leg.p_world_ankle_target[j]));
    }
  }
  if (u == nullptr) return;
  for (int j = 0; j < kNumJoints; ++j) {
    r[kRowJointVel + j] = T(k.s_dq) * u[kUDq + j];
    r[kRowSpeed + j] = T(k.s_speed) * outside(u[kUDq + j], -model.dq_max[j], model.dq_max[j]);
  }
  for (int i = 0; i < kNumLegs; ++i) {
    const KnotLeg& leg = k.legs[i];
    const Vec3<T> f(u[kUF + 3 * i], u[kUF + 3 * i + 1], u[kUF + 3 * i + 2]);
    for (int j = 0; j < 3; ++j)
      r[kRowForce + 3 * i + j] = T(leg.s_force) * (f[j] - T(leg.f_ref[j]));
    const Vec3<T> n = leg.n_world.cast<T>();
    const T f_n = f.dot(n);
    if (leg.s_cone > 0.0) {
      using std::sqrt;
      const Vec3<T> f_t = f - f_n * n;
      const T h_cone = T(leg.mu) * (f_n + T(leg.cone_adhesion_N)) -
                       sqrt(f_t.squaredNorm() + T(k.friction_eps_N * k.friction_eps_N));
      r[kRowCone + i] = T(leg.s_cone) * shortfall(h_cone, k.cone_margin_N);
      r[kRowPull + i] = T(leg.s_cone) * shortfall(f_n + T(leg.adhesion_N), k.cone_margin_N);
    }
    if (leg.s_touchdown > 0.0) {
      r[kRowTouchdown + i] = T(leg.s_touchdown) * shortfall(f_n, leg.min_push_N + k.cone_margin_N);
    }
    const Vec3<T> tau = legTorques(model.legs[i], x + kJ + 3 * i, Vec3<T>(-(R.transpose() * f)));
    for (int j = 0; j < 3; ++j) {
      r[kRowTorque + 3 * i + j] =
          T(k.s_tau) * outside(tau[j], -model.tau_max[3 * i + j], model.tau_max[3 * i + j]);
    }
  }
}

}  // namespace ferroclimb::mpc

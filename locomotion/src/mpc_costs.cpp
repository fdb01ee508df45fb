#include "mpc_costs.h"

#include <ceres/autodiff_cost_function.h>
#include <ceres/jet.h>
#include <ceres/sized_cost_function.h>

namespace ferroclimb::mpc {
namespace {

using Mat3 = Eigen::Matrix3d;
using Vec3d = Eigen::Vector3d;
using TangentRow = Eigen::Matrix<double, 1, kStateTangentSize>;

Mat3 skew(const Vec3d& v) {
  Mat3 m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

/// d ankle_base / d q of one leg (LegKinematics::jacobian).
Mat3 legJacobian(const LegParams& leg, const double* q) {
  const double yaw = leg.zero_yaw_rad + q[0];
  const Vec3d x_leg(std::cos(yaw), std::sin(yaw), 0.0), dx_leg(-std::sin(yaw), std::cos(yaw), 0.0);
  const double s2 = std::sin(q[1]), c2 = std::cos(q[1]);
  const double s23 = std::sin(q[1] + q[2]), c23 = std::cos(q[1] + q[2]);
  const double l1 = leg.femur_m, l2 = leg.tibia_m;
  const double u = leg.coxa_m + l1 * c2 + l2 * c23;
  Mat3 J;
  J.col(0) = u * dx_leg;
  J.col(1) = (-l1 * s2 - l2 * s23) * x_leg - (l1 * c2 + l2 * c23) * Vec3d::UnitZ();
  J.col(2) = (-l2 * s23) * x_leg - (l2 * c23) * Vec3d::UnitZ();
  return J;
}

/// d τ / d q at fixed g for τ = J(q)ᵀ g (legTorques).
Mat3 legTorqueJointJacobian(const LegParams& leg, const double* q, const Vec3d& g) {
  const double yaw = leg.zero_yaw_rad + q[0];
  const double cy = std::cos(yaw), sy = std::sin(yaw);
  const double s2 = std::sin(q[1]), c2 = std::cos(q[1]);
  const double s23 = std::sin(q[1] + q[2]), c23 = std::cos(q[1] + q[2]);
  const double l1 = leg.femur_m, l2 = leg.tibia_m;
  const double u = leg.coxa_m + l1 * c2 + l2 * c23;
  const double a = -l1 * s2 - l2 * s23, b = l1 * c2 + l2 * c23;
  const double gx = cy * g[0] + sy * g[1], gd = -sy * g[0] + cy * g[1], gz = g[2];
  const double t12 = -l2 * c23 * gx + l2 * s23 * gz;
  Mat3 D;
  D << -u * gx, a * gd, -l2 * s23 * gd,  //
      a * gd, -b * gx - a * gz, t12,     //
      -l2 * s23 * gd, t12, t12;
  return D;
}

/// Writes the tangent Jacobian `J_tan` (rows × 24) of a state block as the ambient one (rows × 25).
template <int Rows>
void tangentToAmbient(const Eigen::Matrix<double, Rows, kStateTangentSize>& J_tan, const double* x,
                      double* out) {
  Eigen::Map<Eigen::Matrix<double, Rows, kStateSize, Eigen::RowMajor>> J(out);
  const Eigen::Matrix<double, 4, 3> P = quaternionPlusJacobian(x + kQuat);
  J.template middleCols<3>(kP) = J_tan.template middleCols<3>(kTP);
  J.template middleCols<4>(kQuat) = J_tan.template middleCols<3>(kTR) * P.transpose();
  J.template middleCols<18>(kV) = J_tan.template middleCols<18>(kTV);
}

// Quaternion (x, y, z, w) helpers in doubles.
Eigen::Vector4d quatProduct(const double* a, const double* b) {
  Eigen::Vector4d out;
  quatMultiply(a, b, out.data());
  return out;
}

/// For e = a ⊗ b⁻¹: its sign factor σ (±2) and, with e = (e_v, e_w), the tangent derivatives
/// of σ·e_v with respect to left increments of a (+) and of b (−).
struct QuatErrorDerivative {
  Vec3d value;
  Mat3 d_left_a;  ///< σ (e_w I − [e_v]×)
  Mat3 d_left_b;  ///< σ (−e_w I − [e_v]×)
};
QuatErrorDerivative quatErrorDerivative(const double* a, const double* b) {
  const double b_inv[4] = {-b[0], -b[1], -b[2], b[3]};
  const Eigen::Vector4d e = quatProduct(a, b_inv);
  const double sigma = e[3] < 0.0 ? -2.0 : 2.0;
  const Vec3d e_v = e.head<3>();
  QuatErrorDerivative out;
  out.value = sigma * e_v;
  out.d_left_a = sigma * (e[3] * Mat3::Identity() - skew(e_v));
  out.d_left_b = sigma * (-e[3] * Mat3::Identity() - skew(e_v));
  return out;
}

class DynamicsAnalytic final
    : public ceres::SizedCostFunction<kDynamicsRows, kStateSize, kInputSize, kStateSize> {
 public:
  DynamicsAnalytic(const ModelParams* model, const KnotData* knot) : model_(model), k_(knot) {}

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const double* x = parameters[0];
    const double* u = parameters[1];
    const double* x1 = parameters[2];
    dynamicsResidual(*model_, *k_, x, u, x1, residuals);
    if (jacobians == nullptr) return true;
    const KnotData& k = *k_;
    const double dt = k.dt;
    const Mat3 R = quatToMatrix(x + kQuat);
    const Vec3d w(x[kW], x[kW + 1], x[kW + 2]);
    const Mat3 I3 = Mat3::Identity();
    // Rotation defect: e = q1 ⊗ (q ⊗ Exp(dt w))⁻¹.
    double dq_rot[4], q_pred[4];
    quatExp<double>(dt * w, dq_rot);
    quatMultiply(x + kQuat, dq_rot, q_pred);
    const QuatErrorDerivative de = quatErrorDerivative(x1 + kQuat, q_pred);
    // d e / d w through Exp, by a 3-wide autodiff of the same expression (sign fixed at the value).
    Mat3 de_dw;
    {
      using J3 = ceres::Jet<double, 3>;
      Vec3<J3> theta;
      for (int j = 0; j < 3; ++j) theta[j] = J3(dt * w[j], j);
      J3 e_jet[4], qp[4], qx[4], q1[4];
      for (int j = 0; j < 4; ++j) {
        qx[j] = J3(x[kQuat + j]);
        q1[j] = J3(x1[kQuat + j]);
      }
      quatExp<J3>(theta, e_jet);
      quatMultiply(qx, e_jet, qp);
      const Vec3<J3> err = quatError(q1, qp);
      for (int r = 0; r < 3; ++r) de_dw.row(r) = dt * err[r].v.transpose();
    }
    if (jacobians[0] != nullptr || jacobians[1] != nullptr) {
      // Shared pieces of the angular dynamics.
      Mat3 d_torque_d_rot = Mat3::Zero();
      std::array<Vec3d, kNumLegs> lever, g;
      for (int i = 0; i < kNumLegs; ++i) {
        const Vec3d f(u[kUF + 3 * i], u[kUF + 3 * i + 1], u[kUF + 3 * i + 2]);
        g[i] = R.transpose() * f;
        lever[i] = ankleBase(model_->legs[i], x + kJ + 3 * i) -
                   model_->legs[i].foot_m * k.legs[i].n_base_ref - k.com_base;
        d_torque_d_rot += skew(lever[i]) * (2.0 * R.transpose() * skew(f));
      }
      if (jacobians[0] != nullptr) {
        Eigen::Matrix<double, kDynamicsRows, kStateTangentSize> J =
            Eigen::Matrix<double, kDynamicsRows, kStateTangentSize>::Zero();
        J.block<3, 3>(kTP, kTP) = -k.d_p * I3;
        J.block<3, 3>(kTP, kTV) = -k.d_p * dt * I3;
        J.block<3, 3>(kTR, kTR) = k.d_r * de.d_left_b;
        J.block<3, 3>(kTR, kTW) = k.d_r * de_dw;
        J.block<3, 3>(kTV, kTV) = -k.d_v * I3;
        const Vec3d Iw = k.inertia * w;
        J.block<3, 3>(kTW, kTR) = -k.d_w * dt * k.inertia_inv * d_torque_d_rot;
        J.block<3, 3>(kTW, kTW) =
            -k.d_w * (I3 - dt * k.inertia_inv * (skew(w) * k.inertia - skew(Iw)));
        for (int i = 0; i < kNumLegs; ++i) {
          J.block<3, 3>(kTW, kTJ + 3 * i) = k.d_w * dt * k.inertia_inv * skew(g[i]) *
                                            legJacobian(model_->legs[i], x + kJ + 3 * i);
        }
        J.block<12, 12>(kTJ, kTJ) = -k.d_j * Eigen::Matrix<double, 12, 12>::Identity();
        tangentToAmbient<kDynamicsRows>(J, x, jacobians[0]);
      }
      if (jacobians[1] != nullptr) {
        Eigen::Map<Eigen::Matrix<double, kDynamicsRows, kInputSize, Eigen::RowMajor>> J(
            jacobians[1]);
        J.setZero();
        for (int i = 0; i < kNumLegs; ++i) {
          J.block<3, 3>(kTP, kUF + 3 * i) = -k.d_p * 0.5 * dt * dt / k.mass_kg * I3;
          J.block<3, 3>(kTV, kUF + 3 * i) = -k.d_v * dt / k.mass_kg * I3;
          J.block<3, 3>(kTW, kUF + 3 * i) =
              -k.d_w * dt * k.inertia_inv * skew(lever[i]) * R.transpose();
        }
        J.block<12, 12>(kTJ, kUDq) = -k.d_j * dt * Eigen::Matrix<double, 12, 12>::Identity();
      }
    }
    if (jacobians[2] != nullptr) {
      Eigen::Matrix<double, kDynamicsRows, kStateTangentSize> J =
          Eigen::Matrix<double, kDynamicsRows, kStateTangentSize>::Zero();
      J.block<3, 3>(kTP, kTP) = k.d_p * I3;
      J.block<3, 3>(kTR, kTR) = k.d_r * de.d_left_a;
      J.block<3, 3>(kTV, kTV) = k.d_v * I3;
      J.block<3, 3>(kTW, kTW) = k.d_w * I3;
      J.block<12, 12>(kTJ, kTJ) = k.d_j * Eigen::Matrix<double, 12, 12>::Identity();
      tangentToAmbient<kDynamicsRows>(J, x1, jacobians[2]);
    }
    return true;
  }

 private:
  const ModelParams* model_;
  const KnotData* k_;
};

/// Stage (has_input) or terminal knot residual with hand-written Jacobians.
void knotJacobians(const ModelParams& model, const KnotData& k, const double* x, const double* u,
                   const double* r, double* jac_x, double* jac_u) {
  using KnotTangent = Eigen::Matrix<double, kKnotRows, kStateTangentSize>;
  KnotTangent Jx = KnotTangent::Zero();
  Eigen::Map<Eigen::Matrix<double, kKnotRows, kInputSize, Eigen::RowMajor>> Ju(jac_u, kKnotRows,
                                                                               kInputSize);
  const bool want_u = jac_u != nullptr && u != nullptr;
  if (want_u) Ju.setZero();
  const Mat3 R = quatToMatrix(x + kQuat);
  const Mat3 I3 = Mat3::Identity();
  Jx.block<3, 3>(kRowTrack + kTP, kTP) = k.s_p * I3;
  Jx.block<3, 3>(kRowTrack + kTR, kTR) =
      k.s_r * quatErrorDerivative(x + kQuat, k.q_ref.data()).d_left_a;
  Jx.block<3, 3>(kRowTrack + kTV, kTV) = k.s_v * I3;
  Jx.block<3, 3>(kRowTrack + kTW, kTW) = k.s_w * I3;
  for (int j = 0; j < kNumJoints; ++j) {
    Jx(kRowTrack + kTJ + j, kTJ + j) = k.s_j;
    if (r[kRowJointRange + j] != 0.0) Jx(kRowJointRange + j, kTJ + j) = k.s_range;
  }
  for (int i = 0; i < kNumLegs; ++i) {
    const double s = k.legs[i].s_foot;
    if (s == 0.0) continue;
    const Vec3d a_world = R * ankleBase(model.legs[i], x + kJ + 3 * i);
    Jx.block<3, 3>(kRowFoot + 3 * i, kTP) = s * I3;
    Jx.block<3, 3>(kRowFoot + 3 * i, kTR) = -2.0 * s * skew(a_world);
    Jx.block<3, 3>(kRowFoot + 3 * i, kTJ + 3 * i) =
        s * R * legJacobian(model.legs[i], x + kJ + 3 * i);
  }
  if (u != nullptr) {
    for (int i = 0; i < kNumLegs; ++i) {
      const KnotLeg& leg = k.legs[i];
      const Vec3d f(u[kUF + 3 * i], u[kUF + 3 * i + 1], u[kUF + 3 * i + 2]);
      const double* qi = x + kJ + 3 * i;
      // Torque rows touch x (orientation, joints) and u (force) where a bound is active.
      const Vec3d g = -(R.transpose() * f);
      const Mat3 JT = legJacobian(model.legs[i], qi).transpose();
      const Mat3 dtau_dq = legTorqueJointJacobian(model.legs[i], qi, g);
      const Mat3 dtau_drot = -2.0 * JT * R.transpose() * skew(f);
      const Mat3 dtau_df = -JT * R.transpose();
      for (int j = 0; j < 3; ++j) {
        const int row = kRowTorque + 3 * i + j;
        if (r[row] == 0.0) continue;
        Jx.block<1, 3>(row, kTR) = k.s_tau * dtau_drot.row(j);
        Jx.block<1, 3>(row, kTJ + 3 * i) = k.s_tau * dtau_dq.row(j);
        if (want_u) Ju.block<1, 3>(row, kUF + 3 * i) = k.s_tau * dtau_df.row(j);
      }
      if (!want_u) continue;
      Ju.block<3, 3>(kRowForce + 3 * i, kUF + 3 * i) = leg.s_force * I3;
      const Vec3d& n = leg.n_world;
      if (r[kRowCone + i] != 0.0) {
        const Vec3d f_t = f - f.dot(n) * n;
        const double norm = std::sqrt(f_t.squaredNorm() + k.friction_eps_N * k.friction_eps_N);
        Ju.block<1, 3>(kRowCone + i, kUF + 3 * i) =
            -leg.s_cone * (leg.mu * n - f_t / norm).transpose();
      }
      if (r[kRowPull + i] != 0.0) {
        Ju.block<1, 3>(kRowPull + i, kUF + 3 * i) = -leg.s_cone * n.transpose();
      }
      if (r[kRowTouchdown + i] != 0.0) {
        Ju.block<1, 3>(kRowTouchdown + i, kUF + 3 * i) = -leg.s_touchdown * n.transpose();
      }
    }
    if (want_u) {
      for (int j = 0; j < kNumJoints; ++j) {
        Ju(kRowJointVel + j, kUDq + j) = k.s_dq;
        if (r[kRowSpeed + j] != 0.0) Ju(kRowSpeed + j, kUDq + j) = k.s_speed;
      }
    }
  }
  if (jac_x != nullptr) tangentToAmbient<kKnotRows>(Jx, x, jac_x);
}

class KnotAnalytic final : public ceres::SizedCostFunction<kKnotRows, kStateSize, kInputSize> {
 public:
  KnotAnalytic(const ModelParams* model, const KnotData* knot) : model_(model), k_(knot) {}
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    knotResidual(*model_, *k_, parameters[0], parameters[1], residuals);
    if (jacobians != nullptr) {
      knotJacobians(*model_, *k_, parameters[0], parameters[1], residuals, jacobians[0],
                    jacobians[1]);
    }
    return true;
  }

 private:
  const ModelParams* model_;
  const KnotData* k_;
};

class TerminalAnalytic final : public ceres::SizedCostFunction<kKnotRows, kStateSize> {
 public:
  TerminalAnalytic(const ModelParams* model, const KnotData* knot) : model_(model), k_(knot) {}
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    knotResidual<double>(*model_, *k_, parameters[0], nullptr, residuals);
    if (jacobians != nullptr && jacobians[0] != nullptr) {
      knotJacobians(*model_, *k_, parameters[0], nullptr, residuals, jacobians[0], nullptr);
    }
    return true;
  }

 private:
  const ModelParams* model_;
  const KnotData* k_;
};

struct DynamicsFunctor {
  const ModelParams* model;
  const KnotData* k;
  template <typename T>
  bool operator()(const T* x, const T* u, const T* x1, T* r) const {
    dynamicsResidual(*model, *k, x, u, x1, r);
    return true;
  }
};

struct KnotFunctor {
  const ModelParams* model;
  const KnotData* k;
  template <typename T>
  bool operator()(const T* x, const T* u, T* r) const {
    knotResidual(*model, *k, x, u, r);
    return true;
  }
};

struct TerminalFunctor {
  const ModelParams* model;
  const KnotData* k;
  template <typename T>
  bool operator()(const T* x, T* r) const {
    knotResidual<T>(*model, *k, x, nullptr, r);
    return true;
  }
};

}  // namespace

Eigen::Matrix<double, 4, 3> quaternionPlusJacobian(const double* q) {
  const double x = q[0], y = q[1], z = q[2], w = q[3];
  Eigen::Matrix<double, 4, 3> P;
  P << w, z, -y,  //
      -z, w, x,   //
      y, -x, w,   //
      -x, -y, -z;
  return P;
}

std::unique_ptr<ceres::CostFunction> makeDynamicsCost(const ModelParams* model,
                                                      const KnotData* knot, bool analytic) {
  if (analytic) return std::make_unique<DynamicsAnalytic>(model, knot);
  return std::make_unique<ceres::AutoDiffCostFunction<DynamicsFunctor, kDynamicsRows, kStateSize,
                                                      kInputSize, kStateSize>>(
      new DynamicsFunctor{model, knot});
}

std::unique_ptr<ceres::CostFunction> makeKnotCost(const ModelParams* model, const KnotData* knot,
                                                  bool analytic) {
  if (analytic) return std::make_unique<KnotAnalytic>(model, knot);
  return std::make_unique<
      ceres::AutoDiffCostFunction<KnotFunctor, kKnotRows, kStateSize, kInputSize>>(
      new KnotFunctor{model, knot});
}

std::unique_ptr<ceres::CostFunction> makeTerminalCost(const ModelParams* model,
                                                      const KnotData* knot, bool analytic) {
  if (analytic) return std::make_unique<TerminalAnalytic>(model, knot);
  return std::make_unique<ceres::AutoDiffCostFunction<TerminalFunctor, kKnotRows, kStateSize>>(
      new TerminalFunctor{model, knot});
}

}  // namespace ferroclimb::mpc

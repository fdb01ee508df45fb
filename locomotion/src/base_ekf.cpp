#include "ferroclimb/locomotion/base_ekf.h"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>

#include "ferroclimb/core/skew.h"

namespace ferroclimb {
namespace {

Eigen::Quaterniond expQuaternion(const Eigen::Vector3d& theta) {
  const double angle = theta.norm();
  if (angle < 1e-12) {
    return Eigen::Quaterniond(1.0, 0.5 * theta.x(), 0.5 * theta.y(), 0.5 * theta.z()).normalized();
  }
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle, theta / angle));
}

Eigen::Vector3d jointsOf(const RobotMeasurement& m, Leg leg, bool velocity) {
  Eigen::Vector3d q;
  for (int j = 0; j < kJointsPerLeg; ++j) {
    const JointMeasurement& jm = m.joints[jointIndex(leg, j)];
    q[j] = velocity ? jm.velocity_rad_s : jm.position_rad;
  }
  return q;
}

}  // namespace

BaseEkfConfig BaseEkfConfig::fromRobot(const RobotModel& robot, double imu_noise_inflation) {
  const SensorParams& s = robot.sensors();
  BaseEkfConfig c;
  c.gyro_noise_density = imu_noise_inflation * s.imu.gyro_noise_density_rad_s_sqrt_hz;
  c.accel_noise_density = imu_noise_inflation * s.imu.accel_noise_density_m_s2_sqrt_hz;
  c.gyro_bias_walk_density = s.imu.gyroBiasWalkDensity();
  c.accel_bias_walk_density = s.imu.accelBiasWalkDensity();
  c.gyro_bias_prior_rad_s =
      std::hypot(s.imu.gyro_turn_on_bias_rad_s, s.imu.gyro_bias_instability_rad_s);
  c.accel_bias_prior_m_s2 =
      std::hypot(s.imu.accel_turn_on_bias_m_s2, s.imu.accel_bias_instability_m_s2);
  // A count's uniform quantisation error has σ = resolution / √12.
  c.encoder_noise_rad = s.joints.position_resolution_rad / std::sqrt(12.0);
  c.encoder_velocity_noise_rad_s = s.joints.velocity_noise_rad_s;
  return c;
}

BaseEkf::BaseEkf(const RobotModel& robot, const BaseEkfConfig& config,
                 const Eigen::Vector3d& gravity_world)
    : robot_(&robot), config_(config), g_world_(gravity_world) {
  pf_.fill(Eigen::Vector3d::Zero());
}

Eigen::Isometry3d BaseEkf::pose() const {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = q_.toRotationMatrix();
  T.translation() = p_;
  return T;
}

void BaseEkf::reset(const RobotMeasurement& m,
                    const std::array<Eigen::Vector3d, kNumLegs>& p_world_ankles) {
  // The rigid transform that carries the measured ankles (base frame) onto the known ones (world),
  // least squares (Umeyama, without scale).
  Eigen::Matrix<double, 3, kNumLegs> base, world;
  for (Leg leg : kAllLegs) {
    base.col(index(leg)) = robot_->leg(leg).ankle_base(jointsOf(m, leg, false));
    world.col(index(leg)) = p_world_ankles[index(leg)];
  }
  const Eigen::Matrix4d T = Eigen::umeyama(base, world, /*with_scaling=*/false);
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  q_ = Eigen::Quaterniond(R).normalized();
  p_ = T.topRightCorner<3, 1>();
  v_.setZero();
  bg_.setZero();
  ba_.setZero();
  w_ = m.imu.w_base_rad_s;
  pf_ = p_world_ankles;
  P_.setZero();
  const auto set = [&](int block, double sigma) {
    P_.block<3, 3>(block, block) = sigma * sigma * Eigen::Matrix3d::Identity();
  };
  set(kP, config_.initial_position_sigma_m);
  set(kV, config_.initial_velocity_sigma_m_s);
  set(kTheta, config_.initial_orientation_sigma_rad);
  set(kBg, std::max(config_.gyro_bias_prior_rad_s, 1e-9));
  set(kBa, std::max(config_.accel_bias_prior_m_s2, 1e-9));
  for (int i = 0; i < kNumLegs; ++i) set(kFeet + 3 * i, config_.initial_foot_sigma_m);
  t_ = m.time_s;
  started_ = true;
  refused_since_.fill(-1.0);
  refused_now_.fill(false);
  for (auto& row : pair_distance_) row.fill(NAN);
  on_plane_.fill(true);
  stats_ = BaseEkfStats();
}

void BaseEkf::propagate(const ImuMeasurement& imu, double dt) {
  const Eigen::Vector3d w = imu.w_base_rad_s - bg_;
  const Eigen::Vector3d a = imu.a_base_m_s2 - ba_;
  const Eigen::Matrix3d R = q_.toRotationMatrix();
  const Eigen::Vector3d a_world = R * a + g_world_;
  p_ += v_ * dt + 0.5 * a_world * dt * dt;
  v_ += a_world * dt;
  q_ = (q_ * expQuaternion(w * dt)).normalized();
  w_ = w;

  // P ← Φ P Φᵀ + Q with Φ = I + F dt: Φ P Φᵀ = P + dt (F P + (F P)ᵀ) + dt² F P Fᵀ. F has
  // rows only in the p, v and θ blocks (δṗ = δv, δv̇ = −R [a]× δθ − R δb_a,
  // δθ̇ = −[ω]× δθ − δb_g), so F P is its first nine rows A and F P Fᵀ = F Aᵀ its top-left 9 × 9.
  const Eigen::Matrix3d Ra = -R * skew(a), Wx = -skew(w);
  Eigen::Matrix<double, 9, kDim> A;
  A.middleRows<3>(kP) = P_.middleRows<3>(kV);
  A.middleRows<3>(kV).noalias() = Ra.lazyProduct(P_.middleRows<3>(kTheta));
  A.middleRows<3>(kV).noalias() -= R.lazyProduct(P_.middleRows<3>(kBa));
  A.middleRows<3>(kTheta).noalias() = Wx.lazyProduct(P_.middleRows<3>(kTheta));
  A.middleRows<3>(kTheta) -= P_.middleRows<3>(kBg);
  Eigen::Matrix<double, 9, 9> B;
  B.middleRows<3>(kP) = A.middleCols<3>(kV).transpose();
  B.middleRows<3>(kV).noalias() = Ra.lazyProduct(A.middleCols<3>(kTheta).transpose());
  B.middleRows<3>(kV).noalias() -= R.lazyProduct(A.middleCols<3>(kBa).transpose());
  B.middleRows<3>(kTheta).noalias() = Wx.lazyProduct(A.middleCols<3>(kTheta).transpose());
  B.middleRows<3>(kTheta) -= A.middleCols<3>(kBg).transpose();
  P_.topRows<9>() += dt * A;
  P_.leftCols<9>() += dt * A.transpose();
  P_.topLeftCorner<9, 9>() += (dt * dt) * B;
  const auto addNoise = [&](int block, double density) {
    P_.block<3, 3>(block, block).diagonal().array() += density * density * dt;
  };
  addNoise(kV, config_.accel_noise_density);
  addNoise(kTheta, config_.gyro_noise_density);
  addNoise(kBg, config_.gyro_bias_walk_density);
  addNoise(kBa, config_.accel_bias_walk_density);
  for (int i = 0; i < kNumLegs; ++i) addNoise(kFeet + 3 * i, config_.foot_creep_density);
}

template <int Rows>
double BaseEkf::correct(const Eigen::Matrix<double, Rows, 1>& y, const Jacobian<Rows>& H,
                        const Eigen::Matrix<double, Rows, Rows>& Rm, double gate) {
  // P Hᵀ and H P Hᵀ from H's nonzero blocks only; coefficient-wise products (at these sizes
  // Eigen's blocked matrix product spends more on packing than on arithmetic).
  Eigen::Matrix<double, kDim, Rows> PHt = Eigen::Matrix<double, kDim, Rows>::Zero();
  for (int k = 0; k < H.blocks; ++k) {
    PHt.noalias() += P_.template middleCols<3>(H.col[k]).lazyProduct(H.block[k].transpose());
  }
  Eigen::Matrix<double, Rows, Rows> S = Rm;
  for (int k = 0; k < H.blocks; ++k) {
    S.noalias() += H.block[k].lazyProduct(PHt.template middleRows<3>(H.col[k]));
  }
  const Eigen::Matrix<double, Rows, Rows> S_inv = S.inverse();
  const double nis = y.dot(S_inv * y);
  if (!std::isfinite(nis)) return nis;
  if (gate > 0.0 && nis > gate) return nis;
  const Eigen::Matrix<double, kDim, Rows> K = PHt.lazyProduct(S_inv);
  inject(K * y);
  P_.noalias() -= K.lazyProduct(PHt.transpose());
  return nis;
}

void BaseEkf::inject(const Vector& dx) {
  p_ += dx.segment<3>(kP);
  v_ += dx.segment<3>(kV);
  q_ = (q_ * expQuaternion(dx.segment<3>(kTheta))).normalized();
  bg_ += dx.segment<3>(kBg);
  ba_ += dx.segment<3>(kBa);
  for (int i = 0; i < kNumLegs; ++i) pf_[i] += dx.segment<3>(kFeet + 3 * i);
}

bool BaseEkf::forceHolds(Leg leg, const RobotMeasurement& m, const EkfFoot& foot) const {
  if (!(config_.force_check_margin > 0.0) || !foot.surface_known) return true;
  const Eigen::Vector3d q = jointsOf(m, leg, false);
  Eigen::Vector3d tau;
  for (int j = 0; j < kJointsPerLeg; ++j) tau[j] = m.joints[jointIndex(leg, j)].torque_Nm;
  const Eigen::Matrix3d R = q_.toRotationMatrix();
  tau -= robot_->legGravityTorques(leg, q, R.transpose() * g_world_);
  const Eigen::FullPivLU<Eigen::Matrix3d> lu(robot_->leg(leg).jacobian(q).transpose());
  if (!lu.isInvertible()) return true;  // a singular leg tells nothing of its force
  // The force the foot exerts on the surface; it pushes into it along −n.
  const Eigen::Vector3d f = R * Eigen::Vector3d(lu.solve(tau));
  const Eigen::Vector3d n = foot.n_world.normalized();
  const double push = -n.dot(f);
  const double shear = (f + push * n).norm();
  const double hold = std::max(0.0, foot.hold_N);
  const double margin = config_.force_check_margin;
  if (-push > margin * hold + 1e-9) return false;  // pulled off harder than the magnet holds
  return shear <= margin * robot_->magnet().friction_coefficient() * (hold + std::max(0.0, push));
}

bool BaseEkf::update(const RobotMeasurement& m, const std::array<EkfFoot, kNumLegs>& feet) {
  if (!started_) return false;
  const double dt = m.time_s - t_;
  if (!(dt > 0.0) || !std::isfinite(dt)) return false;
  t_ = m.time_s;
  propagate(m.imu, dt);

  const double sk2 = config_.kinematics_noise_m * config_.kinematics_noise_m;
  const double sq2 = config_.encoder_noise_rad * config_.encoder_noise_rad;
  const double sdq2 = config_.encoder_velocity_noise_rad_s * config_.encoder_velocity_noise_rad_s;
  const double sw = config_.gyro_noise_density / std::sqrt(dt);
  const double sfv2 = config_.foot_velocity_noise_m_s * config_.foot_velocity_noise_m_s;
  const double foot_length = robot_->legGeometry().foot_length_m;
  // Fixed feet form a rigid set: the distance between two fixed ankles, measured by the legs
  // alone (no pose in it), stays what it was when both were fixed. A foot whose distance to every
  // other fixed foot (two at least) has changed is moving: it tips over its pad's edge or slides.
  std::array<Eigen::Vector3d, kNumLegs> r_meas;
  for (Leg leg : kAllLegs)
    r_meas[index(leg)] = robot_->leg(leg).ankle_base(jointsOf(m, leg, false));
  std::array<bool, kNumLegs> moving{};
  for (int i = 0; i < kNumLegs; ++i) {
    if (!feet[i].fixed) {
      for (int j = 0; j < kNumLegs; ++j) pair_distance_[i][j] = pair_distance_[j][i] = NAN;
      continue;
    }
    int others = 0;
    double least_change = INFINITY;
    for (int j = 0; j < kNumLegs; ++j) {
      if (j == i || !feet[j].fixed) continue;
      const double d = (r_meas[i] - r_meas[j]).norm();
      if (std::isnan(pair_distance_[i][j])) pair_distance_[i][j] = pair_distance_[j][i] = d;
      least_change = std::min(least_change, std::abs(d - pair_distance_[i][j]));
      ++others;
    }
    moving[i] = others >= 2 && least_change > config_.rigidity_tolerance_m;
  }
  for (Leg leg : kAllLegs) {
    const int i = index(leg);
    refused_now_[i] = false;
    const EkfFoot& foot = feet[i];
    if (!foot.fixed) {
      refused_since_[i] = -1.0;
      continue;
    }
    const int f = kFeet + 3 * i;
    const Eigen::Vector3d q = jointsOf(m, leg, false), dq = jointsOf(m, leg, true);
    const Eigen::Vector3d& r = r_meas[i];
    const Eigen::Matrix3d J = robot_->leg(leg).jacobian(q);
    bool refused = false;
    if (moving[i]) {
      refused = true;
      ++stats_.moving_refusals[i];
    } else if (!forceHolds(leg, m, foot)) {
      refused = true;
      ++stats_.force_refusals[i];
    }
    double kinematic_nis = NAN;

    // The ankle where the legs measure it: z = Rᵀ (p_f − p).
    if (!refused) {
      const Eigen::Matrix3d Rt = q_.toRotationMatrix().transpose();
      const Eigen::Vector3d h = Rt * (pf_[i] - p_);
      Jacobian<3> H;
      H.add(kP, -Rt);
      H.add(kTheta, skew(h));
      H.add(f, Rt);
      const Eigen::Matrix3d Rm = sk2 * Eigen::Matrix3d::Identity() + sq2 * J * J.transpose();
      kinematic_nis = correct<3>(r - h, H, Rm, config_.gate_chi2);
      if (!(kinematic_nis <= config_.gate_chi2)) {
        refused = true;
        ++stats_.rejected_updates[i];
      }
    }
    // A held foot does not move: Rᵀ v − b_g × r = −ω_m × r − J q̇.
    if (!refused && foot.magnet_on) {
      const Eigen::Matrix3d Rt = q_.toRotationMatrix().transpose();
      const Eigen::Vector3d u = Rt * v_;
      const Eigen::Vector3d z = -m.imu.w_base_rad_s.cross(r) - J * dq;
      const Eigen::Vector3d h = u - bg_.cross(r);
      Jacobian<3> H;
      H.add(kV, Rt);
      H.add(kTheta, skew(u));
      H.add(kBg, skew(r));
      const Eigen::Matrix3d rx = skew(r);
      const Eigen::Matrix3d Rm = sfv2 * Eigen::Matrix3d::Identity() + sdq2 * J * J.transpose() +
                                 sw * sw * rx * rx.transpose();
      correct<3>(z - h, H, Rm, config_.gate_chi2);
    }
    // A pad flat on its surface holds its ankle one foot length above the plane. (A pad left on
    // its edge after landing stands a few millimetres higher — 5 mm at 20° —, inside the update's
    // gate; one that tips over or slides is refused by the rigidity check and not put back on its
    // plane until it lands again.) Only a foot whose kinematics agree with the estimate (its NIS
    // within the chi-square bound at p = 0.95) is taken to stand on its plane.
    if (!refused && foot.surface_known && on_plane_[i] && config_.use_surfaces &&
        kinematic_nis <= config_.surface_consistency_chi2) {
      const Eigen::Vector3d n = foot.n_world.normalized();
      Eigen::Matrix<double, 1, 1> y;
      y << foot_length - n.dot(pf_[i] - foot.p_world_face);
      Jacobian<1> H;
      H.add(f, n.transpose());
      Eigen::Matrix<double, 1, 1> Rm;
      Rm << config_.surface_noise_m * config_.surface_noise_m;
      correct<1>(y, H, Rm, /*gate: chi-square 1 dof, p = 0.999*/ 10.83);
    }
    refused_now_[i] = refused;
    if (!refused) {
      refused_since_[i] = -1.0;
    } else if (refused_since_[i] < 0.0) {
      refused_since_[i] = m.time_s;
    } else if (m.time_s - refused_since_[i] >= config_.slip_after_s) {
      // Refused for long: the foot has moved. It is a fixed point again where it stands now, and
      // its pad may stand anyhow on the steel: its plane is not used until it lands again.
      anchor(leg, m);
      on_plane_[i] = false;
      ++stats_.slips[i];
      refused_since_[i] = -1.0;
    }
  }
  P_ = 0.5 * (P_ + P_.transpose()).eval();
  return true;
}

bool BaseEkf::updatePlane(const PlaneObservation& plane) {
  if (!started_) return false;
  const Eigen::Vector3d n_w = plane.n_world.normalized();
  const Eigen::Vector3d z_n = plane.n_camera.normalized();
  if (!n_w.allFinite() || !z_n.allFinite() || !std::isfinite(plane.d_camera) ||
      !std::isfinite(plane.d_world) || !(plane.sigma_normal_rad > 0.0) ||
      !(plane.sigma_offset_m > 0.0)) {
    return false;
  }
  const Eigen::Isometry3d& T_bc = robot_->T_base_camera();
  const Eigen::Matrix3d R = q_.toRotationMatrix();
  const Eigen::Matrix3d R_bc = T_bc.linear();
  const Eigen::Vector3d t_bc = T_bc.translation();
  // Predicted: n_c = R_bcᵀ Rᵀ n_w, d_c = n_w · (R t_bc + p) + d_w.
  const Eigen::Vector3d u = R.transpose() * n_w;
  const Eigen::Vector3d h_n = R_bc.transpose() * u;
  const double h_d = n_w.dot(R * t_bc + p_) + plane.d_world;
  // The normal's residual in the plane orthogonal to the predicted one (two components).
  Eigen::Vector3d b1 = h_n.unitOrthogonal();
  const Eigen::Vector3d b2 = h_n.cross(b1);
  Eigen::Matrix<double, 3, 1> y;
  y << b1.dot(z_n - h_n), b2.dot(z_n - h_n), plane.d_camera - h_d;
  const Eigen::Matrix3d dn_dtheta = R_bc.transpose() * skew(u);
  Eigen::Matrix3d H_theta, H_p = Eigen::Matrix3d::Zero();
  H_theta.row(0) = b1.transpose() * dn_dtheta;
  H_theta.row(1) = b2.transpose() * dn_dtheta;
  H_theta.row(2) = -n_w.transpose() * R * skew(t_bc);
  H_p.row(2) = n_w.transpose();
  Jacobian<3> H;
  H.add(kP, H_p);
  H.add(kTheta, H_theta);
  Eigen::Matrix3d Rm = Eigen::Matrix3d::Zero();
  Rm(0, 0) = Rm(1, 1) = plane.sigma_normal_rad * plane.sigma_normal_rad;
  Rm(2, 2) = plane.sigma_offset_m * plane.sigma_offset_m;
  const double nis = correct<3>(y, H, Rm, config_.gate_chi2);
  P_ = 0.5 * (P_ + P_.transpose()).eval();
  if (nis <= config_.gate_chi2) {
    ++stats_.planes_used;
    return true;
  }
  ++stats_.planes_refused;
  return false;
}

void BaseEkf::anchor(Leg leg, const RobotMeasurement& m) {
  const int i = index(leg), f = kFeet + 3 * i;
  const LegKinematics& kin = robot_->leg(leg);
  const Eigen::Vector3d q = jointsOf(m, leg, false);
  const Eigen::Vector3d r = kin.ankle_base(q);
  const Eigen::Matrix3d R = q_.toRotationMatrix();
  pf_[i] = p_ + R * r;
  on_plane_[i] = true;
  for (int j = 0; j < kNumLegs; ++j) pair_distance_[i][j] = pair_distance_[j][i] = NAN;
  // δp_f = δp − R [r]× δθ + R (J δq + kinematic error).
  P_.middleRows<3>(f).setZero();
  P_.middleCols<3>(f).setZero();
  // A = ∂δp_f/∂δx is I in the δp block and −R [r]× in the δθ block: A P from those rows of P.
  const Eigen::Matrix3d A_theta = -R * skew(r);
  Eigen::Matrix<double, 3, kDim> AP = P_.middleRows<3>(kP);
  AP.noalias() += A_theta.lazyProduct(P_.middleRows<3>(kTheta));
  const Eigen::Matrix3d J = kin.jacobian(q);
  const Eigen::Matrix3d noise =
      config_.kinematics_noise_m * config_.kinematics_noise_m * Eigen::Matrix3d::Identity() +
      config_.encoder_noise_rad * config_.encoder_noise_rad * R * J * J.transpose() * R.transpose();
  P_.middleRows<3>(f) = AP;
  P_.middleCols<3>(f) = AP.transpose();
  P_.block<3, 3>(f, f) =
      AP.middleCols<3>(kP) + AP.middleCols<3>(kTheta) * A_theta.transpose() + noise;
}

}  // namespace ferroclimb

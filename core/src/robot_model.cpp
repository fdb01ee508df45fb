#include "ferroclimb/core/robot_model.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <sstream>

#include "ferroclimb/core/errors.h"
#include "ferroclimb/core/yaml_reader.h"

namespace ferroclimb {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

Eigen::Matrix3d pointMassInertia(double m, const Eigen::Vector3d& r) {
  return m * (r.squaredNorm() * Eigen::Matrix3d::Identity() - r * r.transpose());
}

// A joint's lower and upper limit in degrees, lower < upper.
Eigen::Vector2d readLimit(const YamlObject& limits, const std::string& key) {
  const auto v = limits.getDoubles(key, 2);
  if (!(v[0] < v[1])) limits.fail(key, "lower limit must be below upper limit");
  return Eigen::Vector2d(v[0], v[1]) * kDeg;
}

double readFactor(const YamlObject& table, const std::string& key) {
  const double f = table.getDouble(key);
  if (f < 0.0 || f > 1.0) table.fail(key, "adhesion factor must be within 0..1");
  return f;
}

}  // namespace

double AdhesionModel::factor(Material material, const Condition* condition) const {
  double f = material_factor.at(material);
  if (condition) f *= condition_factor.at(*condition);
  return f;
}

double AdhesionModel::patchFactor(double material_condition_factor, double roughness_rms_m,
                                  double tilt_rad) const {
  // The EPM's flux crosses an air gap of roughly the surface's RMS roughness; its force falls
  // exponentially with the gap. A residual tilt of the face leaves part of the face off the steel.
  const double gap_term = std::exp(-std::max(0.0, roughness_rms_m) / gap_decay_m);
  const double tilt_term = std::pow(std::max(0.0, std::cos(tilt_rad)), tilt_exponent);
  return std::clamp(material_condition_factor * gap_term * tilt_term, 0.0, 1.0);
}

RobotModel RobotModel::load(const std::string& path) {
  const YamlObject root = YamlObject::loadFile(path);
  RobotModel model;
  if (root.getInt("format") != 1) root.fail("format", "unsupported format (expected 1)");
  model.name_ = root.getString("name");

  const YamlObject body = root.getObject("body");
  model.body_mass_kg_ = body.getPositive("mass_kg");
  model.body_size_m_ = body.getVector3("size_m");
  if ((model.body_size_m_.array() <= 0.0).any()) body.fail("size_m", "every extent must be > 0");
  const Eigen::Vector2d hip_offset = body.getVector2("hip_offset_m");
  if ((hip_offset.array() <= 0.0).any()) body.fail("hip_offset_m", "offsets must be > 0");
  const double zero_yaw = body.getDouble("hip_zero_yaw_deg") * kDeg;
  model.nominal_height_m_ = body.getPositive("nominal_height_m");
  model.nominal_stance_m_ = body.getVector2("nominal_stance_m");
  if ((model.nominal_stance_m_.array() <= 0.0).any()) body.fail("nominal_stance_m", "must be > 0");
  const double total_mass_kg = body.getPositive("total_mass_kg");
  body.finish();

  const YamlObject leg = root.getObject("leg");
  LegGeometry& g = model.leg_geometry_;
  g.coxa_length_m = leg.getPositive("coxa_length_m", /*allow_zero=*/true);
  g.femur_length_m = leg.getPositive("femur_length_m");
  g.tibia_length_m = leg.getPositive("tibia_length_m");
  g.foot_length_m = leg.getPositive("foot_length_m", /*allow_zero=*/true);
  model.leg_link_mass_kg_ = leg.getPositive("link_mass_kg", /*allow_zero=*/true);
  model.foot_mass_kg_ = leg.getPositive("foot_mass_kg", /*allow_zero=*/true);
  const YamlObject limits = leg.getObject("joint_limits_deg");
  const Eigen::Vector2d yaw_lim = readLimit(limits, "hip_yaw");
  const Eigen::Vector2d pitch_lim = readLimit(limits, "hip_pitch");
  const Eigen::Vector2d knee_lim = readLimit(limits, "knee");
  limits.finish();
  g.limits.lower_rad = Eigen::Vector3d(yaw_lim[0], pitch_lim[0], knee_lim[0]);
  g.limits.upper_rad = Eigen::Vector3d(yaw_lim[1], pitch_lim[1], knee_lim[1]);
  const YamlObject ankle = leg.getObject("ankle");
  g.ankle_tilt_limit_rad = ankle.getPositive("tilt_limit_deg") * kDeg;
  g.ankle_bearing_limit_rad = ankle.getPositive("bearing_limit_deg") * kDeg;
  g.ankle_centring_stiffness_Nm_per_rad = ankle.getPositive("centring_stiffness_Nm_per_rad", true);
  g.landing_tilt_limit_rad = ankle.getPositive("landing_tilt_limit_deg") * kDeg;
  if (g.landing_tilt_limit_rad > g.ankle_tilt_limit_rad)
    ankle.fail("landing_tilt_limit_deg", "cannot exceed tilt_limit_deg");
  ankle.finish();
  g.joint_limit_margin_rad = leg.getPositive("joint_limit_margin_deg", /*allow_zero=*/true) * kDeg;
  if (2.0 * g.joint_limit_margin_rad >= (g.limits.upper_rad - g.limits.lower_rad).minCoeff())
    leg.fail("joint_limit_margin_deg", "leaves no joint range to plan in");
  const YamlObject collision = leg.getObject("collision");
  g.femur_radius_m = collision.getPositive("femur_radius_m");
  g.tibia_radius_m = collision.getPositive("tibia_radius_m");
  g.collision_clearance_m = collision.getPositive("clearance_m", /*allow_zero=*/true);
  collision.finish();
  leg.finish();

  const YamlObject actuator = root.getObject("actuator");
  model.actuator_.peak_torque_Nm = actuator.getPositive("peak_torque_Nm");
  model.actuator_.max_speed_rad_s = actuator.getPositive("max_speed_rpm") * 2.0 * kPi / 60.0;
  model.actuator_.gear_ratio = actuator.getPositive("gear_ratio");
  model.actuator_.mass_kg = actuator.getPositive("mass_kg");
  model.actuator_.diameter_m = actuator.getPositive("diameter_m");
  model.actuator_.length_m = actuator.getPositive("length_m");
  actuator.finish();
  g.joint_actuator_radius_m = 0.5 * model.actuator_.diameter_m;
  g.limits.max_torque_Nm = Eigen::Vector3d::Constant(model.actuator_.peak_torque_Nm);
  g.limits.max_speed_rad_s = Eigen::Vector3d::Constant(model.actuator_.max_speed_rad_s);

  const YamlObject magnet = root.getObject("magnet");
  MagnetParams& mp = model.magnet_;
  mp.switch_on_s = magnet.getPositive("switch_on_s");
  mp.switch_off_s = magnet.getPositive("switch_off_s");
  mp.pulses_for_full_force = magnet.getInt("pulses_for_full_force");
  if (mp.pulses_for_full_force < 1) magnet.fail("pulses_for_full_force", "must be >= 1");
  mp.touchdown_press_N = magnet.getPositive("touchdown_press_N", /*allow_zero=*/true);
  mp.max_adhesion_N = magnet.getPositive("max_adhesion_N");
  mp.normal_hold_N = magnet.getPositive("normal_hold_N");
  mp.lateral_hold_N = magnet.getPositive("lateral_hold_N");
  if (mp.normal_hold_N > mp.max_adhesion_N) {
    magnet.fail("normal_hold_N", "cannot exceed max_adhesion_N");
  }
  mp.pad_radius_m = magnet.getPositive("pad_radius_m");
  mp.pad_overhang_m = magnet.getPositive("pad_overhang_m", /*allow_zero=*/true);
  if (mp.pad_overhang_m >= mp.pad_radius_m)
    magnet.fail("pad_overhang_m", "must be below pad_radius_m");
  mp.status_period_s = magnet.getPositive("status_period_s");
  mp.dronecan_command_id = magnet.getInt("dronecan_command_id");
  mp.dronecan_status_id = magnet.getInt("dronecan_status_id");
  magnet.finish();

  const YamlObject adhesion = root.getObject("adhesion");
  const YamlObject materials = adhesion.getObject("materials");
  for (const auto& name : materialNames()) {
    model.adhesion_.material_factor[*materialFromString(name)] = readFactor(materials, name);
  }
  materials.finish();
  const YamlObject conditions = adhesion.getObject("conditions");
  for (const auto& name : conditionNames()) {
    model.adhesion_.condition_factor[*conditionFromString(name)] = readFactor(conditions, name);
  }
  conditions.finish();
  model.adhesion_.gap_decay_m = adhesion.getPositive("gap_decay_m");
  model.adhesion_.pad_radius_m = mp.pad_radius_m;
  model.adhesion_.tilt_exponent = adhesion.getPositive("tilt_exponent", /*allow_zero=*/true);
  adhesion.finish();

  const YamlObject sensors = root.getObject("sensors");
  const YamlObject imu = sensors.getObject("imu");
  ImuParams& ip = model.sensors_.imu;
  constexpr double kMg = 9.80665e-3;
  ip.rate_hz = imu.getPositive("rate_hz");
  ip.gyro_noise_density_rad_s_sqrt_hz =
      imu.getPositive("gyro_noise_density_deg_s_sqrt_hz", true) * kDeg;
  ip.gyro_bias_instability_rad_s =
      imu.getPositive("gyro_bias_instability_deg_h", true) * kDeg / 3600.0;
  ip.gyro_bias_random_walk_rad_s2_sqrt_hz =
      imu.getPositive("gyro_bias_random_walk_deg_s2_sqrt_hz", true) * kDeg;
  ip.gyro_turn_on_bias_rad_s = imu.getPositive("gyro_turn_on_bias_deg_s", true) * kDeg;
  ip.accel_noise_density_m_s2_sqrt_hz =
      imu.getPositive("accel_noise_density_mg_sqrt_hz", true) * kMg;
  ip.accel_bias_instability_m_s2 = imu.getPositive("accel_bias_instability_mg", true) * kMg;
  ip.accel_bias_random_walk_m_s3_sqrt_hz =
      imu.getPositive("accel_bias_random_walk_mg_s_sqrt_hz", true) * kMg;
  ip.accel_turn_on_bias_m_s2 = imu.getPositive("accel_turn_on_bias_mg", true) * kMg;
  ip.bias_correlation_time_s = imu.getPositive("bias_correlation_time_s");
  imu.finish();
  const YamlObject encoders = sensors.getObject("encoders");
  JointSensingParams& jp = model.sensors_.joints;
  const int bits = encoders.getInt("bits_per_motor_turn");
  if (bits < 1 || bits > 32) encoders.fail("bits_per_motor_turn", "must be 1..32");
  jp.position_resolution_rad = 2.0 * kPi / (std::ldexp(1.0, bits) * model.actuator_.gear_ratio);
  jp.velocity_noise_rad_s = encoders.getPositive("velocity_noise_rad_s", true);
  encoders.finish();
  const YamlObject torque = sensors.getObject("joint_torque");
  jp.torque_noise_Nm = torque.getPositive("noise_Nm", true);
  jp.torque_gain_error = torque.getPositive("gain_error", true);
  if (jp.torque_gain_error >= 0.5) torque.fail("gain_error", "must be < 0.5");
  torque.finish();
  sensors.finish();

  const YamlObject camera = root.getObject("camera");
  const std::filesystem::path camera_file = camera.getString("config");
  model.camera_config_path_ =
      camera_file.is_absolute()
          ? camera_file.string()
          : (std::filesystem::path(path).parent_path() / camera_file).string();
  const Eigen::Vector3d p_base_camera = camera.getVector3("position_m");
  const double pitch_down = camera.getDouble("pitch_down_deg") * kDeg;
  camera.finish();
  // Optical frame: z along the view (forward, pitched down), x to the body's right, y = z × x
  // (down-ish).
  const Eigen::Vector3d z_opt(std::cos(pitch_down), 0.0, -std::sin(pitch_down));
  const Eigen::Vector3d x_opt(0.0, -1.0, 0.0);
  Eigen::Matrix3d R_base_camera;
  R_base_camera << x_opt, z_opt.cross(x_opt), z_opt;
  model.T_base_camera_.linear() = R_base_camera;
  model.T_base_camera_.translation() = p_base_camera;
  root.finish();

  const double signs[kNumLegs][2] = {{1, 1}, {1, -1}, {-1, 1}, {-1, -1}};
  for (Leg l : kAllLegs) {
    const double sx = signs[index(l)][0], sy = signs[index(l)][1];
    const Eigen::Vector3d p_base_hip(sx * hip_offset.x(), sy * hip_offset.y(), 0.0);
    // Mirror the configured zero-yaw direction of the front-left hip into each corner.
    const double yaw = std::atan2(sy * std::sin(zero_yaw), sx * std::cos(zero_yaw));
    model.legs_[index(l)] = LegKinematics(g, p_base_hip, yaw);
  }

  if (std::abs(model.totalMass_kg() - total_mass_kg) > 0.01 * total_mass_kg) {
    std::ostringstream what;
    what << "parts add up to " << model.totalMass_kg() << " kg, not the stated " << total_mass_kg
         << " kg";
    throw InputError(path + ": body.total_mass_kg: " + what.str());
  }
  for (Leg l : kAllLegs) {
    const IkResult ik =
        model.leg(l).inverseFoot(model.nominalFeet_base()[index(l)], Eigen::Vector3d::UnitZ());
    if (ik.status != IkStatus::kOk) {
      throw InputError(path + ": body.nominal_stance_m: leg " + toString(l) +
                       " cannot reach its nominal foothold (" + toString(ik.status) + ")");
    }
  }
  return model;
}

double ImuParams::gyroBiasWalkDensity() const {
  return std::hypot(gyro_bias_instability_rad_s * std::sqrt(2.0 / bias_correlation_time_s),
                    gyro_bias_random_walk_rad_s2_sqrt_hz);
}

double ImuParams::accelBiasWalkDensity() const {
  return std::hypot(accel_bias_instability_m_s2 * std::sqrt(2.0 / bias_correlation_time_s),
                    accel_bias_random_walk_m_s3_sqrt_hz);
}

double RobotModel::padReach_m() const {
  const double l = leg_geometry_.foot_length_m, r = magnet_.pad_radius_m;
  return std::sqrt(l * l + 2.0 * r * r);
}

double RobotModel::stanceFrictionCoefficient() const {
  return std::min(magnet_.friction_coefficient(),
                  magnet_.pad_radius_m / leg_geometry_.foot_length_m);
}

double RobotModel::totalMass_kg() const {
  return body_mass_kg_ +
         kNumLegs * (kJointsPerLeg * actuator_.mass_kg + leg_link_mass_kg_ + foot_mass_kg_);
}

std::array<Eigen::Vector3d, kNumLegs> RobotModel::nominalFeet_base() const {
  std::array<Eigen::Vector3d, kNumLegs> feet;
  for (Leg l : kAllLegs) {
    const Eigen::Vector3d& hip = legs_[index(l)].p_base_hip();
    feet[index(l)] =
        Eigen::Vector3d(std::copysign(0.5 * nominal_stance_m_.x(), hip.x()),
                        std::copysign(0.5 * nominal_stance_m_.y(), hip.y()), -nominal_height_m_);
  }
  return feet;
}

std::array<Eigen::Vector3d, kNumLegs> RobotModel::nominalJoints() const {
  std::array<Eigen::Vector3d, kNumLegs> q;
  const auto feet = nominalFeet_base();
  for (Leg l : kAllLegs) {
    q[index(l)] = legs_[index(l)].inverseFoot(feet[index(l)], Eigen::Vector3d::UnitZ()).q;
  }
  return q;
}

RigidBodyProperties RobotModel::rigidBody(const std::array<Eigen::Vector3d, kNumLegs>& q,
                                          const Eigen::Vector3d& n_base) const {
  struct Part {
    double m;
    Eigen::Vector3d p;
    Eigen::Matrix3d I;  // about the part's own centre, base axes
  };
  // A fixed array, no allocation: the controller calls this every tick (the MPC's solves, the
  // release check's centre of mass).
  std::array<Part, 1 + 6 * kNumLegs> parts;
  size_t count = 0;
  auto add = [&](const Part& part) { parts[count++] = part; };
  const Eigen::Vector3d& s = body_size_m_;
  Eigen::Matrix3d I_body = Eigen::Matrix3d::Zero();
  I_body.diagonal() << s.y() * s.y() + s.z() * s.z(), s.x() * s.x() + s.z() * s.z(),
      s.x() * s.x() + s.y() * s.y();
  add({body_mass_kg_, Eigen::Vector3d::Zero(), body_mass_kg_ / 12.0 * I_body});
  // Actuators as solid cylinders; their axis direction matters little at this size, so use the mean
  // inertia.
  const double r = 0.5 * actuator_.diameter_m, h = actuator_.length_m, ma = actuator_.mass_kg;
  const double i_axial = 0.5 * ma * r * r, i_radial = ma * (3.0 * r * r + h * h) / 12.0;
  const Eigen::Matrix3d I_act = Eigen::Matrix3d::Identity() * (i_axial + 2.0 * i_radial) / 3.0;
  const Eigen::Vector3d n = n_base.normalized();
  for (Leg l : kAllLegs) {
    const LegKinematics& leg = legs_[index(l)];
    const Eigen::Vector3d& qi = q[index(l)];
    const Eigen::Vector3d hip = leg.p_base_hip(), pitch = leg.hipPitch_base(qi),
                          knee = leg.knee_base(qi), ankle = leg.ankle_base(qi);
    add({ma, hip, I_act});
    add({ma, pitch, I_act});
    add({ma, knee, I_act});
    add({0.5 * leg_link_mass_kg_, 0.5 * (pitch + knee), Eigen::Matrix3d::Zero()});
    add({0.5 * leg_link_mass_kg_, 0.5 * (knee + ankle), Eigen::Matrix3d::Zero()});
    add({foot_mass_kg_, ankle - 0.5 * leg_geometry_.foot_length_m * n, Eigen::Matrix3d::Zero()});
  }
  RigidBodyProperties out;
  for (const auto& part : parts) {
    out.mass_kg += part.m;
    out.com_base += part.m * part.p;
  }
  out.com_base /= out.mass_kg;
  for (const auto& part : parts) {
    out.inertia_com_base += part.I + pointMassInertia(part.m, part.p - out.com_base);
  }
  return out;
}

Eigen::Vector3d RobotModel::legGravityTorques(Leg l, const Eigen::Vector3d& q,
                                              const Eigen::Vector3d& g_base) const {
  const LegKinematics& leg = legs_[index(l)];
  // Potential energy V(q) = −Σ m_i gᵀ p_i(q); the holding torque is ∂V/∂q (central differences:
  // the points are smooth in q and this keeps one definition of where the masses sit).
  auto energy = [&](const Eigen::Vector3d& qq) {
    const Eigen::Vector3d pitch = leg.hipPitch_base(qq), knee = leg.knee_base(qq),
                          ankle = leg.ankle_base(qq);
    const Eigen::Vector3d weighted =
        actuator_.mass_kg * (pitch + knee) + 0.5 * leg_link_mass_kg_ * (0.5 * (pitch + knee)) +
        0.5 * leg_link_mass_kg_ * (0.5 * (knee + ankle)) + foot_mass_kg_ * ankle;
    return -g_base.dot(weighted);
  };
  Eigen::Vector3d tau;
  constexpr double h = 1e-6;
  for (int j = 0; j < 3; ++j) {
    Eigen::Vector3d a = q, b = q;
    a[j] += h;
    b[j] -= h;
    tau[j] = (energy(a) - energy(b)) / (2.0 * h);
  }
  return tau;
}

RigidBodyProperties RobotModel::rigidBodyAtNominalStance() const {
  return rigidBody(nominalJoints());
}

}  // namespace ferroclimb

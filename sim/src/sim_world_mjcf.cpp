#include "sim_world_mjcf.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>
#include <vector>

#include "ferroclimb/core/errors.h"

namespace ferroclimb::mjcf {
namespace {

const char* kJointSuffix[kJointsPerLeg] = {"hip_yaw", "hip_pitch", "knee"};
const char* kAnkleSuffix[3] = {"ankle_tilt_y", "ankle_tilt_z", "ankle_bearing"};

// Point masses (links) get the inertia of a small solid sphere so every body's inertia is
// positive definite, as MuJoCo requires; 5 mm changes the composite inertia by < 0.01 %.
constexpr double kPointMassRadius_m = 0.005;

/// A mass element of a body: mass, centre and inertia about its centre, in the body frame.
struct MassPart {
  double mass_kg;
  Eigen::Vector3d p;
  Eigen::Matrix3d I;
};

Eigen::Matrix3d sphereInertia(double m, double r) {
  return Eigen::Matrix3d::Identity() * 0.4 * m * r * r;
}

/// The inertial element of a body made of `parts`.
std::string inertialXml(const std::vector<MassPart>& parts) {
  double m = 0.0;
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& part : parts) {
    m += part.mass_kg;
    c += part.mass_kg * part.p;
  }
  c /= m;
  Eigen::Matrix3d I = Eigen::Matrix3d::Zero();
  for (const auto& part : parts) {
    const Eigen::Vector3d r = part.p - c;
    I +=
        part.I + part.mass_kg * (r.squaredNorm() * Eigen::Matrix3d::Identity() - r * r.transpose());
  }
  std::ostringstream out;
  out << std::setprecision(12) << "<inertial pos=\"" << c.x() << ' ' << c.y() << ' ' << c.z()
      << "\" mass=\"" << m << "\" fullinertia=\"" << I(0, 0) << ' ' << I(1, 1) << ' ' << I(2, 2)
      << ' ' << I(0, 1) << ' ' << I(0, 2) << ' ' << I(1, 2) << "\"/>";
  return out.str();
}

std::string vec(const Eigen::Vector3d& v) {
  std::ostringstream out;
  out << std::setprecision(12) << v.x() << ' ' << v.y() << ' ' << v.z();
  return out.str();
}

std::string quat(const Eigen::Quaterniond& q) {
  std::ostringstream out;
  out << std::setprecision(12) << q.w() << ' ' << q.x() << ' ' << q.y() << ' ' << q.z();
  return out.str();
}

const char* materialRgba(Material material) {
  switch (material) {
    case Material::kSteel:
      return "0.55 0.57 0.6 1";
    case Material::kPaintedSteel:
      return "0.3 0.45 0.7 1";
    case Material::kStainless:
      return "0.75 0.77 0.8 1";
    case Material::kAluminium:
      return "0.85 0.85 0.88 1";
    case Material::kConcrete:
      return "0.6 0.58 0.52 1";
    case Material::kWood:
      return "0.6 0.45 0.3 1";
  }
  return "0.5 0.5 0.5 1";
}

void checkPositive(double value, const std::string& name) {
  if (!(value > 0.0) || !std::isfinite(value)) {
    throw InputError("SimConfig: " + name + " must be a finite value > 0");
  }
}

void checkNonNegative(double value, const std::string& name) {
  if (!(value >= 0.0) || !std::isfinite(value)) {
    throw InputError("SimConfig: " + name + " must be a finite value >= 0");
  }
}

void checkConfig(const SimConfig& c) {
  checkPositive(c.physics_dt_s, "physics_dt_s");
  if (c.physics_dt_s > 0.005) {
    throw InputError("SimConfig: physics_dt_s must be <= 0.005 s (the stiff pad contact diverges)");
  }
  checkNonNegative(c.payload_kg, "payload_kg");
  if (!c.payload_position_base.allFinite()) {
    throw InputError("SimConfig: payload_position_base must be finite");
  }
  checkNonNegative(c.imu_gyro_noise_rad_s, "imu_gyro_noise_rad_s");
  checkNonNegative(c.imu_accel_noise_m_s2, "imu_accel_noise_m_s2");
  checkNonNegative(c.imu_orientation_noise_rad, "imu_orientation_noise_rad");
  checkNonNegative(c.joint_position_noise_rad, "joint_position_noise_rad");
  checkNonNegative(c.joint_velocity_noise_rad_s, "joint_velocity_noise_rad_s");
  checkNonNegative(c.joint_torque_noise_Nm, "joint_torque_noise_Nm");
  if (!std::isfinite(c.magnet_status_period_s)) {
    throw InputError("SimConfig: magnet_status_period_s must be finite");
  }
  checkNonNegative(c.hold_kp_Nm_per_rad, "hold_kp_Nm_per_rad");
  checkNonNegative(c.hold_kd_Nm_s_per_rad, "hold_kd_Nm_s_per_rad");
  checkNonNegative(c.settle_s, "settle_s");
  checkPositive(c.contact_stiffness, "contact_stiffness");
  checkPositive(c.contact_damping, "contact_damping");
  if (!(c.friction_impratio >= 1.0) || !std::isfinite(c.friction_impratio)) {
    throw InputError("SimConfig: friction_impratio must be a finite value >= 1");
  }
  checkNonNegative(c.magnet_reach_m, "magnet_reach_m");
  checkPositive(c.pad_half_thickness_m, "pad_half_thickness_m");
  checkNonNegative(c.joint_armature_kg_m2, "joint_armature_kg_m2");
  checkPositive(c.motor_stall_torque_Nm, "motor_stall_torque_Nm");
  checkNonNegative(c.ankle_damping_Nm_s_per_rad, "ankle_damping_Nm_s_per_rad");
}

void checkSolid(const Scene& scene, int i) {
  const Solid& s = scene.solids[i];
  const std::string where = scene.source_file + ": solid '" + s.name + "': ";
  if (s.shape == SolidShape::kBox) {
    if (!s.size_m.allFinite() || (s.size_m.array() <= 0.0).any()) {
      throw InputError(where + "box size must be > 0 along every axis");
    }
  } else if (!(s.radius_m > 0.0) || !(s.length_m > 0.0)) {
    throw InputError(where + "cylinder radius and length must be > 0");
  }
  if (!s.T_world_solid.matrix().allFinite()) throw InputError(where + "pose must be finite");
}

/// A leg's link and foot masses. RobotModel does not expose them, but its composite rigid body
/// places each foot's mass half way along the foot's axis (-n): flipping n moves the composite CoM
/// by 4 m_foot L / M along z, and the leg's remaining mass is the link's.
struct LegMasses {
  double link_kg = 0.0;
  double foot_kg = 0.0;
};

LegMasses legMasses(const RobotModel& robot) {
  const double L = robot.legGeometry().foot_length_m;
  if (!(L > 1e-6)) {
    throw InputError("robot " + robot.name() +
                     ": leg.foot_length_m must be > 0 to simulate the foot");
  }
  const auto q = robot.nominalJoints();
  const RigidBodyProperties up = robot.rigidBody(q, Eigen::Vector3d::UnitZ());
  const RigidBodyProperties down = robot.rigidBody(q, -Eigen::Vector3d::UnitZ());
  LegMasses masses;
  masses.foot_kg = std::max(0.0, (down.com_base.z() - up.com_base.z()) * up.mass_kg / (4.0 * L));
  const double leg_kg = (robot.totalMass_kg() - robot.bodyMass_kg()) / kNumLegs;
  masses.link_kg =
      std::max(0.0, leg_kg - kJointsPerLeg * robot.actuator().mass_kg - masses.foot_kg);
  return masses;
}

}  // namespace

std::string solidGeomName(int solid_index) { return "solid_" + std::to_string(solid_index); }
std::string jointName(Leg leg, int j) { return toString(leg) + "_" + kJointSuffix[j]; }
std::string ankleJointName(Leg leg, int a) { return toString(leg) + "_" + kAnkleSuffix[a]; }
std::string motorName(Leg leg, int j) { return jointName(leg, j) + "_motor"; }
std::string magnetName(Leg leg) { return toString(leg) + "_magnet"; }
std::string footBodyName(Leg leg) { return toString(leg) + "_foot"; }
std::string tibiaBodyName(Leg leg) { return toString(leg) + "_tibia"; }
std::string padGeomName(Leg leg, int c) { return toString(leg) + "_pad_" + std::to_string(c); }
std::string faceSiteName(Leg leg) { return toString(leg) + "_face"; }

std::string buildModel(const Scene& scene, const RobotModel& robot, const SimConfig& config) {
  checkConfig(config);
  if (scene.solids.empty()) throw InputError(scene.source_file + ": scene has no solids");
  if (!scene.gravity_world.allFinite()) throw InputError(scene.source_file + ": bad gravity");
  for (int i = 0; i < static_cast<int>(scene.solids.size()); ++i) checkSolid(scene, i);

  const LegGeometry& g = robot.legGeometry();
  const ActuatorParams& act = robot.actuator();
  const double mu = robot.magnet().friction_coefficient();
  std::ostringstream x;
  x << std::setprecision(12);
  x << "<mujoco model=\"ferroclimb_" << scene.name << "\">\n";
  x << "  <compiler angle=\"radian\" inertiafromgeom=\"false\" boundmass=\"1e-6\" "
       "boundinertia=\"1e-10\"/>\n";
  // Euler with the PIDs computed between mj_step1 and mj_step2; elliptic friction cones so the
  // pad's shear limit is μ × normal force in every direction.
  x << "  <option timestep=\"" << config.physics_dt_s << "\" gravity=\"" << vec(scene.gravity_world)
    << "\" integrator=\"Euler\" cone=\"elliptic\" impratio=\"" << config.friction_impratio
    << "\"/>\n";
  x << "  <size njmax=\"1500\" nconmax=\"400\"/>\n";
  x << "  <worldbody>\n";
  // The structure. contype/conaffinity: the structure (1) collides with the robot (2) only; the
  // robot does not collide with itself.
  for (int i = 0; i < static_cast<int>(scene.solids.size()); ++i) {
    const Solid& s = scene.solids[i];
    const Eigen::Quaterniond q(s.T_world_solid.linear());
    x << "    <geom name=\"" << solidGeomName(i) << "\" type=\""
      << (s.shape == SolidShape::kBox ? "box" : "cylinder") << "\" size=\"";
    if (s.shape == SolidShape::kBox) {
      x << vec(0.5 * s.size_m);
    } else {
      x << s.radius_m << ' ' << 0.5 * s.length_m;
    }
    x << "\" pos=\"" << vec(s.T_world_solid.translation()) << "\" quat=\"" << quat(q)
      << "\" contype=\"1\" conaffinity=\"2\" group=\"" << kSceneGroup << "\" friction=\"" << mu
      << " 0.005 0.0001\" rgba=\"" << materialRgba(s.material) << "\"/>\n";
  }

  // The body: a uniform box, the payload as a point mass.
  const Eigen::Vector3d& size = robot.bodySize_m();
  const double mb = robot.bodyMass_kg();
  Eigen::Matrix3d I_body = Eigen::Matrix3d::Zero();
  I_body.diagonal() << size.y() * size.y() + size.z() * size.z(),
      size.x() * size.x() + size.z() * size.z(), size.x() * size.x() + size.y() * size.y();
  std::vector<MassPart> base_parts = {{mb, Eigen::Vector3d::Zero(), mb / 12.0 * I_body}};
  if (config.payload_kg > 0.0) {
    base_parts.push_back({config.payload_kg, config.payload_position_base,
                          sphereInertia(config.payload_kg, kPointMassRadius_m)});
  }
  x << "    <body name=\"" << kBaseBody << "\">\n";
  x << "      <freejoint name=\"base_free\"/>\n";
  x << "      " << inertialXml(base_parts) << "\n";
  x << "      <geom name=\"body\" type=\"box\" size=\"" << vec(0.5 * size)
    << "\" contype=\"2\" conaffinity=\"1\" group=\"" << kRobotGroup
    << "\" priority=\"1\" rgba=\"0.9 0.5 0.1 1\"/>\n";
  x << "      <site name=\"" << kImuSite << "\" pos=\"0 0 0\" size=\"0.01\"/>\n";

  // Actuators as solid cylinders with the mean of their principal inertias, links as point masses
  // at their midpoints, the foot at the middle of its ankle-to-face segment: the composite of
  // RobotModel::rigidBody().
  const double ra = 0.5 * act.diameter_m, ha = act.length_m, ma = act.mass_kg;
  const double i_axial = 0.5 * ma * ra * ra, i_radial = ma * (3.0 * ra * ra + ha * ha) / 12.0;
  const Eigen::Matrix3d I_act = Eigen::Matrix3d::Identity() * (i_axial + 2.0 * i_radial) / 3.0;
  std::ostringstream armature;
  armature << std::setprecision(12) << config.joint_armature_kg_m2;
  const std::string joint_common = " limited=\"true\" armature=\"" + armature.str() + "\"";
  const std::string robot_geom = std::string(" contype=\"2\" conaffinity=\"1\" group=\"") +
                                 std::to_string(kRobotGroup) + "\" priority=\"1\"";
  const LegMasses leg_masses = legMasses(robot);
  const double link_mass_kg = leg_masses.link_kg;
  const double foot_mass_kg = leg_masses.foot_kg;
  for (Leg leg : kAllLegs) {
    const LegKinematics& k = robot.leg(leg);
    const Eigen::Quaterniond q_yaw(Eigen::AngleAxisd(k.zeroYaw_rad(), Eigen::Vector3d::UnitZ()));
    const std::string name = toString(leg);
    // Hip yaw: the leg frame x points along the leg at q = 0, z along base z.
    x << "      <body name=\"" << name << "_coxa\" pos=\"" << vec(k.p_base_hip()) << "\" quat=\""
      << quat(q_yaw) << "\">\n";
    x << "        <joint name=\"" << jointName(leg, 0)
      << "\" type=\"hinge\" axis=\"0 0 1\" range=\"" << g.limits.lower_rad[0] << ' '
      << g.limits.upper_rad[0] << "\"" << joint_common << "/>\n";
    x << "        "
      << inertialXml({{ma, Eigen::Vector3d::Zero(), I_act},
                      {ma, Eigen::Vector3d(g.coxa_length_m, 0, 0), I_act}})
      << "\n";
    // The hip pitch actuator (its axis along the leg frame's y).
    // Collision shapes: LegKinematics::collisionShapes_base (the planner checks the same).
    x << "        <geom name=\"" << name << "_hip_pitch_actuator\" type=\"sphere\" size=\""
      << g.joint_actuator_radius_m << "\" pos=\"" << g.coxa_length_m << " 0 0\"" << robot_geom
      << " rgba=\"0.2 0.2 0.2 1\"/>\n";
    // Hip pitch and knee turn about the leg frame's y axis: a positive angle turns x towards -z.
    x << "        <body name=\"" << name << "_femur\" pos=\"" << g.coxa_length_m << " 0 0\">\n";
    x << "          <joint name=\"" << jointName(leg, 1)
      << "\" type=\"hinge\" axis=\"0 1 0\" range=\"" << g.limits.lower_rad[1] << ' '
      << g.limits.upper_rad[1] << "\"" << joint_common << "/>\n";
    x << "          "
      << inertialXml({{ma, Eigen::Vector3d(g.femur_length_m, 0, 0), I_act},
                      {0.5 * link_mass_kg, Eigen::Vector3d(0.5 * g.femur_length_m, 0, 0),
                       sphereInertia(0.5 * link_mass_kg, kPointMassRadius_m)}})
      << "\n";
    x << "          <geom name=\"" << name << "_femur_link\" type=\"capsule\" fromto=\"0 0 0 "
      << g.femur_length_m << " 0 0\" size=\"" << g.femur_radius_m << "\"" << robot_geom
      << " rgba=\"0.7 0.7 0.7 1\"/>\n";
    x << "          <geom name=\"" << name << "_knee_actuator\" type=\"sphere\" size=\""
      << g.joint_actuator_radius_m << "\" pos=\"" << g.femur_length_m << " 0 0\"" << robot_geom
      << " rgba=\"0.2 0.2 0.2 1\"/>\n";
    x << "          <body name=\"" << tibiaBodyName(leg) << "\" pos=\"" << g.femur_length_m
      << " 0 0\">\n";
    x << "            <joint name=\"" << jointName(leg, 2)
      << "\" type=\"hinge\" axis=\"0 1 0\" range=\"" << g.limits.lower_rad[2] << ' '
      << g.limits.upper_rad[2] << "\"" << joint_common << "/>\n";
    x << "            "
      << inertialXml({{0.5 * link_mass_kg, Eigen::Vector3d(0.5 * g.tibia_length_m, 0, 0),
                       sphereInertia(0.5 * link_mass_kg, kPointMassRadius_m)}})
      << "\n";
    x << "            <geom name=\"" << name << "_tibia_link\" type=\"capsule\" fromto=\"0 0 0 "
      << g.tibia_length_m << " 0 0\" size=\"" << g.tibia_radius_m << "\"" << robot_geom
      << " rgba=\"0.7 0.7 0.7 1\"/>\n";
    // The passive ankle at the end of the tibia. The foot axis (ankle to face) is the foot frame's
    // x; at zero ankle angles it continues the tibia. Universal joint (tilt about y, then z) and
    // the bearing about the foot axis, each re-centred by its spring.
    x << "            <body name=\"" << footBodyName(leg) << "\" pos=\"" << g.tibia_length_m
      << " 0 0\">\n";
    const double limits[3] = {g.ankle_tilt_limit_rad, g.ankle_tilt_limit_rad,
                              g.ankle_bearing_limit_rad};
    const char* axes[3] = {"0 1 0", "0 0 1", "1 0 0"};
    for (int a = 0; a < 3; ++a) {
      x << "              <joint name=\"" << ankleJointName(leg, a) << "\" type=\"hinge\" axis=\""
        << axes[a] << "\" range=\"" << -limits[a] << ' ' << limits[a]
        << "\" limited=\"true\" stiffness=\"" << g.ankle_centring_stiffness_Nm_per_rad
        << "\" springref=\"0\" damping=\"" << config.ankle_damping_Nm_s_per_rad
        << "\" armature=\"0.00001\"/>\n";
    }
    // The foot as a disc of the pad's size for its inertia, centred half way to the face.
    const double rf = robot.magnet().pad_radius_m, lf = g.foot_length_m;
    Eigen::Matrix3d I_foot = Eigen::Matrix3d::Zero();
    I_foot.diagonal() << 0.5 * foot_mass_kg * rf * rf,
        foot_mass_kg * (3.0 * rf * rf + lf * lf) / 12.0,
        foot_mass_kg * (3.0 * rf * rf + lf * lf) / 12.0;
    x << "              " << inertialXml({{foot_mass_kg, Eigen::Vector3d(0.5 * lf, 0, 0), I_foot}})
      << "\n";
    // The magnet pad: a flat plate whose face (normal +x) is the magnet face, seen only (MuJoCo's
    // box-box collision gives spurious deep contacts for a small box on a large one). It touches
    // the structure through kPadContacts spheres whose lowest points lie on the face, evenly
    // round a circle of radius pad_radius_m / cos(π / kPadContacts): the polygon they span has
    // its edges pad_radius_m from the centre, so the pad tips over an edge no nearer than the
    // round face's rim, as the robot model's tipping bound r / L assumes
    // (RobotModel::stanceFrictionCoefficient), and its corners stand 8 % beyond that rim (a
    // square's, 41 %, hung over flange edges the planner's round pad keeps clear of).
    const double a = rf / std::cos(M_PI / kPadContacts);
    x << "              <geom name=\"" << toString(leg) << "_pad_plate\" type=\"cylinder\" size=\""
      << a << ' ' << config.pad_half_thickness_m << "\" pos=\"" << lf - config.pad_half_thickness_m
      << " 0 0\" euler=\"0 1.5707963267948966 0\" contype=\"0\" conaffinity=\"0\" group=\""
      << kPadGroup << "\" rgba=\"0.8 0.1 0.1 1\"/>\n";
    const double rs = config.pad_half_thickness_m;
    double corners[kPadContacts][2];
    for (int c = 0; c < kPadContacts; ++c) {
      const double phi = 2.0 * M_PI * (c + 0.5) / kPadContacts;
      corners[c][0] = a * std::cos(phi);
      corners[c][1] = a * std::sin(phi);
    }
    for (int c = 0; c < kPadContacts; ++c) {
      x << "              <geom name=\"" << padGeomName(leg, c) << "\" type=\"sphere\" size=\""
        << rs << "\" pos=\"" << lf - rs << ' ' << corners[c][0] << ' ' << corners[c][1]
        << "\" contype=\"2\" conaffinity=\"1\" group=\"" << kPadGroup
        << "\" priority=\"2\" condim=\"3\" friction=\"" << mu << " 0.005 0.0001\" solref=\""
        << -config.contact_stiffness << ' ' << -config.contact_damping << "\" margin=\""
        << config.magnet_reach_m << "\" gap=\"" << config.magnet_reach_m
        << "\" rgba=\"0.8 0.1 0.1 1\"/>\n";
    }
    x << "              <site name=\"" << faceSiteName(leg) << "\" pos=\"" << lf
      << " 0 0\" size=\"0.005\"/>\n";
    x << "            </body>\n          </body>\n        </body>\n      </body>\n";
  }
  x << "    </body>\n  </worldbody>\n";

  // Motors: the PID torque is computed in code every step and written as the control, already
  // limited by the drive's current and voltage (beyond the no-load speed the back-EMF brakes with
  // more than the peak torque, so the control is not limited here).
  x << "  <actuator>\n";
  for (Leg leg : kAllLegs) {
    for (int j = 0; j < kJointsPerLeg; ++j) {
      x << "    <motor name=\"" << motorName(leg, j) << "\" joint=\"" << jointName(leg, j)
        << "\" gear=\"1\" ctrllimited=\"false\"/>\n";
    }
  }
  // Magnets: the control is the fraction of normal_hold_N the EPM holds at the contact now.
  for (Leg leg : kAllLegs) {
    x << "    <adhesion name=\"" << magnetName(leg) << "\" body=\"" << footBodyName(leg)
      << "\" ctrlrange=\"0 1\" gain=\"" << robot.magnet().normal_hold_N << "\"/>\n";
  }
  x << "  </actuator>\n";
  x << "</mujoco>\n";
  return x.str();
}

}  // namespace ferroclimb::mjcf

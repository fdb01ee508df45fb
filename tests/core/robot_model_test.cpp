#include "ferroclimb/core/robot_model.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include "ferroclimb/core/errors.h"

namespace ferroclimb {
namespace {

const std::string kConfig = FERROCLIMB_SOURCE_DIR "/config/magnecko.yaml";

std::string readConfig() {
  std::ifstream in(kConfig);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Writes `text` as a robot configuration and returns the InputError message. Each test has its
// own folder: ctest runs tests in parallel processes, and a shared file was overwritten by another
// test between writing and loading.
std::string loadError(const std::string& text) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("ferroclimb_robot_model_test_" +
                    std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
  std::filesystem::create_directories(dir);
  const auto path = dir / "robot.yaml";
  std::ofstream(path) << text;
  try {
    RobotModel::load(path.string());
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(RobotModel, LoadsThePublishedAndAssumedNumbers) {
  const RobotModel m = RobotModel::load(kConfig);
  EXPECT_EQ(m.name(), "magnecko");
  EXPECT_NEAR(m.totalMass_kg(), 11.3, 1e-9);
  EXPECT_DOUBLE_EQ(m.magnet().normal_hold_N, 280.0);
  EXPECT_DOUBLE_EQ(m.magnet().lateral_hold_N, 160.0);
  EXPECT_NEAR(m.magnet().friction_coefficient(), 160.0 / 280.0, 1e-12);
  EXPECT_DOUBLE_EQ(m.magnet().switch_on_s, 0.18);
  EXPECT_DOUBLE_EQ(m.magnet().switch_off_s, 0.35);
  EXPECT_DOUBLE_EQ(m.actuator().peak_torque_Nm, 40.0);
  EXPECT_NEAR(m.legGeometry().ankle_tilt_limit_rad, 3.14159265358979323846 / 4, 1e-12);
  EXPECT_DOUBLE_EQ(m.adhesion().factor(Material::kWood), 0.0);
  EXPECT_DOUBLE_EQ(m.adhesion().factor(Material::kSteel), 1.0);
  const Condition rust = Condition::kRust;
  EXPECT_LT(m.adhesion().factor(Material::kSteel, &rust), 1.0);
  // The camera file is named relative to the robot file and must be there.
  EXPECT_EQ(std::filesystem::path(m.cameraConfigPath()).filename(), "d435.yaml");
  EXPECT_TRUE(std::filesystem::exists(m.cameraConfigPath())) << m.cameraConfigPath();
}

TEST(RobotModel, HipsSitAtTheCornersWithDiagonalZeroYaw) {
  const RobotModel m = RobotModel::load(kConfig);
  const double quarter = 3.14159265358979323846 / 4;
  const double expected_yaw[] = {quarter, -quarter, 3 * quarter, -3 * quarter};
  for (Leg l : kAllLegs) {
    const auto& leg = m.leg(l);
    EXPECT_NEAR(std::abs(leg.p_base_hip().x()), 0.13, 1e-12);
    EXPECT_NEAR(std::abs(leg.p_base_hip().y()), 0.13, 1e-12);
    EXPECT_NEAR(leg.zeroYaw_rad(), expected_yaw[index(l)], 1e-12);
  }
  EXPECT_GT(m.leg(Leg::kLF).p_base_hip().x(), 0);
  EXPECT_GT(m.leg(Leg::kLF).p_base_hip().y(), 0);
  EXPECT_LT(m.leg(Leg::kRH).p_base_hip().x(), 0);
  EXPECT_LT(m.leg(Leg::kRH).p_base_hip().y(), 0);
}

TEST(RobotModel, CompositeBodyAtNominalStanceIsSymmetricAndPhysical) {
  const RobotModel m = RobotModel::load(kConfig);
  const RigidBodyProperties rb = m.rigidBodyAtNominalStance();
  EXPECT_NEAR(rb.mass_kg, 11.3, 1e-9);
  // Four mirrored legs: the CoM lies on the base z axis.
  EXPECT_NEAR(rb.com_base.x(), 0.0, 1e-9);
  EXPECT_NEAR(rb.com_base.y(), 0.0, 1e-9);
  EXPECT_LT(std::abs(rb.com_base.z()), 0.05);
  const Eigen::Matrix3d& I = rb.inertia_com_base;
  EXPECT_LT((I - I.transpose()).norm(), 1e-12);
  EXPECT_NEAR(I(0, 0), I(1, 1), 1e-9);  // square stance
  EXPECT_NEAR(I(0, 1), 0.0, 1e-9);
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(I);
  const Eigen::Vector3d p = eig.eigenvalues();
  EXPECT_GT(p.minCoeff(), 0.0);
  EXPECT_GE(p[0] + p[1], p[2] - 1e-12);  // triangle inequality of principal moments
  // Spread legs make yaw the largest moment; it exceeds the bare body's.
  EXPECT_GT(I(2, 2), I(0, 0));
  EXPECT_GT(I(2, 2), 4.3 * (0.09 + 0.09) / 12.0);
  // Lifting all four feet toward the body (more bent knees) must reduce the yaw inertia.
  auto q = m.nominalJoints();
  for (auto& qi : q) qi[2] += 0.3;
  EXPECT_LT(m.rigidBody(q).inertia_com_base(2, 2), I(2, 2));
}

TEST(RobotModel, CameraLooksForwardAndDown) {
  const RobotModel m = RobotModel::load(kConfig);
  const Eigen::Matrix3d R = m.T_base_camera().linear();
  EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
  EXPECT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  const Eigen::Vector3d view = R.col(2);
  EXPECT_GT(view.x(), 0.5);
  EXPECT_LT(view.z(), 0.0);
  EXPECT_NEAR(R.col(0).y(), -1.0, 1e-12) << "image x is the body's right";
}

TEST(RobotModel, LoadsTheExecutableModelThePlannerAndTheSimulatorShare) {
  const RobotModel m = RobotModel::load(kConfig);
  const LegGeometry& g = m.legGeometry();
  constexpr double kDeg = 3.14159265358979323846 / 180.0;
  EXPECT_NEAR(g.landing_tilt_limit_rad, 40.0 * kDeg, 1e-12);
  EXPECT_NEAR(g.joint_limit_margin_rad, 3.0 * kDeg, 1e-12);
  EXPECT_DOUBLE_EQ(g.femur_radius_m, 0.02);
  EXPECT_DOUBLE_EQ(g.tibia_radius_m, 0.015);
  EXPECT_DOUBLE_EQ(g.collision_clearance_m, 0.01);
  EXPECT_DOUBLE_EQ(g.joint_actuator_radius_m, 0.5 * m.actuator().diameter_m);
  // The shapes follow the links at any posture: capsules between the joints, spheres on them.
  const LegKinematics& leg = m.leg(Leg::kLF);
  const Eigen::Vector3d q(0.3, -0.6, 1.2);
  const auto shapes = leg.collisionShapes_base(q);
  EXPECT_TRUE(shapes[0].a.isApprox(leg.hipPitch_base(q)));
  EXPECT_TRUE(shapes[0].b.isApprox(leg.knee_base(q)));
  EXPECT_TRUE(shapes[1].b.isApprox(leg.ankle_base(q)));
  EXPECT_TRUE(shapes[3].a.isApprox(shapes[3].b));
  EXPECT_DOUBLE_EQ(shapes[3].radius_m, g.joint_actuator_radius_m);
  // Planning limits are the joint limits less the margin.
  Eigen::Vector3d near_limit = m.nominalJoints()[0];
  near_limit[1] = g.limits.upper_rad[1] - 0.5 * g.joint_limit_margin_rad;
  EXPECT_TRUE(leg.withinLimits(near_limit));
  EXPECT_FALSE(leg.withinPlanningLimits(near_limit));
}

TEST(RobotModel, RejectsALandingTiltBeyondTheAnkleAndAMarginThatLeavesNoRange) {
  std::string text = std::regex_replace(readConfig(), std::regex("landing_tilt_limit_deg: 40"),
                                        "landing_tilt_limit_deg: 50");
  EXPECT_NE(loadError(text).find("landing_tilt_limit_deg"), std::string::npos) << loadError(text);
  text = std::regex_replace(readConfig(), std::regex("joint_limit_margin_deg: 3"),
                            "joint_limit_margin_deg: 90");
  EXPECT_NE(loadError(text).find("joint_limit_margin_deg"), std::string::npos) << loadError(text);
}

TEST(RobotModel, RejectsAPadOverhangAsWideAsThePad) {
  EXPECT_DOUBLE_EQ(RobotModel::load(kConfig).magnet().pad_overhang_m, 0.01);
  const std::string text =
      std::regex_replace(readConfig(), std::regex("pad_overhang_m: 0.01"), "pad_overhang_m: 0.03");
  EXPECT_NE(loadError(text).find("magnet.pad_overhang_m: must be below pad_radius_m"),
            std::string::npos)
      << loadError(text);
}

TEST(RobotModel, RejectsAnUnknownKey) {
  std::string text = readConfig();
  text = std::regex_replace(text, std::regex("  foot_mass_kg: 0.2"),
                            "  foot_mass_kg: 0.2\n  foot_colour: red");
  const std::string msg = loadError(text);
  EXPECT_NE(msg.find("leg.foot_colour: unknown key"), std::string::npos) << msg;
}

TEST(RobotModel, RejectsAMissingKey) {
  std::string text = std::regex_replace(readConfig(), std::regex("  femur_length_m: 0.20.*\n"), "");
  const std::string msg = loadError(text);
  EXPECT_NE(msg.find("leg.femur_length_m: missing"), std::string::npos) << msg;
  EXPECT_NE(msg.find("robot.yaml"), std::string::npos) << msg;
}

TEST(RobotModel, RejectsMassesThatDoNotAddUp) {
  std::string text = std::regex_replace(readConfig(), std::regex("mass_kg: 4.3"), "mass_kg: 6.3");
  EXPECT_NE(loadError(text).find("total_mass_kg"), std::string::npos);
}

TEST(RobotModel, RejectsAdhesionFactorsOutsideZeroToOne) {
  std::string text = std::regex_replace(readConfig(), std::regex("rust: 0.5"), "rust: 1.5");
  EXPECT_NE(loadError(text).find("adhesion.conditions.rust"), std::string::npos);
}

TEST(RobotModel, RejectsLegsTooShortForTheNominalStance) {
  std::string text =
      std::regex_replace(readConfig(), std::regex("tibia_length_m: 0.20"), "tibia_length_m: 0.05");
  text = std::regex_replace(text, std::regex("femur_length_m: 0.20"), "femur_length_m: 0.05");
  const std::string msg = loadError(text);
  EXPECT_NE(msg.find("cannot reach its nominal foothold"), std::string::npos) << msg;
}

TEST(RobotModel, RejectsAMissingFile) {
  EXPECT_THROW(RobotModel::load("/nonexistent/robot.yaml"), InputError);
}

TEST(AdhesionModel, RoughAndTiltedPatchesHoldLess) {
  const RobotModel m = RobotModel::load(kConfig);
  const AdhesionModel& a = m.adhesion();
  EXPECT_DOUBLE_EQ(a.patchFactor(1.0, 0.0, 0.0), 1.0);
  EXPECT_LT(a.patchFactor(1.0, 0.003, 0.0), 0.4);
  EXPECT_GT(a.patchFactor(1.0, 0.001, 0.0), a.patchFactor(1.0, 0.002, 0.0));
  EXPECT_GT(a.patchFactor(1.0, 0.0, 0.05), a.patchFactor(1.0, 0.0, 0.2));
  EXPECT_DOUBLE_EQ(a.patchFactor(0.0, 0.0, 0.0), 0.0);
}

}  // namespace
}  // namespace ferroclimb

#include "ferroclimb/foothold_planner/static_stability.h"

#include <gtest/gtest.h>

#include <cmath>

namespace ferroclimb {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kG = 9.81;

RobotModel robot() { return RobotModel::load(FERROCLIMB_SOURCE_DIR "/config/magnecko.yaml"); }

// The nominal stance on a plane: the body pose T_world_base, the feet where the nominal stance
// puts them, surface normal = base z.
struct Stance {
  Eigen::Isometry3d T_world_base;
  std::array<Eigen::Vector3d, kNumLegs> q;
  std::array<FootContact, kNumLegs> feet;
};

Stance nominalStance(const RobotModel& model, const Eigen::Isometry3d& T_world_base,
                     double quality = 1.0) {
  Stance s{T_world_base, model.nominalJoints(), {}};
  const auto feet_base = model.nominalFeet_base();
  for (int i = 0; i < kNumLegs; ++i) {
    s.feet[i].p_world = T_world_base * feet_base[i];
    s.feet[i].n_world = T_world_base.linear().col(2);
    s.feet[i].quality = quality;
  }
  return s;
}

Eigen::Isometry3d pose(const Eigen::Vector3d& p, double roll, double pitch) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = p;
  T.linear() = (Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  return T;
}

const Eigen::Vector3d kGravity(0, 0, -kG);
const std::array<bool, kNumLegs> kAllFour = {true, true, true, true};
const std::array<bool, kNumLegs> kWithoutRH = {true, true, true, false};

Eigen::Isometry3d ceilingPose() { return pose({0, 0, 2.38}, kPi, 0.0); }
Eigen::Isometry3d wallPose() { return pose({-0.12, 0, 1.0}, 0.0, -kPi / 2); }

TEST(StaticStability, FourFeetOnACeilingShareTheWeightEvenly) {
  const RobotModel model = robot();
  StaticStabilityChecker checker(model);
  const Stance s = nominalStance(model, ceilingPose());
  const auto r = checker.evaluate(s.T_world_base, s.q, s.feet, kAllFour, kGravity);
  ASSERT_TRUE(r.feasible);
  // Σ pulls = W, so the least possible largest pull is W/4 (the stance is symmetric).
  const double W = model.totalMass_kg() * kG;
  EXPECT_NEAR(r.adhesion_margin, 1.0 - (W / 4) / 140.0, 1e-6);
}

TEST(StaticStability, ThreeFeetOnAFrictionlessCeilingCarryHalfTheWeightOnTheDiagonal) {
  // With μ = 0 the forces are unique: the CoM lies on the RF-LH diagonal, so RF and LH each pull
  // W/2 and LF carries nothing. Derated capacity 280 N / 2 = 140 N per magnet.
  const RobotModel model = robot();
  StaticStabilityConfig config;
  config.friction_coefficient = 0.0;
  StaticStabilityChecker checker(model, config);
  const Stance s = nominalStance(model, ceilingPose());
  const auto r = checker.evaluate(s.T_world_base, s.q, s.feet, kWithoutRH, kGravity);
  ASSERT_TRUE(r.feasible);
  const double W = model.totalMass_kg() * kG;
  EXPECT_NEAR(r.margin_N, 140.0 - W / 2, 1e-6);
  EXPECT_NEAR(r.adhesion_margin, 1.0 - (W / 2) / 140.0, 1e-6);
  EXPECT_NEAR(r.f_world[index(Leg::kRF)].z(), W / 2, 1e-6);
  EXPECT_NEAR(r.f_world[index(Leg::kLH)].z(), W / 2, 1e-6);
  EXPECT_NEAR(r.f_world[index(Leg::kLF)].z(), 0.0, 1e-6);
}

TEST(StaticStability, APayloadBeyondTwiceTheDeratedPullTearsTheCeilingStanceOff) {
  // W/2 = 140 N at a total mass of 2 * 140 / 9.81 = 28.54 kg.
  const RobotModel model = robot();
  const double threshold_kg = 2 * 140.0 / kG - model.totalMass_kg();
  for (double delta : {-0.3, 0.3}) {
    StaticStabilityConfig config;
    config.friction_coefficient = 0.0;
    config.payload_kg = threshold_kg + delta;
    StaticStabilityChecker checker(model, config);
    const Stance s = nominalStance(model, ceilingPose());
    const auto r = checker.evaluate(s.T_world_base, s.q, s.feet, kWithoutRH, kGravity);
    EXPECT_EQ(r.feasible, delta < 0) << "payload " << config.payload_kg;
    EXPECT_NEAR(r.margin_N, -delta * kG / 2, 1e-6);
  }
}

TEST(StaticStability, NoFrictionDistributionSavesAPullAboveAThirdOfTheCapacityTotal) {
  // Three magnets can hold at most 3 × 140 N together whatever the friction does.
  const RobotModel model = robot();
  StaticStabilityConfig config;
  config.payload_kg = 3 * 140.0 / kG - model.totalMass_kg() + 0.5;
  StaticStabilityChecker checker(model, config);
  const Stance s = nominalStance(model, ceilingPose());
  EXPECT_FALSE(checker.evaluate(s.T_world_base, s.q, s.feet, kWithoutRH, kGravity).feasible);
}

TEST(StaticStability, AWallStanceIsHeldByFrictionOfTheMagnetsPreload) {
  // On a wall Σ F_z = 0, so the shear W is carried by μ·Σ(F_z + C) = 4 μ C (inscribed octagon:
  // μ cos(π/8) when the shear points at a facet, as it does here). The margin is what is left of C.
  const RobotModel model = robot();
  StaticStabilityChecker checker(model);
  const Stance s = nominalStance(model, wallPose());
  const auto r = checker.evaluate(s.T_world_base, s.q, s.feet, kAllFour, kGravity);
  ASSERT_TRUE(r.feasible);
  const double W = model.totalMass_kg() * kG;
  const double mu = model.magnet().friction_coefficient();
  EXPECT_NEAR(r.margin_N, 140.0 - W / (4 * mu * std::cos(kPi / 8)), 1e-4);
  // Upper feet (front legs, body x = up) are pulled off by the tipping moment, lower ones pushed.
  EXPECT_LT(r.f_world[index(Leg::kLF)].dot(s.feet[0].n_world), 0.0);
}

TEST(StaticStability, AWallOfWoodOrAFrictionlessMagnetHoldsNothing) {
  const RobotModel model = robot();
  StaticStabilityChecker steel(model);
  const Stance wood = nominalStance(model, wallPose(), 0.0);
  EXPECT_FALSE(steel.evaluate(wood.T_world_base, wood.q, wood.feet, kAllFour, kGravity).feasible);
  StaticStabilityConfig config;
  config.friction_coefficient = 0.0;
  StaticStabilityChecker frictionless(model, config);
  const Stance s = nominalStance(model, wallPose());
  EXPECT_FALSE(frictionless.evaluate(s.T_world_base, s.q, s.feet, kAllFour, kGravity).feasible);
}

TEST(StaticStability, PoorAdhesionLowersTheMarginInProportion) {
  const RobotModel model = robot();
  StaticStabilityChecker checker(model);
  const Stance clean = nominalStance(model, ceilingPose(), 1.0);
  const Stance rusty = nominalStance(model, ceilingPose(), 0.5);
  const auto a = checker.evaluate(clean.T_world_base, clean.q, clean.feet, kWithoutRH, kGravity);
  const auto b = checker.evaluate(rusty.T_world_base, rusty.q, rusty.feet, kWithoutRH, kGravity);
  ASSERT_TRUE(a.feasible);
  EXPECT_NEAR(a.margin_N - b.margin_N, 70.0, 1e-6);  // capacity 140 → 70 N
}

TEST(StaticStability, FlatGroundNeedsNoMagnets) {
  const RobotModel model = robot();
  StaticStabilityChecker checker(model);
  const Stance s = nominalStance(model, pose({0, 0, 0.12}, 0, 0), 0.0);
  const auto r = checker.evaluate(s.T_world_base, s.q, s.feet, kWithoutRH, kGravity);
  EXPECT_TRUE(r.feasible);
  EXPECT_DOUBLE_EQ(r.adhesion_margin, 1.0);
}

TEST(StaticStability, TorqueLimitsAreEnforced) {
  // With 1 % of the peak torque the ceiling stance cannot be held; the failure names torque.
  const RobotModel model = robot();
  StaticStabilityConfig config;
  config.torque_limit_fraction = 0.01;
  StaticStabilityChecker checker(model, config);
  const Stance s = nominalStance(model, ceilingPose());
  const auto r = checker.evaluate(s.T_world_base, s.q, s.feet, kAllFour, kGravity);
  EXPECT_FALSE(r.feasible);
  EXPECT_EQ(r.failure, StabilityFailure::kTorque);
}

}  // namespace
}  // namespace ferroclimb

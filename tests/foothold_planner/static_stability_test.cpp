#include "ferroclimb/foothold_planner/static_stability.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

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

TEST(StaticStability, ALandedPadPressedWithoutItsMagnetLeavesThePressToTheOtherFeet) {
  // A foot that has just landed pushes at least its press and holds by friction alone: on a
  // ceiling the three magnets then carry the weight and the press. With a payload that brings the
  // weight to 410 N, four magnets (4 × 140 N derated) hold, three cannot hold 410 + 20 N.
  const RobotModel model = robot();
  const double press = 20.0;
  Stance s = nominalStance(model, ceilingPose());
  StaticStabilityChecker light(model);
  const auto four = light.evaluate(s.T_world_base, s.q, s.feet, kAllFour, kGravity);
  ASSERT_DOUBLE_EQ(model.magnet().touchdown_press_N, press);
  s.feet[index(Leg::kLF)] = landedUnmagnetised(s.feet[index(Leg::kLF)], model.magnet());
  const auto landed = light.evaluate(s.T_world_base, s.q, s.feet, kAllFour, kGravity);
  ASSERT_TRUE(four.feasible);
  ASSERT_TRUE(landed.feasible);
  EXPECT_GE(landed.f_world[index(Leg::kLF)].dot(s.feet[index(Leg::kLF)].n_world), press - 1e-6);
  EXPECT_LT(landed.stability_margin, four.stability_margin);
  EXPECT_GT(landed.max_pull_N, four.max_pull_N);

  StaticStabilityConfig heavy;
  heavy.payload_kg = 410.0 / kG - model.totalMass_kg();
  StaticStabilityChecker loaded(model, heavy);
  const Stance magnets = nominalStance(model, ceilingPose());
  EXPECT_TRUE(loaded.evaluate(s.T_world_base, s.q, magnets.feet, kAllFour, kGravity).feasible);
  EXPECT_FALSE(loaded.evaluate(s.T_world_base, s.q, s.feet, kAllFour, kGravity).feasible);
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
  // The pad tips over its edge (r / L = 0.5) before it slides (0.57): the lower of the two.
  const double mu = model.stanceFrictionCoefficient();
  EXPECT_NEAR(mu,
              std::min(model.magnet().friction_coefficient(),
                       model.magnet().pad_radius_m / model.legGeometry().foot_length_m),
              1e-12);
  EXPECT_LT(mu, model.magnet().friction_coefficient());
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

// A stance of the heuristic planner's wall_to_ground plan (bench variant 6): four feet on the
// floor, body turned 180° about z. Nothing pulls, so the adhesion margin is 1; the simplex
// pivoted on a round-off entry of 1e-8 and answered a largest pull ratio of 1.017 (margin
// -0.017) for a distribution that broke equilibrium by 15 N.
TEST(StaticStability, AFloorStanceOfTheHeuristicPlanPullsNoMagnet) {
  const RobotModel model = robot();
  StaticStabilityChecker checker(model);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(1.0283473967749432, 0.25675120873984936, 0.12);
  const std::array<Eigen::Vector3d, kNumLegs> q = {
      Eigen::Vector3d(0.12579773079067458, -0.77166656719105697, 2.2693811499645502),
      Eigen::Vector3d(-0.12491668643960274, -0.77178830795383302, 2.2707077713765105),
      Eigen::Vector3d(0.052026797294931093, -0.73065580606778946, 2.0452453332248668),
      Eigen::Vector3d(0.078091441867906841, -0.76616207997852648, 2.2217846800550598)};
  std::array<FootContact, kNumLegs> feet;
  feet[0].p_world = {0.7586573866697619, -0.053385913778944645, 0};
  feet[1].p_world = {0.75865659917023143, 0.56656198091015753, 0};
  feet[2].p_world = {1.3586614173228344, -0.053733194645572593, 0};
  feet[3].p_world = {1.3124118780446055, 0.56697384808536033, 0};
  const auto r = checker.evaluate(T, q, feet, kAllFour, kGravity);
  ASSERT_TRUE(r.feasible);
  EXPECT_GT(r.stability_margin, 1.0);
  EXPECT_DOUBLE_EQ(r.adhesion_margin, 1.0);
  EXPECT_NEAR(r.max_pull_N, 0.0, 1e-6);
}

// Property: for random stances (feet on floors, walls, ceilings and slopes, of every quality from
// non-magnetic to bare steel, three or four in support, any body orientation) a feasible answer
// has a stability margin >= 0 and an adhesion margin in [0, 1]: the distribution that holds the
// robot with every pull within its capacity has a largest pull ratio of at most 1.
TEST(StaticStability, FeasibleStancesHaveMarginsInTheirRanges) {
  const RobotModel model = robot();
  std::mt19937 rng(20261214);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const std::array<double, 7> qualities = {0.0, 0.0, 0.02, 0.3, 0.5, 0.7, 1.0};
  int feasible = 0, pulling = 0, infeasible = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    StaticStabilityConfig config;
    config.payload_kg = u(rng) < 0.3 ? 4.0 * u(rng) : 0.0;
    config.check_torques = u(rng) < 0.8;
    if (u(rng) < 0.2) config.torque_limit_fraction = 0.1 + 0.5 * u(rng);
    const StaticStabilityChecker checker(model, config);
    // Half the stances stand on one floor, wall or ceiling (coplanar feet: the equilibrium rows
    // are dependent, the degenerate case), the others anywhere with each foot on its own surface.
    const bool one_plane = u(rng) < 0.5;
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    if (one_plane) {
      const std::array<Eigen::Isometry3d, 3> planes = {pose({0, 0, 0.12}, 0, 0), wallPose(),
                                                       ceilingPose()};
      T = planes[static_cast<int>(u(rng) * 3) % 3];
      // Headings along the axes, as plans on axis-aligned structures have, or any.
      const double yaw =
          u(rng) < 0.5 ? kPi / 2 * (static_cast<int>(u(rng) * 4) % 4) : 2 * kPi * u(rng);
      T.linear() = T.linear() * Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ());
      T.translation() += T.linear() * Eigen::Vector3d(u(rng), u(rng), 0.0);
    } else {
      T.linear() = Eigen::Quaterniond(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5)
                       .normalized()
                       .toRotationMatrix();
      T.translation() = Eigen::Vector3d(u(rng), u(rng), 1.0 + u(rng));
    }
    Stance s = nominalStance(model, T);
    for (int i = 0; i < kNumLegs; ++i) {
      FootContact& f = s.feet[i];
      Eigen::Vector3d move = 0.05 * Eigen::Vector3d(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5);
      if (one_plane) {
        move -= move.dot(f.n_world) * f.n_world;
      } else {
        // The body's plane tilted by up to 100°, so that stances span concave corners.
        const Eigen::Vector3d axis =
            Eigen::Vector3d(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5).normalized();
        const double tilt = u(rng) < 0.5 ? 0.0 : (u(rng) < 0.5 ? kPi / 2 : 1.75 * u(rng));
        f.n_world = Eigen::AngleAxisd(tilt, axis) * f.n_world;
      }
      f.p_world += move;
      f.quality =
          u(rng) < 0.7 ? qualities[static_cast<int>(u(rng) * qualities.size()) % 7] : u(rng);
      s.q[i] += 0.3 * Eigen::Vector3d(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5);
    }
    std::array<bool, kNumLegs> support = kAllFour;
    if (u(rng) < 0.5) support[static_cast<int>(u(rng) * 4) % 4] = false;
    const auto r = checker.evaluate(s.T_world_base, s.q, s.feet, support, kGravity);
    if (!r.feasible) {
      ++infeasible;
      EXPECT_LT(r.stability_margin, 0.0) << "trial " << trial;
      continue;
    }
    ++feasible;
    if (r.adhesion_margin < 1.0 - 1e-9) ++pulling;
    EXPECT_GE(r.stability_margin, 0.0) << "trial " << trial;
    EXPECT_GE(r.adhesion_margin, -1e-9) << "trial " << trial;
    EXPECT_LE(r.adhesion_margin, 1.0 + 1e-9) << "trial " << trial;
    // On a floor, with the centre of mass inside the support polygon, every foot can push:
    // nothing needs to pull.
    const bool four = support == kAllFour;
    if (one_plane && four && T.linear().col(2).z() > 0.99 && config.torque_limit_fraction == 1.0)
      EXPECT_DOUBLE_EQ(r.adhesion_margin, 1.0) << "trial " << trial;
  }
  // The sample spans both outcomes and stances that hang on their magnets.
  EXPECT_GT(feasible, 300);
  EXPECT_GT(infeasible, 300);
  EXPECT_GT(pulling, 150);
}

}  // namespace
}  // namespace ferroclimb

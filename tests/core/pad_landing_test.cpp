#include "ferroclimb/core/pad_landing.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "ferroclimb/core/robot_model.h"

namespace ferroclimb {
namespace {

constexpr double kPi = 3.14159265358979323846;

Eigen::Vector3d anyPerpendicular(const Eigen::Vector3d& v) {
  const Eigen::Vector3d t =
      std::abs(v.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  return v.cross(t).normalized();
}

// The lowest point along n of the rim of a disc (centre c, normal a, radius r).
double lowestRimHeight(const Eigen::Vector3d& c, const Eigen::Vector3d& a, double r,
                       const Eigen::Vector3d& n) {
  const Eigen::Vector3d u = anyPerpendicular(a), w = a.cross(u);
  double lowest = 1e9;
  for (int k = 0; k < 3600; ++k) {
    const double phi = 2.0 * kPi * k / 3600;
    lowest = std::min(lowest, n.dot(c + r * (std::cos(phi) * u + std::sin(phi) * w)));
  }
  return lowest;
}

TEST(PadRoll, TouchesWithTheLowestEdgeAndLiesFlatAfterTheRoll) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> unit(-1.0, 1.0), tilt_deg(2.0, 50.0);
  const double r = 0.03, L = 0.06;
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d n = Eigen::Vector3d(unit(rng), unit(rng), unit(rng)).normalized();
    const Eigen::Vector3d side = anyPerpendicular(n);
    const Eigen::Vector3d k = Eigen::AngleAxisd(kPi * unit(rng), n) * side;
    const double tilt = tilt_deg(rng) * kPi / 180.0;
    // A face normal tilted from n by `tilt`, the ankle L along it from the face's centre.
    const Eigen::Vector3d a = Eigen::AngleAxisd(-tilt, k) * n;
    const Eigen::Vector3d ankle(unit(rng), unit(rng), unit(rng));
    const PadLanding roll = padRoll(ankle, a, n, r, L);
    ASSERT_TRUE(roll.ok);
    EXPECT_NEAR(roll.tilt_rad, tilt, 1e-9);
    // The pivot is the rim's lowest point along n.
    EXPECT_NEAR(n.dot(roll.pivot_world), lowestRimHeight(ankle - L * a, a, r, n), 1e-6);
    // Turned by the tilt about the axis, the face normal is n and the ankle stands L above the
    // surface through the pivot, over the pad's centre.
    const Eigen::AngleAxisd R(roll.tilt_rad, roll.axis_world);
    EXPECT_LT((R * a - n).norm(), 1e-9);
    const Eigen::Vector3d ankle_flat = roll.pivot_world + R * (ankle - roll.pivot_world);
    EXPECT_NEAR(n.dot(ankle_flat - roll.pivot_world), L, 1e-9);
    const Eigen::Vector3d face_flat = roll.pivot_world + R * (ankle - L * a - roll.pivot_world);
    EXPECT_NEAR((face_flat - roll.pivot_world).norm(), r, 1e-9);
    EXPECT_LT((ankle_flat - (face_flat + L * n)).norm(), 1e-9);
  }
}

TEST(PadLanding, TouchesDownWhereRollingThePadFlatEndsOnTheFoothold) {
  const RobotModel robot = RobotModel::load(FERROCLIMB_SOURCE_DIR "/config/magnecko.yaml");
  const double r = robot.magnet().pad_radius_m;
  const double L = robot.legGeometry().foot_length_m;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  int checked = 0, tilted = 0;
  for (Leg l : kAllLegs) {
    const LegKinematics& leg = robot.leg(l);
    for (int i = 0; i < 400; ++i) {
      // Footholds around the nominal one, on surfaces tilted up to 60° from the base plane.
      const Eigen::Vector3d nominal =
          leg.p_base_hip() + 0.3 * leg.p_base_hip().normalized() + Eigen::Vector3d(0.0, 0.0, -0.15);
      const Eigen::Vector3d foot =
          nominal + 0.08 * Eigen::Vector3d(unit(rng), unit(rng), unit(rng));
      const Eigen::Vector3d n =
          Eigen::AngleAxisd(kPi / 3.0 * unit(rng),
                            Eigen::Vector3d(unit(rng), unit(rng), 0.0).normalized()) *
          Eigen::Vector3d::UnitZ();
      const PadLanding landing = padLanding(leg, Eigen::Isometry3d::Identity(), foot, n, r);
      if (!landing.ok) continue;
      ++checked;
      EXPECT_TRUE(leg.withinLimits(landing.q));
      EXPECT_LT((leg.ankle_base(landing.q) - landing.ankle_world).norm(), 1e-6);
      EXPECT_NEAR(landing.tilt_rad, leg.ankleTilt_rad(landing.q, n), 1e-6);
      // The pivot is on the surface, and the roll takes the touchdown ankle over the foothold.
      EXPECT_NEAR(n.dot(landing.pivot_world - foot), 0.0, 1e-9);
      if (landing.axis_world.isZero()) continue;
      ++tilted;
      const Eigen::AngleAxisd R(landing.tilt_rad, landing.axis_world);
      const Eigen::Vector3d rolled =
          landing.pivot_world + R * (landing.ankle_world - landing.pivot_world);
      EXPECT_LT((rolled - (foot + L * n)).norm(), 1e-5);
      // ... which is the roll padRoll finds from the touchdown itself.
      const Eigen::Vector3d a = -leg.tibiaDirection_base(landing.q);
      const PadLanding from_touchdown = padRoll(landing.ankle_world, a, n, r, L);
      EXPECT_LT((from_touchdown.pivot_world - landing.pivot_world).norm(), 1e-5);
    }
  }
  EXPECT_GT(checked, 400);
  EXPECT_GT(tilted, 300);
}

}  // namespace
}  // namespace ferroclimb

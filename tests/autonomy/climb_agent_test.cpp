// The climb agent's rule for where a receding-horizon segment may end: a stance the planner can
// start from.
#include <gtest/gtest.h>

#include <cmath>

#include "ferroclimb/autonomy/climb_agent.h"

namespace ferroclimb {
namespace {

constexpr double kH = 0.12;  // nominal height, m

/// Four feet on a wall (normal +x) around the origin, the body kH off it, its z along the normal.
PlanStance wallStance() {
  PlanStance s;
  const double y[4] = {0.31, -0.31, 0.31, -0.31}, z[4] = {0.31, 0.31, -0.31, -0.31};
  for (int i = 0; i < kNumLegs; ++i) {
    s.feet[i].p_world = Eigen::Vector3d(0.0, y[i], z[i]);
    s.feet[i].n_world = Eigen::Vector3d::UnitX();
  }
  s.T_world_base = Eigen::Isometry3d::Identity();
  s.T_world_base.linear() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitY()).toRotationMatrix();
  s.T_world_base.translation() = Eigen::Vector3d(kH, 0.0, 0.0);
  return s;
}

bool ok(const PlanStance& s) { return stanceStandsOverItsFeet(s, kH, 0.35, 0.4); }

TEST(StanceStandsOverItsFeet, TheNominalStanceOnAWall) {
  ASSERT_NEAR(wallStance().T_world_base.linear().col(2).x(), 1.0, 1e-12);
  EXPECT_TRUE(ok(wallStance()));
}

TEST(StanceStandsOverItsFeet, NotWithTheBodyTiltedIntoACorner) {
  PlanStance s = wallStance();
  for (double deg : {15.0, 25.0, 45.0}) {
    s.T_world_base.linear() =
        Eigen::AngleAxisd(deg * M_PI / 180.0, Eigen::Vector3d::UnitY()).toRotationMatrix() *
        wallStance().T_world_base.linear();
    EXPECT_EQ(ok(s), deg < 20.0) << deg << " deg";
  }
}

TEST(StanceStandsOverItsFeet, NotWithTheBodyPulledOffTheSurface) {
  PlanStance s = wallStance();
  for (double k : {1.3, 1.5, 2.0, 0.5}) {
    s.T_world_base.translation().x() = k * kH;
    EXPECT_EQ(ok(s), k == 1.3) << k << " x nominal";
  }
}

TEST(StanceStandsOverItsFeet, NotWithFeetOnTwoSurfaces) {
  PlanStance s = wallStance();
  // The front feet on a ceiling above (normal −z): the middle of a transition.
  s.feet[0].n_world = s.feet[1].n_world = -Eigen::Vector3d::UnitZ();
  EXPECT_FALSE(ok(s));
}

}  // namespace
}  // namespace ferroclimb

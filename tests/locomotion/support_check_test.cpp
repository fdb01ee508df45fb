#include "ferroclimb/locomotion/support_check.h"

#include <gtest/gtest.h>

namespace ferroclimb {
namespace {

constexpr double kMass = 11.3;
const Eigen::Vector3d kGravity(0, 0, -9.81);

std::array<SupportContact, kNumLegs> square(const Eigen::Vector3d& n, double adhesion_N, double z) {
  std::array<SupportContact, kNumLegs> c;
  const double xs[] = {0.31, 0.31, -0.31, -0.31}, ys[] = {0.31, -0.31, 0.31, -0.31};
  for (int i = 0; i < kNumLegs; ++i) {
    c[i].active = true;
    c[i].p_world = Eigen::Vector3d(xs[i], ys[i], z);
    c[i].n_world = n;
    c[i].adhesion_N = adhesion_N;
    c[i].pull_limit_N = adhesion_N / 2.0;  // safety factor 2
  }
  return c;
}

void expectBalanced(const SupportResult& r, const Eigen::Vector3d& com) {
  Eigen::Vector3d force = kMass * kGravity;
  for (const Eigen::Vector3d& f : r.f_world) force += f;
  EXPECT_LT(force.norm(), 0.02 * kMass * 9.81);
}

TEST(SupportCheck, FourFeetOnTheGroundHoldWithoutMagnets) {
  const auto contacts = square(Eigen::Vector3d::UnitZ(), 0.0, 0.0);
  const SupportResult r = checkSupport(contacts, kMass, Eigen::Vector3d(0, 0, 0.15), kGravity);
  EXPECT_TRUE(r.feasible);
  expectBalanced(r, Eigen::Vector3d(0, 0, 0.15));
  for (const auto& f : r.f_world) EXPECT_GT(f.z(), -1e-6);  // contact only pushes
}

TEST(SupportCheck, ThreeFeetOnTheGroundHoldOnlyWithTheComInsideTheirTriangle) {
  auto contacts = square(Eigen::Vector3d::UnitZ(), 0.0, 0.0);
  contacts[0].active = false;  // LF lifted: triangle RF, LH, RH
  // Inside the triangle (towards RH) holds; towards the lifted LF corner it tips.
  EXPECT_TRUE(
      checkSupport(contacts, kMass, Eigen::Vector3d(-0.08, -0.08, 0.15), kGravity).feasible);
  EXPECT_FALSE(checkSupport(contacts, kMass, Eigen::Vector3d(0.08, 0.08, 0.15), kGravity).feasible);
  // The same place holds when the three remaining magnets pull.
  for (int i = 1; i < kNumLegs; ++i) {
    contacts[i].adhesion_N = 280.0;
    contacts[i].pull_limit_N = 140.0;
  }
  EXPECT_TRUE(checkSupport(contacts, kMass, Eigen::Vector3d(0.08, 0.08, 0.15), kGravity).feasible);
}

TEST(SupportCheck, OnACeilingOnlyMagnetsHold) {
  const Eigen::Vector3d down = -Eigen::Vector3d::UnitZ();
  EXPECT_FALSE(
      checkSupport(square(down, 0.0, 2.0), kMass, Eigen::Vector3d(0, 0, 1.85), kGravity).feasible);
  auto contacts = square(down, 280.0, 2.0);
  contacts[3].active = false;
  const SupportResult r = checkSupport(contacts, kMass, Eigen::Vector3d(0, 0, 1.85), kGravity);
  EXPECT_TRUE(r.feasible);
  expectBalanced(r, Eigen::Vector3d(0, 0, 1.85));
  // Too heavy for the allowed pull: 3 × 20 N cannot hold 111 N.
  for (auto& c : contacts) {
    c.adhesion_N = 40.0;
    c.pull_limit_N = 20.0;
  }
  EXPECT_FALSE(checkSupport(contacts, kMass, Eigen::Vector3d(0, 0, 1.85), kGravity).feasible);
}

TEST(SupportCheck, OnAWallFrictionNeedsMagnetPreload) {
  // Wall facing -x; feet on x = 0, the body hangs off it at x = -0.15.
  auto contacts = square(-Eigen::Vector3d::UnitX(), 0.0, 0.0);
  for (auto& c : contacts) c.p_world = Eigen::Vector3d(0.0, c.p_world.x(), 1.0 + c.p_world.y());
  EXPECT_FALSE(checkSupport(contacts, kMass, Eigen::Vector3d(-0.15, 0, 1.0), kGravity).feasible);
  for (auto& c : contacts) {
    c.adhesion_N = 280.0;
    c.pull_limit_N = 140.0;
  }
  contacts[1].active = false;
  EXPECT_TRUE(checkSupport(contacts, kMass, Eigen::Vector3d(-0.15, 0, 1.0), kGravity).feasible);
}

TEST(SupportCheck, ThePullLimitBindsApartFromTheCone) {
  // Ceiling, three feet, full magnets for friction but a pull limit per foot: 111 N of weight
  // needs about 37 N each (the check keeps 10 % back).
  auto contacts = square(-Eigen::Vector3d::UnitZ(), 280.0, 2.0);
  contacts[3].active = false;
  const Eigen::Vector3d com(0.05, 0.05, 1.85);  // inside the triangle of the three feet
  for (auto& c : contacts) c.pull_limit_N = 30.0;
  EXPECT_FALSE(checkSupport(contacts, kMass, com, kGravity).feasible);
  for (auto& c : contacts) c.pull_limit_N = 60.0;
  EXPECT_TRUE(checkSupport(contacts, kMass, com, kGravity).feasible);
}

TEST(SupportCheck, NoFeetOrNaNNeverHolds) {
  std::array<SupportContact, kNumLegs> none;
  EXPECT_FALSE(checkSupport(none, kMass, Eigen::Vector3d::Zero(), kGravity).feasible);
  const auto contacts = square(Eigen::Vector3d::UnitZ(), 0.0, 0.0);
  EXPECT_FALSE(checkSupport(contacts, kMass, Eigen::Vector3d(NAN, 0, 0), kGravity).feasible);
}

}  // namespace
}  // namespace ferroclimb

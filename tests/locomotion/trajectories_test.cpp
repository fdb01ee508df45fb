#include "ferroclimb/locomotion/trajectories.h"

#include <gtest/gtest.h>

#include <cmath>

namespace ferroclimb {
namespace {

TEST(MinJerk, StartsAndEndsAtRestAndIsMonotonic) {
  EXPECT_DOUBLE_EQ(minJerk(0.0).s, 0.0);
  EXPECT_DOUBLE_EQ(minJerk(1.0).s, 1.0);
  EXPECT_DOUBLE_EQ(minJerk(0.0).ds_dtau, 0.0);
  EXPECT_DOUBLE_EQ(minJerk(1.0).ds_dtau, 0.0);
  EXPECT_DOUBLE_EQ(minJerk(0.5).s, 0.5);
  double last = -1.0;
  for (int i = 0; i <= 100; ++i) {
    const double s = minJerk(i / 100.0).s;
    EXPECT_GE(s, last);
    last = s;
  }
}

TEST(BodyShift, VelocityIsTheDerivativeOfPosition) {
  Eigen::Isometry3d a = Eigen::Isometry3d::Identity(), b = Eigen::Isometry3d::Identity();
  a.translation() << 0.1, 0.2, 0.3;
  b.translation() << 0.5, -0.1, 0.35;
  b.linear() =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.3, 0.5, 1.0).normalized()).toRotationMatrix();
  const double T = 0.8, h = 1e-6;
  for (double t : {0.1, 0.37, 0.6}) {
    const BodyReference r0 = bodyShift(a, b, T, t), r1 = bodyShift(a, b, T, t + h);
    const Eigen::Vector3d v_fd =
        (r1.T_world_base.translation() - r0.T_world_base.translation()) / h;
    EXPECT_LT((v_fd - r0.v_world_base).norm(), 1e-4);
    const Eigen::AngleAxisd dR(r1.T_world_base.linear() * r0.T_world_base.linear().transpose());
    const Eigen::Vector3d w_fd = dR.axis() * dR.angle() / h;
    EXPECT_LT((w_fd - r0.w_world_base).norm(), 1e-4);
  }
  EXPECT_TRUE(bodyShift(a, b, T, T + 1.0).T_world_base.isApprox(b, 1e-9));
  EXPECT_TRUE(bodyShift(a, b, T, -1.0).T_world_base.isApprox(a, 1e-9));
}

TEST(SwingTrajectory, LeavesAndArrivesAlongTheNormalsAndClearsTheSurface) {
  // Ground to wall: lift off the floor (n = +z), land on a wall facing -x.
  const Eigen::Vector3d from(0.0, 0.0, 0.06), to(0.4, 0.0, 0.3);
  const Eigen::Vector3d n_from = Eigen::Vector3d::UnitZ(), n_to = -Eigen::Vector3d::UnitX();
  const SwingTrajectory swing(from, n_from, to, n_to, 0.05, 0.5);
  EXPECT_TRUE(swing.at(0.0).p.isApprox(from));
  EXPECT_TRUE(swing.at(0.5).p.isApprox(to));
  // Early and late in the swing the motion points along the normals.
  const Eigen::Vector3d early = (swing.at(0.02).p - from).normalized();
  const Eigen::Vector3d late = (to - swing.at(0.48).p).normalized();
  EXPECT_GT(early.dot(n_from), 0.99);
  EXPECT_GT(late.dot(-n_to), 0.99);
  // Velocity is the derivative of position.
  for (double t : {0.1, 0.25, 0.4}) {
    const Eigen::Vector3d v_fd = (swing.at(t + 1e-6).p - swing.at(t).p) / 1e-6;
    EXPECT_LT((v_fd - swing.at(t).v).norm(), 1e-4);
  }
}

TEST(SwingTrajectory, PeaksAtTheClearanceOnAFlatStep) {
  const Eigen::Vector3d n = Eigen::Vector3d::UnitZ();
  const SwingTrajectory swing(Eigen::Vector3d(0, 0, 0), n, Eigen::Vector3d(0.2, 0, 0), n, 0.05,
                              0.4);
  double peak = 0.0;
  for (int i = 0; i <= 400; ++i) peak = std::max(peak, swing.at(i * 0.001).p.z());
  EXPECT_NEAR(peak, 0.05, 1e-3);
}

TEST(SmoothTrapezoid, RisesSmoothlyToItsPlateauAndEndsAtRest) {
  for (double ramp : {0.1, 0.3, 0.5}) {
    EXPECT_DOUBLE_EQ(smoothTrapezoid(0.0, ramp).s, 0.0);
    EXPECT_NEAR(smoothTrapezoid(1.0, ramp).s, 1.0, 1e-12);
    EXPECT_NEAR(smoothTrapezoid(0.5, ramp).s, 0.5, 1e-12);
    EXPECT_NEAR(smoothTrapezoid(0.0, ramp).ds_dtau, 0.0, 1e-12);
    EXPECT_NEAR(smoothTrapezoid(1.0, ramp).ds_dtau, 0.0, 1e-12);
    double peak = 0.0, last_rate = 0.0;
    for (int i = 0; i <= 1000; ++i) {
      const double tau = i * 1e-3;
      const MinJerk m = smoothTrapezoid(tau, ramp);
      const double fd = (smoothTrapezoid(tau + 1e-7, ramp).s - m.s) / 1e-7;
      if (tau < 1.0) EXPECT_NEAR(fd, m.ds_dtau, 1e-5) << ramp << " " << tau;
      // The rate is continuous (its derivative is bounded by π / (2 ramp (1 − ramp))).
      if (i > 0) EXPECT_LT(std::abs(m.ds_dtau - last_rate), 1e-3 * M_PI / (ramp * (1 - ramp)));
      last_rate = m.ds_dtau;
      peak = std::max(peak, m.ds_dtau);
    }
    EXPECT_NEAR(peak, 1.0 / (1.0 - ramp), 1e-9);
  }
}

TEST(SwingTrajectory, MovesAlongItsPathWithASmoothTrapezoidalTimeLaw) {
  // A 0.3 m ground step: the foot's speed peaks at 1/(1 − 0.2) × length ÷ duration, in the
  // swing's middle part, and the path is covered in proportion to the time law.
  const Eigen::Vector3d n = Eigen::Vector3d::UnitZ();
  const double T = 0.3;
  const SwingTrajectory swing(Eigen::Vector3d(0, 0, 0.06), n, Eigen::Vector3d(0.3, 0, 0.06), n,
                              0.05, T, SwingTiming::kTrapezoidArcLength);
  EXPECT_TRUE(swing.at(0.0).p.isApprox(Eigen::Vector3d(0, 0, 0.06)));
  EXPECT_TRUE(swing.at(T).p.isApprox(Eigen::Vector3d(0.3, 0, 0.06)));
  for (double t : {0.02, 0.1, 0.15, 0.25}) {
    const Eigen::Vector3d v_fd = (swing.at(t + 1e-7).p - swing.at(t).p) / 1e-7;
    EXPECT_LT((v_fd - swing.at(t).v).norm(), 1e-4) << t;
  }
  // Less peak speed than the parameter's minimum-jerk timing of the same path.
  const SwingTrajectory parameter_timed(Eigen::Vector3d(0, 0, 0.06), n,
                                        Eigen::Vector3d(0.3, 0, 0.06), n, 0.05, T);
  double parameter_peak = 0.0;
  for (int i = 0; i <= 300; ++i) {
    parameter_peak = std::max(parameter_peak, parameter_timed.at(i * T / 300).v.norm());
  }
  EXPECT_GT(swing.length_m(), 0.3);
  EXPECT_LT(swing.length_m(), 0.3 + 4 * 0.05);
  double peak = 0.0, t_peak = 0.0, walked = 0.0;
  Eigen::Vector3d last = swing.at(0.0).p;
  for (int i = 1; i <= 3000; ++i) {
    const double t = i * T / 3000;
    const PointReference r = swing.at(t);
    if (r.v.norm() > peak) {
      peak = r.v.norm();
      t_peak = t;
    }
    walked += (r.p - last).norm();
    last = r.p;
    if (i == 1500) EXPECT_NEAR(walked, 0.5 * swing.length_m(), 1e-3);
  }
  EXPECT_NEAR(walked, swing.length_m(), 1e-3);
  // (Within 4 %: the curve parameter is interpolated linearly in arc length between samples.)
  EXPECT_NEAR(peak, swing.length_m() / T / 0.8, 0.04 * peak);
  EXPECT_LT(peak, 0.6 * parameter_peak);
  EXPECT_GT(t_peak, 0.19 * T);
  EXPECT_LT(t_peak, 0.81 * T);
}

TEST(SwingTrajectory, EndsWithASlowApproachAlongTheSamePath) {
  // The last centimetre of a 0.3 m step, after the curve has brought the foot to rest there, at a
  // peak of 0.2 m/s: the same points as without the approach, and the velocity is the position's
  // derivative throughout, for both time laws.
  const Eigen::Vector3d n = Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d a(0, 0, 0.06), b(0.3, 0, 0.06);
  const double T = 0.3, h = 0.01, Ta = 1.875 * h / 0.2;
  for (SwingTiming timing : {SwingTiming::kMinJerkParameter, SwingTiming::kTrapezoidArcLength}) {
    const SwingTrajectory plain(a, n, b, n, 0.05, T, timing);
    const SwingTrajectory slow(a, n, b, n, 0.05, T, timing, h, Ta);
    EXPECT_DOUBLE_EQ(slow.touchdown_s(), T + Ta);
    EXPECT_DOUBLE_EQ(slow.duration_s(), T + Ta);
    EXPECT_TRUE(slow.at(T + Ta).p.isApprox(b, 1e-9));
    // At rest where the approach starts, 1 cm of arc (and, the path's end being along the normal,
    // about 1 cm of height) short of the touchdown.
    EXPECT_LT(slow.at(T).v.norm(), 1e-9);
    EXPECT_NEAR(slow.at(T).p.z() - b.z(), h, 1e-3);
    double peak = 0.0;
    for (int i = 0; i <= 400; ++i) {
      const double t = (T + Ta) * i / 400.0;
      const PointReference r = slow.at(t);
      // On the plain swing's path: some point of it is within 0.5 mm.
      double nearest = 1.0;
      for (int j = 0; j <= 2000; ++j) {
        nearest = std::min(nearest, (plain.at(T * j / 2000.0).p - r.p).norm());
      }
      EXPECT_LT(nearest, 5e-4) << t;
      if (t > 0.0 && t + 1e-6 < T + Ta) {
        const Eigen::Vector3d v_fd = (slow.at(t + 1e-7).p - r.p) / 1e-7;
        EXPECT_LT((v_fd - r.v).norm(), 2e-3 * std::max(1.0, r.v.norm())) << t;
      }
      if (t > T) peak = std::max(peak, r.v.norm());
    }
    EXPECT_NEAR(peak, 0.2, 0.01);
    // After the approach the search goes on down the normal as before.
    EXPECT_NEAR(slow.at(T + Ta + 0.2, 0.05, 0.03).p.z(), b.z() - 0.01, 1e-9);
  }
}

TEST(SwingTrajectory, KeepsSearchingDownTheNormalAfterAMissedTouchdownThenStops) {
  const Eigen::Vector3d n = -Eigen::Vector3d::UnitZ();  // a ceiling
  const SwingTrajectory swing(Eigen::Vector3d(0, 0, 1), n, Eigen::Vector3d(0.2, 0, 1), n, 0.05,
                              0.4);
  const PointReference late = swing.at(0.4 + 0.2, 0.05, 0.03);
  EXPECT_NEAR(late.p.z(), 1.0 + 0.01, 1e-9);  // moved 1 cm further into the ceiling
  EXPECT_GT(late.v.z(), 0.0);
  const PointReference done = swing.at(0.4 + 5.0, 0.05, 0.03);
  EXPECT_NEAR(done.p.z(), 1.03, 1e-9);
  EXPECT_DOUBLE_EQ(done.v.norm(), 0.0);
}

}  // namespace
}  // namespace ferroclimb

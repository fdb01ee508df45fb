#include "ferroclimb/core/leg_kinematics.h"

#include <gtest/gtest.h>

#include <Eigen/SVD>

#include <cmath>
#include <random>

#include "ferroclimb/core/robot_model.h"

namespace ferroclimb {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

class LegKinematicsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    model_ = RobotModel::load(FERROCLIMB_SOURCE_DIR "/config/magnecko.yaml");
  }

  Eigen::Vector3d randomJointsWithinLimits(std::mt19937& rng) const {
    const JointLimits& lim = model_.legGeometry().limits;
    Eigen::Vector3d q;
    for (int i = 0; i < 3; ++i) {
      std::uniform_real_distribution<double> u(lim.lower_rad[i], lim.upper_rad[i]);
      q[i] = u(rng);
    }
    return q;
  }

  RobotModel model_;
};

TEST_F(LegKinematicsTest, InverseOfForwardReachesTheTargetOnEveryLeg) {
  std::mt19937 rng(7);
  int checked = 0;
  for (Leg l : kAllLegs) {
    const LegKinematics& leg = model_.leg(l);
    for (int i = 0; i < 2500; ++i) {
      const Eigen::Vector3d q = randomJointsWithinLimits(rng);
      const Eigen::Vector3d target = leg.ankle_base(q);
      if (std::hypot(target.x() - leg.p_base_hip().x(), target.y() - leg.p_base_hip().y()) < 1e-6)
        continue;
      const IkResult ik = leg.inverse(target);
      // q itself is within limits, so IK must find a solution within limits that reaches the
      // target.
      ASSERT_EQ(ik.status, IkStatus::kOk) << "q = " << q.transpose();
      EXPECT_LT((leg.ankle_base(ik.q) - target).norm(), 1e-9);
      EXPECT_TRUE(leg.withinLimits(ik.q));
      // Every reported branch reaches the target, and the original joints are one of them.
      bool found_original = false;
      for (const auto& s : ik.solutions) {
        EXPECT_LT((leg.ankle_base(s.q) - target).norm(), 1e-9);
        EXPECT_EQ(s.within_limits, leg.withinLimits(s.q));
        if ((s.q - q).norm() < 1e-6) found_original = true;
      }
      EXPECT_TRUE(found_original) << "q = " << q.transpose();
      ++checked;
    }
  }
  EXPECT_GT(checked, 9900);
}

TEST_F(LegKinematicsTest, TellsTheBranchOfJointAnglesAndSolvesOnIt) {
  // A random posture lies on exactly one of the closed-form branches of its own ankle, and the IK
  // restricted to that branch gives it back; a nearby target on that branch is solved close by
  // (what a swing that keeps its branch does).
  std::mt19937 rng(11);
  int checked = 0, knee_down = 0, over = 0;
  for (Leg l : kAllLegs) {
    const LegKinematics& leg = model_.leg(l);
    for (int i = 0; i < 1000; ++i) {
      const Eigen::Vector3d q = randomJointsWithinLimits(rng);
      const Eigen::Vector3d p = leg.ankle_base(q);
      const IkResult ik = leg.inverse(p);
      if (ik.status == IkStatus::kSingular || std::abs(q[2]) < 1e-3) continue;
      int on_branch = 0;
      for (const IkSolution& s : ik.solutions) on_branch += leg.sameBranch(q, s) ? 1 : 0;
      EXPECT_EQ(on_branch, 1) << q.transpose();
      const IkResult own = leg.inverseOnBranch(p, q);
      ASSERT_EQ(own.status, IkStatus::kOk) << q.transpose();
      EXPECT_LT((own.q - q).norm(), 1e-6) << q.transpose();
      // (Away from the singularities, where a small ankle motion is a small joint motion.)
      const double sigma = Eigen::JacobiSVD<Eigen::Matrix3d>(leg.jacobian(q)).singularValues()[2];
      const IkResult near = leg.inverseOnBranch(p + Eigen::Vector3d(0.002, -0.001, 0.001), q);
      if (near.status == IkStatus::kOk && sigma > 0.03)
        EXPECT_LT((near.q - q).norm(), 0.2) << q.transpose();
      knee_down += leg.kneeUp(q) ? 0 : 1;
      over += leg.reachesOver(q) ? 1 : 0;
      ++checked;
    }
  }
  EXPECT_GT(checked, 3000);
  EXPECT_GT(knee_down, 100);  // both knee branches and ...
  EXPECT_GT(over, 10);        // ... reaching over occur among the random postures
}

TEST_F(LegKinematicsTest, ReachesOnItsBranchWithTheKneeBentAtLeastTheMinimum) {
  // Within the reach at the minimum bend: the branch's own IK. Beyond it (up to a stretched leg
  // and further): the knee at the minimum bend on the branch's side, the leg pointed at the target
  // (the hip pitch joint, the ankle and the target on one line).
  std::mt19937 rng(5);
  const double min_bend = 0.1;
  int within = 0, beyond = 0;
  for (Leg l : kAllLegs) {
    const LegKinematics& leg = model_.leg(l);
    for (int i = 0; i < 500; ++i) {
      const Eigen::Vector3d q = randomJointsWithinLimits(rng);
      const Eigen::Vector3d p = leg.ankle_base(q);
      if (leg.inverse(p).status == IkStatus::kSingular) continue;
      const Eigen::Vector3d hip = leg.hipPitch_base(q);
      // The same target, and one pushed out 0-5 cm along the leg.
      const double push = std::uniform_real_distribution<double>(0.0, 0.05)(rng);
      const Eigen::Vector3d far = p + push * (p - hip).normalized();
      for (int k = 0; k < 2; ++k) {
        const Eigen::Vector3d& target = k == 0 ? p : far;
        const Eigen::Vector3d r = leg.reachOnBranch(target, q, min_bend);
        EXPECT_EQ(leg.kneeUp(r), leg.kneeUp(q)) << q.transpose();
        EXPECT_EQ(leg.reachesOver(r), leg.reachesOver(q)) << q.transpose();
        EXPECT_GE(std::abs(r[2]), min_bend - 1e-9);
        const Eigen::Vector3d a = leg.ankle_base(r);
        if (std::abs(q[2]) >= min_bend && k == 0) {
          EXPECT_LT((a - p).norm(), 1e-9) << q.transpose();
          ++within;
        } else if (std::abs(r[2]) < min_bend + 1e-9) {
          // Held at the bend: short of the target along the line from the hip pitch joint.
          const Eigen::Vector3d h = leg.hipPitch_base(r);
          EXPECT_LT((a - h).normalized().cross((target - h).normalized()).norm(), 1e-6);
          EXPECT_LE((a - h).norm(), (target - h).norm() + 1e-9);
          ++beyond;
        }
      }
    }
  }
  EXPECT_GT(within, 1000);
  EXPECT_GT(beyond, 100);
}

TEST_F(LegKinematicsTest, ChoosesTheInsectPostureAtTheNominalStance) {
  const auto feet = model_.nominalFeet_base();
  for (Leg l : kAllLegs) {
    const IkResult ik = model_.leg(l).inverseFoot(feet[index(l)], Eigen::Vector3d::UnitZ());
    ASSERT_EQ(ik.status, IkStatus::kOk);
    EXPECT_GT(ik.q[2], 0.0) << "knee must fold down (insect posture)";
    EXPECT_LT(ik.q[1], 0.0) << "femur must rise";
    const Eigen::Vector3d knee = model_.leg(l).knee_base(ik.q);
    EXPECT_GT(knee.z(), 0.0) << "knee above the hip plane";
    EXPECT_NEAR(ik.q[0], 0.0, 1e-9) << "nominal foot lies on the hip's zero-yaw diagonal";
    EXPECT_LT((model_.leg(l).foot_base(ik.q, Eigen::Vector3d::UnitZ()) - feet[index(l)]).norm(),
              1e-12);
    // Four solutions: knee up/down, with and without reaching over.
    EXPECT_EQ(ik.solutions.size(), 4u);
  }
}

TEST_F(LegKinematicsTest, JacobianMatchesFiniteDifferences) {
  std::mt19937 rng(11);
  const double h = 1e-6;
  for (Leg l : kAllLegs) {
    const LegKinematics& leg = model_.leg(l);
    for (int i = 0; i < 500; ++i) {
      const Eigen::Vector3d q = randomJointsWithinLimits(rng);
      const Eigen::Matrix3d J = leg.jacobian(q);
      for (int j = 0; j < 3; ++j) {
        Eigen::Vector3d dq = Eigen::Vector3d::Zero();
        dq[j] = h;
        const Eigen::Vector3d fd = (leg.ankle_base(q + dq) - leg.ankle_base(q - dq)) / (2.0 * h);
        EXPECT_LT((J.col(j) - fd).norm(), 1e-7) << "column " << j << " at q = " << q.transpose();
      }
    }
  }
}

TEST_F(LegKinematicsTest, JointTorquesAreTheVirtualWorkOfTheFootForce) {
  // τ_i = ∂(f·p(q))/∂q_i, computed from forward kinematics alone.
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0.0, 50.0);
  const LegKinematics& leg = model_.leg(Leg::kRH);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d q = randomJointsWithinLimits(rng);
    const Eigen::Vector3d f(n(rng), n(rng), n(rng));
    const Eigen::Vector3d tau = leg.jointTorques(q, f);
    for (int j = 0; j < 3; ++j) {
      Eigen::Vector3d dq = Eigen::Vector3d::Zero();
      dq[j] = 1e-6;
      const double fd = f.dot(leg.ankle_base(q + dq) - leg.ankle_base(q - dq)) / 2e-6;
      EXPECT_NEAR(tau[j], fd, 1e-5);
    }
  }
}

TEST_F(LegKinematicsTest, ReportsTargetsBeyondReachAsUnreachable) {
  const LegKinematics& leg = model_.leg(Leg::kLF);
  const Eigen::Vector3d far = leg.p_base_hip() + Eigen::Vector3d(0.4, 0.4, -0.1);
  const IkResult ik = leg.inverse(far);
  EXPECT_EQ(ik.status, IkStatus::kUnreachable);
  EXPECT_TRUE(ik.solutions.empty());
}

TEST_F(LegKinematicsTest, ReportsTargetsBehindTheHipAsOutOfLimitsWithoutClamping) {
  const LegKinematics& leg = model_.leg(Leg::kLF);
  // 0.2 m straight behind the hip (opposite its zero-yaw direction): only reach-over or ±180° yaw
  // gets there, and those need hip pitch beyond ±100° or yaw beyond ±80°.
  const double yaw = leg.zeroYaw_rad() + 3.14159265358979323846;
  const Eigen::Vector3d target =
      leg.p_base_hip() + Eigen::Vector3d(0.2 * std::cos(yaw), 0.2 * std::sin(yaw), -0.06);
  const IkResult ik = leg.inverse(target);
  EXPECT_EQ(ik.status, IkStatus::kOutOfLimits);
  ASSERT_FALSE(ik.solutions.empty());
  for (const auto& s : ik.solutions) {
    EXPECT_FALSE(s.within_limits);
    EXPECT_LT((leg.ankle_base(s.q) - target).norm(), 1e-9) << "reported, not clamped";
  }
}

TEST_F(LegKinematicsTest, ReportsATargetOnTheYawAxisAsSingular) {
  const LegKinematics& leg = model_.leg(Leg::kRF);
  EXPECT_EQ(leg.inverse(leg.p_base_hip() + Eigen::Vector3d(0, 0, -0.2)).status,
            IkStatus::kSingular);
}

TEST_F(LegKinematicsTest, JointLimitsAreTheConfiguredOnes) {
  const LegKinematics& leg = model_.leg(Leg::kLH);
  EXPECT_TRUE(leg.withinLimits(Eigen::Vector3d(79 * kDeg, 99 * kDeg, 149 * kDeg)));
  EXPECT_FALSE(leg.withinLimits(Eigen::Vector3d(81 * kDeg, 0, 0)));
  EXPECT_FALSE(leg.withinLimits(Eigen::Vector3d(0, -101 * kDeg, 0)));
  EXPECT_FALSE(leg.withinLimits(Eigen::Vector3d(0, 0, 151 * kDeg)));
  EXPECT_NEAR(leg.geometry().limits.max_speed_rad_s[0], 100.0 * 2.0 * 3.14159265358979323846 / 60.0,
              1e-12);
  EXPECT_TRUE(leg.torquesWithinLimits(Eigen::Vector3d(39.9, -39.9, 0)));
  EXPECT_FALSE(leg.torquesWithinLimits(Eigen::Vector3d(0, 40.1, 0)));
}

TEST_F(LegKinematicsTest, AnkleTiltIsTheAngleBetweenTibiaAndFootAxis) {
  const LegKinematics& leg = model_.leg(Leg::kLF);
  const Eigen::Vector3d q_nominal = model_.nominalJoints()[0];
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  // At the nominal stance the tibia leans out a little from vertical: small tilt, within ±45°.
  const double tilt = leg.ankleTilt_rad(q_nominal, up);
  EXPECT_GT(tilt, 1 * kDeg);
  EXPECT_LT(tilt, 25 * kDeg);
  EXPECT_TRUE(leg.ankleTiltOk(q_nominal, up));
  // A surface whose normal is tilted from the tibia's axis by 40° passes, by 50° fails.
  const Eigen::Vector3d tibia = leg.tibiaDirection_base(q_nominal);
  const Eigen::Vector3d side = tibia.cross(Eigen::Vector3d::UnitX()).normalized();
  for (double deg : {40.0, 50.0}) {
    const Eigen::Vector3d foot_axis = std::cos(deg * kDeg) * tibia + std::sin(deg * kDeg) * side;
    const Eigen::Vector3d n = -foot_axis;
    EXPECT_NEAR(leg.ankleTilt_rad(q_nominal, n), deg * kDeg, 1e-9);
    EXPECT_EQ(leg.ankleTiltOk(q_nominal, n), deg < 45.0);
  }
}

}  // namespace
}  // namespace ferroclimb

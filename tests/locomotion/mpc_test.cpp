// The MPC on standing and stepping problems on the ground, a wall and a ceiling: constraint
// satisfaction, quaternion handling, fallbacks and the payload.

#include "ferroclimb/locomotion/mpc.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "ferroclimb/core/errors.h"
#include "ferroclimb/locomotion/mpc_reference.h"

namespace ferroclimb {
namespace {

RobotModel loadRobot() { return RobotModel::load(FERROCLIMB_SOURCE_DIR "/config/magnecko.yaml"); }

// Unit tests never depend on the machine's speed: the time guard is far away (its own test sets
// it to nothing).
MpcConfig testConfig() {
  MpcConfig c;
  c.time_limit_s = 10.0;
  return c;
}

enum class Surface { kGround, kWall, kCeiling };

MpcStance stanceOn(const RobotModel& robot, Surface s, double adhesion_N = 140.0) {
  switch (s) {
    case Surface::kGround:
      return nominalStance(robot, Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ(),
                           Eigen::Vector3d::UnitX(), adhesion_N);
    case Surface::kWall:  // wall x = 1 facing -x, walking up
      return nominalStance(robot, Eigen::Vector3d(1, 0, 1), -Eigen::Vector3d::UnitX(),
                           Eigen::Vector3d::UnitZ(), adhesion_N);
    case Surface::kCeiling:
      return nominalStance(robot, Eigen::Vector3d(0, 0, 2), -Eigen::Vector3d::UnitZ(),
                           Eigen::Vector3d::UnitX(), adhesion_N);
  }
  return {};
}

struct TickRun {
  MpcSolution last;
  MpcState state;
  int fresh = 0;
};

// Rolls the MPC's own model forward `ticks` times from the reference's first state.
TickRun runTicks(Mpc& mpc, const RobotModel& robot, const MpcStance& stance, int ticks,
                 const MpcStep* step = nullptr, const MpcState* start = nullptr) {
  const double tick = mpc.config().tick_period_s;
  std::vector<MpcKnot> ref = stanceReference(robot, stance, mpc.knotTimes_s(), 0.0, step);
  TickRun run;
  run.state = start ? *start : referenceState(ref[0]);
  for (int i = 0; i < ticks; ++i) {
    fillStanceReference(robot, stance, mpc.knotTimes_s(), i * tick, step, &ref);
    const MpcSolution& sol = mpc.solve(run.state, ref, tick);
    run.fresh += isFresh(sol.status) ? 1 : 0;
    run.last = sol;
    run.state = mpc.simulate(run.state, sol.f_world_foot, sol.dq_joints, ref[0], tick);
  }
  return run;
}

class MpcStanding : public ::testing::TestWithParam<Surface> {};

TEST_P(MpcStanding, ForcesCarryTheWeightInsideConesAndLimits) {
  const RobotModel robot = loadRobot();
  Mpc mpc(robot, testConfig());
  const MpcStance stance = stanceOn(robot, GetParam());
  const TickRun run = runTicks(mpc, robot, stance, 30);
  EXPECT_EQ(run.fresh, 30);
  const MpcSolution& sol = run.last;
  Eigen::Vector3d f_sum = Eigen::Vector3d::Zero();
  for (const auto& f : sol.f_world_foot) f_sum += f;
  const Eigen::Vector3d weight = mpc.modelMass_kg() * Eigen::Vector3d(0, 0, 9.81);
  EXPECT_LT((f_sum - weight).norm(), 0.03 * weight.norm()) << f_sum.transpose();
  const double mu = robot.magnet().friction_coefficient();
  for (int i = 0; i < kNumLegs; ++i) {
    const Eigen::Vector3d& f = sol.f_world_foot[i];
    const double f_n = f.dot(stance.n_world);
    const double f_t = (f - f_n * stance.n_world).norm();
    EXPECT_LE(f_t, mu * (f_n + stance.adhesion_N) + 0.5) << "leg " << i;
    EXPECT_GE(f_n, -stance.adhesion_N - 0.5) << "leg " << i;
  }
  for (double tau : sol.tau_joints) EXPECT_LE(std::abs(tau), 40.0);
  EXPECT_LT(sol.violation.friction_cone_N, 0.5);
  EXPECT_LT(sol.violation.pull_N, 0.5);
  EXPECT_LT(sol.violation.joint_torque_Nm, 0.5);
  EXPECT_LT(sol.violation.stance_foot_error_m, 0.002);
  EXPECT_LT(sol.violation.dynamics_defect, 0.01);
  // The body stays where it is told.
  EXPECT_LT((run.state.p_world_base - stance.p_world_base).norm(), 0.01);
  EXPECT_LT(run.state.q_world_base.angularDistance(stance.q_world_base), 0.02);
}

INSTANTIATE_TEST_SUITE_P(Surfaces, MpcStanding,
                         ::testing::Values(Surface::kGround, Surface::kWall, Surface::kCeiling));

TEST(Mpc, CeilingStanceHangsFromTheMagnetsWithinAdhesion) {
  const RobotModel robot = loadRobot();
  Mpc mpc(robot, testConfig());
  const MpcStance stance = stanceOn(robot, Surface::kCeiling, 60.0);
  const TickRun run = runTicks(mpc, robot, stance, 20);
  for (int i = 0; i < kNumLegs; ++i) {
    const double f_n = run.last.f_world_foot[i].dot(stance.n_world);
    EXPECT_LT(f_n, 0.0) << "a ceiling foot pulls on the steel";
    EXPECT_GE(f_n, -60.0 - 0.5);
  }
}

// A wall stance whose magnets may pull only 40 N but hold 280 N in shear: the weight hangs on the
// friction the holding force gives, with no foot pulling more than allowed. Without the holding
// force the cone (μ (f_n + 40 N)) cannot carry the weight and the moment at once.
TEST(Mpc, FrictionConeTakesTheHoldingForceWhileThePullStaysAllowed) {
  const RobotModel robot = loadRobot();
  const MpcStance stance = stanceOn(robot, Surface::kWall, 40.0);
  auto worstCone = [&](double holding_N, MpcSolution* last) {
    Mpc mpc(robot, testConfig());
    const double tick = mpc.config().tick_period_s;
    std::vector<MpcKnot> ref = stanceReference(robot, stance, mpc.knotTimes_s(), 0.0);
    MpcState x = referenceState(ref[0]);
    double worst = 0.0;
    for (int i = 0; i < 30; ++i) {
      fillStanceReference(robot, stance, mpc.knotTimes_s(), i * tick, nullptr, &ref);
      for (MpcKnot& k : ref) {
        for (MpcLegReference& leg : k.legs) leg.holding_N = holding_N;
      }
      *last = mpc.solve(x, ref, tick);
      if (i >= 10) worst = std::max(worst, last->violation.friction_cone_N);
      x = mpc.simulate(x, last->f_world_foot, last->dq_joints, ref[0], tick);
    }
    return worst;
  };
  MpcSolution held, plain;
  EXPECT_LT(worstCone(280.0, &held), 0.5);
  for (int i = 0; i < kNumLegs; ++i) {
    EXPECT_GE(held.f_world_foot[i].dot(stance.n_world), -40.0 - 0.5) << "leg " << i;
  }
  EXPECT_GT(worstCone(0.0, &plain), 5.0);
}

class MpcStepping : public ::testing::TestWithParam<Surface> {};

TEST_P(MpcStepping, SwingFootCarriesNoForceAndFollowsItsTrajectory) {
  const RobotModel robot = loadRobot();
  Mpc mpc(robot, testConfig());
  const MpcStance stance = stanceOn(robot, GetParam());
  MpcStep step;
  step.leg = Leg::kRF;
  step.step_world = 0.05 * (stance.q_world_base * Eigen::Vector3d::UnitX());
  step.lift_off_s = 0.1;
  step.touch_down_s = 0.7;
  const double tick = mpc.config().tick_period_s;
  std::vector<MpcKnot> ref = stanceReference(robot, stance, mpc.knotTimes_s(), 0.0, &step);
  MpcState x = referenceState(ref[0]);
  double worst_swing_force = 0.0, worst_stance_error = 0.0, worst_swing_error = 0.0;
  const int swing = index(step.leg);
  for (int i = 0; i * tick < 0.9; ++i) {
    const double now = i * tick;
    fillStanceReference(robot, stance, mpc.knotTimes_s(), now, &step, &ref);
    const MpcSolution& sol = mpc.solve(x, ref, tick);
    ASSERT_TRUE(isFresh(sol.status)) << toString(sol.status) << " at " << now;
    const bool swinging = !ref[0].legs[swing].stance;
    if (swinging) {
      worst_swing_force = std::max(worst_swing_force, sol.f_world_foot[swing].norm());
    }
    x = mpc.simulate(x, sol.f_world_foot, sol.dq_joints, ref[0], tick);
    // Feet of the model's state against the reference.
    const Eigen::Matrix3d R = x.q_world_base.toRotationMatrix();
    fillStanceReference(robot, stance, mpc.knotTimes_s(), now + tick, &step, &ref);
    for (int l = 0; l < kNumLegs; ++l) {
      const Eigen::Vector3d q(x.q_joints[3 * l], x.q_joints[3 * l + 1], x.q_joints[3 * l + 2]);
      const Eigen::Vector3d foot = x.p_world_base +
                                   R * robot.leg(static_cast<Leg>(l)).ankle_base(q) -
                                   robot.legGeometry().foot_length_m * ref[0].legs[l].n_world;
      const double e = (foot - ref[0].legs[l].p_world_foot).norm();
      if (l == swing) {
        worst_swing_error = std::max(worst_swing_error, e);
      } else {
        worst_stance_error = std::max(worst_stance_error, e);
      }
    }
  }
  EXPECT_LT(worst_swing_force, 1.0);
  EXPECT_LT(worst_stance_error, 0.003);
  EXPECT_LT(worst_swing_error, 0.015);
  // After touchdown the foot stands on its new foothold.
  const Eigen::Matrix3d R = x.q_world_base.toRotationMatrix();
  const Eigen::Vector3d q(x.q_joints[3 * swing], x.q_joints[3 * swing + 1],
                          x.q_joints[3 * swing + 2]);
  const Eigen::Vector3d foot = x.p_world_base + R * robot.leg(step.leg).ankle_base(q) -
                               robot.legGeometry().foot_length_m * stance.n_world;
  EXPECT_LT((foot - (stance.p_world_foot[swing] + step.step_world)).norm(), 0.005);
}

INSTANTIATE_TEST_SUITE_P(Surfaces, MpcStepping,
                         ::testing::Values(Surface::kGround, Surface::kWall, Surface::kCeiling));

TEST(Mpc, TouchdownKnotsPushAtLeastTheMinimumForce) {
  const RobotModel robot = loadRobot();
  Mpc mpc(robot, testConfig());
  const MpcStance stance = stanceOn(robot, Surface::kCeiling);
  MpcStep step;
  step.leg = Leg::kLH;
  step.step_world = Eigen::Vector3d(0.04, 0, 0);
  step.lift_off_s = -0.6;  // the foot touched down just now
  step.touch_down_s = 0.0;
  step.touchdown_window_s = 0.3;
  const TickRun run = runTicks(mpc, robot, stance, 5, &step);
  // On the ceiling every other foot pulls; the fresh one must push with 20 N.
  const double f_n = run.last.f_world_foot[index(Leg::kLH)].dot(stance.n_world);
  EXPECT_GE(f_n, 20.0 - 1.0);
  EXPECT_LT(run.last.violation.touchdown_force_N, 1.0);
}

TEST(Mpc, OrientationNearEulerSingularitiesIsTracked) {
  const RobotModel robot = loadRobot();
  // On a wall walking up, the base pitch is -90°: ZYX Euler angles are singular there. Start
  // 6° off about an axis mixing yaw and roll and check the error shrinks.
  for (Surface s : {Surface::kWall, Surface::kCeiling}) {
    Mpc mpc(robot, testConfig());
    const MpcStance stance = stanceOn(robot, s);
    const std::vector<MpcKnot> ref = stanceReference(robot, stance, mpc.knotTimes_s(), 0.0);
    MpcState start = referenceState(ref[0]);
    const Eigen::Vector3d axis = Eigen::Vector3d(0.3, 1.0, 0.6).normalized();
    start.q_world_base =
        Eigen::Quaterniond(Eigen::AngleAxisd(6.0 * M_PI / 180.0, axis)) * stance.q_world_base;
    // Feet stay where they are: the joints absorb the body's tilt.
    const TickRun run = runTicks(mpc, robot, stance, 40, nullptr, &start);
    EXPECT_EQ(run.fresh, 40);
    const double before = start.q_world_base.angularDistance(stance.q_world_base);
    const double after = run.state.q_world_base.angularDistance(stance.q_world_base);
    EXPECT_LT(after, 0.5 * before) << "surface " << static_cast<int>(s);
  }
}

TEST(Mpc, NonFiniteStateFallsBackToThePreviousSolution) {
  const RobotModel robot = loadRobot();
  Mpc mpc(robot, testConfig());
  const MpcStance stance = stanceOn(robot, Surface::kGround);
  const TickRun run = runTicks(mpc, robot, stance, 3);
  const std::vector<MpcKnot> ref = stanceReference(robot, stance, mpc.knotTimes_s(), 0.03);
  MpcState bad = run.state;
  bad.p_world_base.x() = std::nan("");
  const MpcSolution& sol = mpc.solve(bad, ref);
  EXPECT_EQ(sol.status, MpcStatus::kFailedUsedPrevious);
  Eigen::Vector3d f_sum = Eigen::Vector3d::Zero();
  for (const auto& f : sol.f_world_foot) {
    EXPECT_TRUE(f.allFinite());
    f_sum += f;
  }
  EXPECT_NEAR(f_sum.z(), mpc.modelMass_kg() * 9.81, 5.0);
  for (double v : sol.dq_joints) EXPECT_TRUE(std::isfinite(v));
  for (double v : sol.q_joints_next) EXPECT_TRUE(std::isfinite(v));
  // The next good tick solves again.
  EXPECT_TRUE(isFresh(mpc.solve(run.state, ref).status));
}

TEST(Mpc, FailureWithoutPreviousHoldsTheReference) {
  const RobotModel robot = loadRobot();
  Mpc mpc(robot, testConfig());
  const MpcStance stance = stanceOn(robot, Surface::kWall);
  std::vector<MpcKnot> ref = stanceReference(robot, stance, mpc.knotTimes_s(), 0.0);
  ref[10].legs[2].p_world_foot.y() = std::numeric_limits<double>::infinity();
  const MpcSolution& sol = mpc.solve(referenceState(ref[0]), ref);
  EXPECT_EQ(sol.status, MpcStatus::kFailedNoPrevious);
  for (const auto& f : sol.f_world_foot) EXPECT_TRUE(f.allFinite());
  for (double v : sol.q_joints_next) EXPECT_TRUE(std::isfinite(v));
}

TEST(Mpc, UnreachableFootholdIsAFailedSolve) {
  const RobotModel robot = loadRobot();
  Mpc mpc(robot, testConfig());
  const MpcStance stance = stanceOn(robot, Surface::kGround);
  const TickRun run = runTicks(mpc, robot, stance, 3);
  // A stance foot 1.5 m away from where it stands: no trajectory holds it.
  MpcStance far = stance;
  far.p_world_foot[0] += Eigen::Vector3d(1.5, 0, 0);
  const std::vector<MpcKnot> ref = stanceReference(robot, far, mpc.knotTimes_s(), 0.03);
  const MpcSolution& sol = mpc.solve(run.state, ref);
  EXPECT_EQ(sol.status, MpcStatus::kFailedUsedPrevious);
  for (const auto& f : sol.f_world_foot) EXPECT_TRUE(f.allFinite());
  // Once the reference is reachable again the controller recovers within a few ticks.
  const std::vector<MpcKnot> good = stanceReference(robot, stance, mpc.knotTimes_s(), 0.04);
  int fresh = 0;
  for (int i = 0; i < 5; ++i) fresh += isFresh(mpc.solve(run.state, good).status) ? 1 : 0;
  EXPECT_GE(fresh, 3);
  EXPECT_TRUE(isFresh(mpc.solve(run.state, good).status));
}

// A warm start carried away from the problem (here: the whole stance moved 8 cm, as a re-planned
// or re-anchored stance does) costs more than the reference itself; the solve then iterates from
// the reference. While the robot follows its solutions, the warm start stays the better one.
TEST(Mpc, APoorWarmStartRestartsFromTheReference) {
  const RobotModel robot = loadRobot();
  const MpcStance stance = stanceOn(robot, Surface::kWall);
  MpcStance moved = stance;
  for (Eigen::Vector3d& p : moved.p_world_foot) p += Eigen::Vector3d(0, 0.08, 0);
  moved.p_world_base += Eigen::Vector3d(0, 0.08, 0);
  double initial_cost[2] = {0.0, 0.0}, cost[2] = {0.0, 0.0};
  for (const bool restart : {true, false}) {
    MpcConfig config = testConfig();
    config.restart_from_reference = restart;
    Mpc mpc(robot, config);
    const TickRun run = runTicks(mpc, robot, stance, 5);
    EXPECT_FALSE(run.last.restarted);
    const std::vector<MpcKnot> ref = stanceReference(robot, moved, mpc.knotTimes_s(), 0.05);
    const MpcSolution& sol = mpc.solve(referenceState(ref[0]), ref);
    EXPECT_EQ(sol.restarted, restart);
    ASSERT_TRUE(isFresh(sol.status));
    initial_cost[restart ? 0 : 1] = sol.initial_cost;
    cost[restart ? 0 : 1] = sol.cost;
  }
  EXPECT_LT(initial_cost[0], 0.5 * initial_cost[1]);
  // No worse after its two steps, but for the share of the weight between the feet: the damped
  // steps (MpcConfig::levenberg_damping) move it from the reference's even spread only over the
  // ticks to come, so the restart ends 0.5 % above the warm start here (1e-6 with the 1e-6
  // damping before 2026-12-24).
  EXPECT_LE(cost[0], cost[1] * 1.01);
}

TEST(Mpc, PayloadAddsItsWeightToTheContactForces) {
  const RobotModel robot = loadRobot();
  for (Surface s : {Surface::kGround, Surface::kWall, Surface::kCeiling}) {
    const MpcStance stance = stanceOn(robot, s, 200.0);
    MpcConfig plain = testConfig();
    MpcConfig loaded = testConfig();
    loaded.payload_kg = 7.5;
    loaded.payload_position_base = Eigen::Vector3d(0.05, 0.0, 0.08);
    Mpc a(robot, plain), b(robot, loaded);
    EXPECT_NEAR(b.modelMass_kg() - a.modelMass_kg(), 7.5, 1e-12);
    const TickRun ra = runTicks(a, robot, stance, 20);
    const TickRun rb = runTicks(b, robot, stance, 20);
    Eigen::Vector3d fa = Eigen::Vector3d::Zero(), fb = Eigen::Vector3d::Zero();
    for (int i = 0; i < kNumLegs; ++i) {
      fa += ra.last.f_world_foot[i];
      fb += rb.last.f_world_foot[i];
    }
    EXPECT_NEAR((fb - fa).z(), 7.5 * 9.81, 0.05 * 7.5 * 9.81) << "surface " << static_cast<int>(s);
    EXPECT_NEAR((fb - fa).x(), 0.0, 2.0);
    EXPECT_NEAR((fb - fa).y(), 0.0, 2.0);
    // The loaded body still holds its pose.
    EXPECT_LT((rb.state.p_world_base - stance.p_world_base).norm(), 0.01);
  }
}

TEST(Mpc, KnotGridIsCoarserFarOut) {
  const RobotModel robot = loadRobot();
  MpcConfig c = testConfig();
  c.near_horizon_s = 0.3;
  c.far_dt_s = 0.05;
  Mpc mpc(robot, c);
  const auto& t = mpc.knotTimes_s();
  ASSERT_GE(t.size(), 3u);
  EXPECT_DOUBLE_EQ(t.front(), 0.0);
  EXPECT_NEAR(t.back(), 1.0, 1e-12);
  EXPECT_NEAR(t[1] - t[0], 0.02, 1e-12);
  EXPECT_NEAR(t.back() - t[t.size() - 2], 0.05, 1e-9);
  EXPECT_EQ(t.size(), 1u + 15u + 14u);
}

TEST(Mpc, InvalidConfigurationAndReferenceAreInputErrors) {
  const RobotModel robot = loadRobot();
  MpcConfig c;
  c.dt_s = 0.0;
  EXPECT_THROW(Mpc(robot, c), InputError);
  c = MpcConfig{};
  c.payload_kg = -1.0;
  EXPECT_THROW(Mpc(robot, c), InputError);
  c = MpcConfig{};
  c.max_iterations = 0;
  EXPECT_THROW(Mpc(robot, c), InputError);
  Mpc mpc(robot, testConfig());
  std::vector<MpcKnot> ref(3);
  EXPECT_THROW(mpc.solve(MpcState{}, ref), InputError);
}

TEST(Mpc, LateSolveReportsTheTimeLimitAndUsesThePreviousSolution) {
  const RobotModel robot = loadRobot();
  MpcConfig c = testConfig();
  Mpc mpc(robot, c);
  const MpcStance stance = stanceOn(robot, Surface::kWall);
  const TickRun run = runTicks(mpc, robot, stance, 3);
  // The same problem with a time guard no solve can meet.
  c.time_limit_s = 1e-9;
  Mpc late(robot, c);
  const TickRun late_run = runTicks(late, robot, stance, 3);
  EXPECT_EQ(late_run.last.status, MpcStatus::kTimeLimit);
  EXPECT_EQ(late_run.fresh, 0);
  for (const auto& f : late_run.last.f_world_foot) EXPECT_TRUE(f.allFinite());
  // The late iterates still warm-start the next ticks: the outputs approach the timely ones.
  for (int i = 0; i < kNumLegs; ++i) {
    EXPECT_LT((late_run.last.f_world_foot[i] - run.last.f_world_foot[i]).norm(), 5.0);
  }
}

}  // namespace
}  // namespace ferroclimb

// The MPC's hand-written Jacobians against autodiff of the same residuals, and its backends
// against each other.

#include <gtest/gtest.h>

#include <random>

#include "ferroclimb/locomotion/mpc.h"
#include "ferroclimb/locomotion/mpc_reference.h"

namespace ferroclimb {
namespace {

RobotModel loadRobot() { return RobotModel::load(FERROCLIMB_SOURCE_DIR "/config/magnecko.yaml"); }

MpcStance wallStance(const RobotModel& robot, double adhesion_N) {
  return nominalStance(robot, Eigen::Vector3d(1, 0, 1), -Eigen::Vector3d::UnitX(),
                       Eigen::Vector3d(0.2, 0.3, 1.0), adhesion_N);
}

// Solves once from a state perturbed at random, so the iterate has rotations, velocities and
// joint offsets everywhere, then compares the Jacobians there.
MpcDerivativeCheck checkAfterPerturbedSolve(MpcConfig config, unsigned seed, double adhesion_N,
                                            const MpcStep* step) {
  const RobotModel robot = loadRobot();
  config.time_limit_s = 10.0;
  Mpc mpc(robot, config);
  const MpcStance stance = wallStance(robot, adhesion_N);
  const std::vector<MpcKnot> ref = stanceReference(robot, stance, mpc.knotTimes_s(), 0.0, step);
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  MpcState x = referenceState(ref[0]);
  x.p_world_base += 0.02 * Eigen::Vector3d(n(rng), n(rng), n(rng));
  x.q_world_base = Eigen::Quaterniond(Eigen::AngleAxisd(
                       0.2, Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized())) *
                   x.q_world_base;
  x.v_world_base = 0.2 * Eigen::Vector3d(n(rng), n(rng), n(rng));
  x.w_base = 0.5 * Eigen::Vector3d(n(rng), n(rng), n(rng));
  for (double& q : x.q_joints) q += 0.2 * n(rng);
  mpc.solve(x, ref);
  return mpc.checkDerivatives();
}

TEST(MpcDerivatives, AnalyticJacobiansMatchAutodiffOnPerturbedTrajectories) {
  for (unsigned seed = 1; seed <= 4; ++seed) {
    const MpcDerivativeCheck c = checkAfterPerturbedSolve(MpcConfig{}, seed, 140.0, nullptr);
    EXPECT_GT(c.blocks, 100);
    EXPECT_LT(c.max_rel_error, 1e-9) << "seed " << seed << ", abs " << c.max_abs_error;
  }
}

TEST(MpcDerivatives, AnalyticJacobiansMatchWithActiveBarriersAndASwing) {
  // No adhesion on a wall: cones and pull bounds are active; a swing leg and a touchdown window
  // switch rows on and off along the horizon.
  MpcStep step;
  step.leg = Leg::kLH;
  step.step_world = Eigen::Vector3d(0, 0, 0.05);
  step.lift_off_s = 0.1;
  step.touch_down_s = 0.5;
  MpcConfig config;
  config.barriers.torque_margin_Nm = 38.0;  // torque rows active too
  const MpcDerivativeCheck c = checkAfterPerturbedSolve(config, 7, 0.0, &step);
  EXPECT_LT(c.max_rel_error, 1e-9) << "abs " << c.max_abs_error;
}

TEST(MpcDerivatives, AutodiffBackendChecksAgainstTheAnalyticToo) {
  MpcConfig config;
  config.backend = MpcBackend::kStructuredAutoDiff;
  const MpcDerivativeCheck c = checkAfterPerturbedSolve(config, 3, 140.0, nullptr);
  EXPECT_LT(c.max_rel_error, 1e-9);
}

// Every backend minimises the same cost: converged, the tuned ones reach the same optimum; the
// naive one (Ceres' default tolerances stop it early on this stiff problem) reaches no lower.
TEST(MpcBackends, ConvergeToTheSameCost) {
  const RobotModel robot = loadRobot();
  const MpcStance stance = wallStance(robot, 140.0);
  MpcStep step;
  step.leg = Leg::kRF;
  step.step_world = Eigen::Vector3d(0, 0, 0.04);
  step.lift_off_s = 0.2;
  step.touch_down_s = 0.6;
  std::vector<double> costs;
  std::vector<Eigen::Vector3d> forces;
  for (MpcBackend b : {MpcBackend::kStructuredAnalytic, MpcBackend::kStructuredAutoDiff,
                       MpcBackend::kCeresTunedAnalytic, MpcBackend::kCeresNaiveAutoDiff}) {
    MpcConfig config;
    config.backend = b;
    config.max_iterations = 300;
    config.time_limit_s = 10.0;
    Mpc mpc(robot, config);
    const std::vector<MpcKnot> ref = stanceReference(robot, stance, mpc.knotTimes_s(), 0.0, &step);
    MpcState x = referenceState(ref[0]);
    x.p_world_base += Eigen::Vector3d(0.0, 0.01, 0.01);
    const MpcSolution& sol = mpc.solve(x, ref);
    ASSERT_EQ(sol.status, MpcStatus::kSolved) << toString(b) << " after " << sol.iterations;
    costs.push_back(sol.cost);
    forces.push_back(sol.f_world_foot[0]);
  }
  for (size_t i = 1; i < 3; ++i) {
    EXPECT_NEAR(costs[i], costs[0], 1e-4 * costs[0]) << "backend " << i;
    EXPECT_LT((forces[i] - forces[0]).norm(), 0.5) << "backend " << i;
  }
  EXPECT_GT(costs[3], costs[0] * (1.0 - 1e-4));
}

}  // namespace
}  // namespace ferroclimb

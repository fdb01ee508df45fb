#pragma once
// Mpc: the nonlinear model predictive controller of the climbing robot. Single rigid body (base
// pose with a unit quaternion, velocities, the 12 joint positions) driven by the four contact
// forces and the 12 joint velocities over a 1 s horizon; stance feet held on their footholds,
// swing feet on their trajectories; friction cones with magnetic adhesion, pull, touchdown force,
// joint position, speed and torque bounds as relaxed barriers. Solved by real-time iteration: the
// problem is built once, each tick warm-starts from the previous solution shifted in time and
// takes MpcConfig::max_iterations Gauss-Newton steps. docs/MPC.md has the formulation and figures.

#include <memory>
#include <vector>

#include "ferroclimb/core/robot_model.h"
#include "ferroclimb/locomotion/mpc_types.h"

namespace ferroclimb {

/// Largest differences between the hand-written Jacobians and autodiff of the same residuals,
/// over every residual block of the current iterate (tangent space of the state manifold).
struct MpcDerivativeCheck {
  double max_abs_error = 0.0;
  double max_rel_error = 0.0;  ///< |J_analytic − J_autodiff|_max / max(1, |J_autodiff|_max)
  int blocks = 0;
};

class Mpc {
 public:
  /// Throws InputError naming the field if `config` is invalid (non-positive times, a horizon
  /// shorter than one knot, negative weights or payload).
  Mpc(const RobotModel& robot, const MpcConfig& config);
  ~Mpc();
  Mpc(const Mpc&) = delete;
  Mpc& operator=(const Mpc&) = delete;

  const MpcConfig& config() const;
  /// Offsets from now (s) of the knots, knotTimes_s()[0] = 0: solve() wants one reference knot
  /// at each.
  const std::vector<double>& knotTimes_s() const;

  /// One tick: warm-start from the previous solution shifted by `elapsed_s` (the time since the
  /// last solve; < 0 means MpcConfig::tick_period_s), fix the first state to `x0`, iterate.
  /// `reference` must have knotTimes_s().size() entries (InputError otherwise). A non-finite
  /// state or reference, a failed or late solve is reported in the status, never thrown; the
  /// outputs are then the previous solution shifted (or a hold of the reference) and stay finite.
  /// Does not allocate after the first call.
  const MpcSolution& solve(const MpcState& x0, const std::vector<MpcKnot>& reference,
                           double elapsed_s = -1.0);
  /// Forgets the previous solution: the next solve starts cold from the reference.
  void reset();

  /// The model's next state after `dt_s` from `x` with the contact forces `f_world_foot` and
  /// joint velocities `dq_joints` held, using the composite body of `reference` (the MPC's own
  /// dynamics; for rolling a plan forward in benchmarks and tests).
  MpcState simulate(const MpcState& x, const std::array<Eigen::Vector3d, kNumLegs>& f_world_foot,
                    const std::array<double, kNumJoints>& dq_joints, const MpcKnot& reference,
                    double dt_s) const;

  /// Total mass the MPC models (robot plus payload), kg.
  double modelMass_kg() const;

  /// Compares the hand-written Jacobians with autodiff at the last solve's trajectory.
  MpcDerivativeCheck checkDerivatives() const;

 private:
  class Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ferroclimb

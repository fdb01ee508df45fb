#pragma once
// MpcTracker (private to locomotion): the crawl controller's MPC path. Each MPC period it turns the
// gait schedule into the MPC's reference knots (body, feet, contact states, the adhesion each
// magnet will have, touchdown windows, joint references), solves from the estimated state, and
// turns the solution into joint set-points every tick: stance legs hold their ankles where they
// stand under the body pose the solution predicts for the tick, with feed-forward torques
// Jᵀ(−Rᵀf) for the planned contact forces; swing legs follow their foot trajectories (from where
// the foot lifted) in the world from where the body is.
//
// Latency. A solve started at a tick delivers its result MpcLatency later (at once in real time,
// after its compute time or a fixed time in simulated time); the previous solution drives the
// set-points meanwhile, and the next solve starts only once the result is in. A result later than
// the time guard is dropped and counted as a failed solve. With a simulated latency each solve is
// posed for the tick its result is expected at: knots from then, and the measured state carried
// forward by what the running solution predicts for the time in between.

#include <Eigen/Geometry>
#include <array>
#include <functional>
#include <memory>
#include <vector>

#include "ferroclimb/core/robot_model.h"
#include "ferroclimb/drivers/hardware_interface.h"
#include "ferroclimb/locomotion/crawl_controller.h"
#include "ferroclimb/locomotion/gait_schedule.h"
#include "ferroclimb/locomotion/mpc.h"
#include "ferroclimb/locomotion/state_estimator.h"

namespace ferroclimb {

struct MpcTrackerInput {
  double t_s = 0.0;
  const RobotMeasurement* measurement = nullptr;
  const BaseEstimate* estimate = nullptr;
  const GaitSchedule* schedule = nullptr;
  int phase = 0;                        ///< the controller's current phase of the schedule
  std::array<bool, kNumLegs> stance{};  ///< the controller's contact state now
  /// Allowed normal pull of a stance foot's magnet at a (future) time by the commands already sent:
  /// (leg, time, quality) → N, capacity × quality ÷ safety factor.
  std::function<double(Leg, double, double)> allowed_adhesion_N;
  /// Swing legs whose ankle the controller places itself (a landed pad rolling flat, a touchdown
  /// search): their set-points follow this world position and velocity instead of the swing
  /// trajectory, and the horizon keeps them there.
  std::array<bool, kNumLegs> ankle_override{};
  std::array<Eigen::Vector3d, kNumLegs> ankle_override_p_world{}, ankle_override_v_world{};
  /// Legs the controller keeps in the air or unloaded until then (a pad it rolls flat), whatever
  /// the schedule says; -inf: none.
  std::array<double, kNumLegs> unloaded_until_s{-1e300, -1e300, -1e300, -1e300};
};

struct MpcTrackerOutput {
  bool have_solution = false;  ///< set-points below are valid
  /// A solve started this tick: its wall-clock and CPU time, the latency its result is applied
  /// after, its iterations, and whether it iterated from the reference (MpcSolution::restarted).
  bool solved_this_tick = false;
  double solve_ms = 0.0;
  double compute_ms = 0.0;
  double latency_ms = 0.0;
  int iterations = 0;
  bool restarted = false;
  /// A solve's result came due this tick; failed: it fell back to the previous solution (a failed
  /// solve, or late: its latency over the time guard).
  bool result_this_tick = false;
  bool failed = false;
  bool late = false;
  bool fatal = false;  ///< too many failures in a row, or none to fall back to: hold
  std::array<Eigen::Vector3d, kNumLegs> q{}, dq{}, tau_ff{};
  std::array<Eigen::Vector3d, kNumLegs> f_world{};  ///< planned contact forces on the feet
};

/// Ankle IK by Newton steps from `q` (updated in place): allocation-free and on the branch of the
/// start. False if it does not converge to 0.1 mm or ends outside the joint limits.
bool ankleIkFrom(const LegKinematics& leg, const Eigen::Vector3d& p_base_ankle, Eigen::Vector3d* q);

class MpcTracker {
 public:
  /// mpc_config.time_limit_s is the time guard; with a simulated `latency` the tracker applies it
  /// to the latency and the MPC itself runs without it (its iterations do not depend on the load).
  /// `fixed_latency_s`: kFixed's compute time (> 0).
  MpcTracker(const RobotModel& robot, const MpcConfig& mpc_config, double adhesion_safety_factor,
             double mpc_period_s, double tick_period_s, int max_consecutive_failures,
             const Eigen::Vector3d& gravity_world, MpcLatency latency = MpcLatency::kRealTime,
             double fixed_latency_s = 0.0);
  void reset();
  const MpcTrackerOutput& update(const MpcTrackerInput& in);

 private:
  /// One solve's result, as the set-points follow it.
  struct Solution {
    double start_s = 0.0;  ///< its knot 0: the tick it was posed for (its start + the latency)
    double due_s = 0.0;    ///< the first tick it may be applied at
    bool failed = false, late = false, fatal = false;
    std::array<Eigen::Vector3d, kNumLegs> q_at_solve{}, dq{}, tau_ff{}, f_world{};
    /// Each ankle where the solve's measured state put it (held there while in stance).
    std::array<Eigen::Vector3d, kNumLegs> held_at_solve{};
    /// The contact state the solve was posed with (a foot that landed since is held where it
    /// landed, not at its swing reference then).
    std::array<bool, kNumLegs> stance_at_solve{};
    std::vector<MpcState> predicted;  ///< the state at every knot
  };

  void startSolve(const MpcTrackerInput& in);
  /// How long after a solve's start its result takes over, as the set-points are posed for it.
  double expectedLatency_s() const;
  /// The state a solution predicts this long after its knot 0.
  MpcState stateAt(const Solution& solution, double since_start_s) const;
  void deliver();
  /// The reference knots from t0_s on (knot 0: the controller's contact state now).
  void fillKnots(const MpcTrackerInput& in, double t0_s);
  void stanceSetpoint(const MpcTrackerInput& in, Leg leg, double since_solve_s);
  void swingSetpoint(const MpcTrackerInput& in, Leg leg);

  const RobotModel& robot_;
  Mpc mpc_;
  /// Where each foot's ankle was when it last landed (the controller's contact state).
  std::array<Eigen::Vector3d, kNumLegs> landed_ankle_{};
  double safety_factor_;
  double mpc_period_s_;
  double tick_period_s_;
  int max_failures_;
  Eigen::Vector3d gravity_world_;
  MpcLatency latency_;
  double fixed_latency_s_;
  double time_limit_s_;
  std::vector<MpcKnot> knots_;
  MpcTrackerOutput out_;
  double last_solve_s_ = -1e9;  ///< knot-0 time of the last solve
  double last_start_s_ = -1e9;  ///< tick the last solve started at
  double last_compute_s_ = 0.0;
  int consecutive_failures_ = 0;
  /// The solution the set-points follow, and the solve under way (computed, not yet due).
  Solution active_, pending_;
  bool solving_ = false;
  /// Where each foot stood when it lifted, less the swing's planned start (the swing reference is
  /// shifted by it, fading out over the swing).
  std::array<Eigen::Vector3d, kNumLegs> last_stance_ankle_{}, swing_offset_{};
  std::array<bool, kNumLegs> was_stance_{true, true, true, true};
};

}  // namespace ferroclimb

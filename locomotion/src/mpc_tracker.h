#pragma once
// MpcTracker (private to locomotion): the crawl controller's MPC path. Each MPC period it turns the
// gait schedule into the MPC's reference knots (body, feet, contact states, the adhesion each
// magnet will have, touchdown windows, joint references), solves from the estimated state, and
// turns the solution into joint set-points every tick: stance legs hold their ankles where they
// stand under the body pose the solution predicts for the tick, with feed-forward torques
// Jᵀ(−Rᵀf) for the planned contact forces; swing legs follow their foot trajectories (from where
// the foot lifted) in the world from where the body is.

#include <Eigen/Geometry>
#include <array>
#include <functional>
#include <memory>
#include <vector>

#include "ferroclimb/core/robot_model.h"
#include "ferroclimb/drivers/hardware_interface.h"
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
};

struct MpcTrackerOutput {
  bool have_solution = false;  ///< set-points below are valid
  bool solved_this_tick = false;
  bool failed = false;  ///< this tick's solve fell back to the previous solution
  bool fatal = false;   ///< too many failures in a row, or none to fall back to: hold
  double solve_ms = 0.0;
  int iterations = 0;
  std::array<Eigen::Vector3d, kNumLegs> q{}, dq{}, tau_ff{};
  std::array<Eigen::Vector3d, kNumLegs> f_world{};  ///< planned contact forces on the feet
};

/// Ankle IK by Newton steps from `q` (updated in place): allocation-free and on the branch of the
/// start. False if it does not converge to 0.1 mm or ends outside the joint limits.
bool ankleIkFrom(const LegKinematics& leg, const Eigen::Vector3d& p_base_ankle, Eigen::Vector3d* q);

class MpcTracker {
 public:
  MpcTracker(const RobotModel& robot, const MpcConfig& mpc_config, double adhesion_safety_factor,
             double mpc_period_s, double tick_period_s, int max_consecutive_failures,
             const Eigen::Vector3d& gravity_world);
  void reset();
  const MpcTrackerOutput& update(const MpcTrackerInput& in);

 private:
  void fillKnots(const MpcTrackerInput& in);
  void stanceSetpoint(const MpcTrackerInput& in, Leg leg, double since_solve_s);
  void swingSetpoint(const MpcTrackerInput& in, Leg leg);

  const RobotModel& robot_;
  Mpc mpc_;
  double safety_factor_;
  double mpc_period_s_;
  double tick_period_s_;
  int max_failures_;
  Eigen::Vector3d gravity_world_;
  std::vector<MpcKnot> knots_;
  MpcTrackerOutput out_;
  double last_solve_s_ = -1e9;
  double solution_time_s_ = 0.0;
  int consecutive_failures_ = 0;
  std::array<Eigen::Vector3d, kNumLegs> q_at_solve_{}, dq_solution_{};
  /// The solution's body state at its first two knots (the set-points interpolate between them).
  MpcState body_now_, body_next_;
  /// Each ankle where the last solve's measured state put it (held there while in stance).
  std::array<Eigen::Vector3d, kNumLegs> held_at_solve_{};
  /// Where each foot stood when it lifted, less the swing's planned start (the swing reference is
  /// shifted by it, fading out over the swing).
  std::array<Eigen::Vector3d, kNumLegs> last_stance_ankle_{}, swing_offset_{};
  std::array<bool, kNumLegs> was_stance_{true, true, true, true};
  double knot_dt_s_ = 0.02;
};

}  // namespace ferroclimb

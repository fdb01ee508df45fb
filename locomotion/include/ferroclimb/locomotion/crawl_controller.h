#pragma once
// CrawlController: executes a FootholdPlan on the robot through the HardwareInterface's
// measurements and commands. Each tick it estimates the body state (leg odometry + IMU), advances
// the gait schedule — lift-off only when the feet that stay can hold the robot, touchdown detected
// from the measured feet, the schedule retimed for early and late touchdowns — sends the magnet
// commands ahead of lift-off and touchdown, and turns the references into joint set-points: with
// the MPC (contact forces and joint velocities from the Ceres NMPC, feed-forward torques Jᵀλ) or
// with the IK baseline (closed-form leg IK of the body and foot trajectories, PID only).
//
// Safety. A magnet is commanded off only when checkSupport() says the remaining feet hold the
// robot with the adhesion safety factor; otherwise the lift-off waits. Faults — a hardware fault,
// repeated solver failures, a missed touchdown, a magnet that does not switch — put the robot in
// a safe hold: joints hold their measured positions, every standing foot's magnet is on (one
// being released is switched on again), a foot in the air keeps its magnet's state.

#include <Eigen/Geometry>
#include <array>
#include <memory>
#include <optional>
#include <string>

#include "ferroclimb/core/foothold_plan.h"
#include "ferroclimb/core/robot_model.h"
#include "ferroclimb/drivers/hardware_interface.h"
#include "ferroclimb/locomotion/gait_schedule.h"
#include "ferroclimb/locomotion/state_estimator.h"

namespace ferroclimb {

enum class JointTargetSource { kMpc, kIk };

/// When an MPC solve's result takes over the set-points (docs/LOCOMOTION.md, "Time as on the
/// robot"). A solve starts at a tick from the state of that tick; until its result is applied the
/// previous solution keeps running, and solves do not overlap.
enum class MpcLatency {
  /// On the robot: the solve runs in real time and its result is used when it returns; the MPC's
  /// own wall-clock guard (mpc_time_limit_s) discards a late one.
  kRealTime,
  /// In a simulation that runs the controller synchronously in simulated time, where a solve takes
  /// no time: its result is applied at the first tick at least its compute time (the thread's CPU
  /// time for the knots and the solve) after the tick that started it.
  kMeasuredCpu,
  /// The same with a fixed compute time, mpc_fixed_latency_s: runs that do not depend on the load.
  kFixed,
};
const char* toString(MpcLatency latency);

struct CrawlControllerConfig {
  JointTargetSource source = JointTargetSource::kMpc;
  GaitConfig gait;
  /// Period of update() calls (the command rate) and of MPC solves (a multiple of it).
  double tick_period_s = 0.002;
  double mpc_period_s = 0.01;
  /// Motor-controller gains for legs in stance and in swing.
  double kp_stance_Nm_per_rad = 150.0;
  double kd_stance_Nm_s_per_rad = 3.0;
  double kp_swing_Nm_per_rad = 150.0;
  double kd_swing_Nm_s_per_rad = 3.0;
  /// IK baseline: the body pose error (reference − estimate) is fed back into the pose the stance
  /// legs are solved for, with these gains; the correction is limited to this many metres (and
  /// five times as many radians).
  double ik_body_kp = 1.0;
  double ik_body_ki_per_s = 3.0;
  double ik_body_correction_limit_m = 0.03;
  /// Payload on the body (the MPC and the support check model it).
  double payload_kg = 0.0;
  Eigen::Vector3d payload_position_base = Eigen::Vector3d(0.0, 0.0, 0.08);
  /// Allowed pull = magnet capacity × quality ÷ this.
  double adhesion_safety_factor = 2.0;
  /// The support check's cones and pull limits are tightened by this fraction.
  double support_cone_shrink = 0.1;
  /// Touchdown: after this fraction of the swing, the foot pushes on the surface with
  /// touchdown_force_N more than it did between touchdown_baseline_from_progress and this
  /// fraction of the swing (estimated from the joint torques).
  double touchdown_min_progress = 0.8;
  double touchdown_baseline_from_progress = 0.4;
  double touchdown_force_N = 15.0;
  /// ... or, at the end of the swing and during the search, the ankle stays this far behind its
  /// descending reference.
  double touchdown_gap_m = 0.004;
  /// A landed foot counts as a fixed point of the leg odometry after this long (it may land on an
  /// edge of its pad and flatten first).
  double touchdown_settle_s = 0.25;
  /// Where the body state comes from when update() is given none: the Kalman filter (IMU, legs,
  /// magnets, the planned surfaces) or the leg-odometry baseline (docs/LOCOMOTION.md, "State
  /// estimation").
  BaseStateSource state_source = BaseStateSource::kEkf;
  /// The filter's noise model; unset: BaseEkfConfig::fromRobot (the robot's sensors).
  std::optional<BaseEkfConfig> ekf;
  /// ... and then takes its share of the load over this long.
  double load_transfer_s = 0.2;
  /// A landed foot is held this far beyond where it touched along the surface normal (never beyond
  /// the planned position when it touched short of it): the pad flattens and presses.
  double touchdown_press_m = 0.005;
  /// Distance from the foot's centre to the corner of its magnet pad (flattening a pad that landed
  /// tilted on a corner needs the ankle to go further down).
  double foot_pad_corner_radius_m = 0.042;
  /// Either signal must hold this long.
  double touchdown_persistence_s = 0.02;
  /// A foot that touches down tilted (its springs hold the pad along the tibia in the air) by at
  /// least pad_roll_min_tilt_rad rolls its pad flat before it stands: the ankle is carried about
  /// the pad's lowest edge at gait.pad_roll_rate_rad_s, pressed onto the surface.
  /// A press along the normal alone rolls a pad tilted beyond atan(r / L) further over.
  double pad_roll_min_tilt_rad = 0.05;
  /// A pad whose ankle stands more than this above where a flat pad on its foothold puts it stands
  /// on an edge (tilted by about 4° or more): its roll is not stopped by the drag below, it is
  /// given pad_roll_flatten_s to settle, and a foot whose tibia stood within pad_roll_min_tilt_rad
  /// of square when it touched (the pad swung on its springs) settles under the roll's press
  /// before it stands.
  double pad_edge_height_m = 0.003;
  /// The roll stops where the foot pushes along its motion with more than this (from the joint
  /// torques, against the swing's own level): the pad is flat, or was not tilted as predicted.
  double pad_roll_max_drag_N = 15.0;
  /// That is, unless the pad stands on an edge (pad_edge_height_m): then it rolls on up to twice
  /// that drag. The drag is looked at only this long after the touchdown (its impact pushes too).
  double pad_roll_blank_s = 0.05;
  /// Past the predicted tilt the roll goes on, at a quarter of its rate and for at most
  /// pad_roll_max_extra_rad, while the ankle stands more than this above where a flat pad puts it.
  double pad_roll_flat_height_m = 0.0015;
  double pad_roll_max_extra_rad = 0.35;
  /// The rolling leg's gains (an impedance about the roll) and the force it presses with.
  double kp_roll_Nm_per_rad = 50.0;
  double kd_roll_Nm_s_per_rad = 1.5;
  double pad_roll_press_N = 15.0;
  /// After the roll the leg keeps pressing, compliant along the surface, until the pad has settled
  /// flat under the press and the magnet (the ankle slower than pad_roll_settled_speed_m_s after
  /// at least pad_roll_min_settle_s), at most pad_roll_settle_s, before the foot takes load.
  double pad_roll_settle_s = 0.1;
  /// ... and at most this long while it still stands on an edge (pad_edge_height_m), flattening
  /// under the press.
  double pad_roll_flatten_s = 0.4;
  /// That press uses the leg's full gains, except on ground (a foothold normal within
  /// gait.ground_max_tilt_deg of up), where it keeps the roll's: there the other feet hold the
  /// robot by its weight alone (about 110 N), and a full-gain press (50-70 N on a pad standing
  /// 20° on its edge) lifted the body by up to 11 cm until a released foot let go (ground_to_wall
  /// 23 and 45 of `bench walk`: a foot_slip hold, a fall). On walls and ceilings the stance
  /// magnets hold it.
  bool pad_edge_press_soft_on_ground = true;
  double pad_roll_min_settle_s = 0.02;
  double pad_roll_settled_speed_m_s = 0.02;
  /// The landing magnet is commanded on no earlier than the schedule's lead and only once the
  /// ankle is this close to the surface (pulses fired in the air do not count).
  double magnet_on_distance_m = 0.003;
  /// A lift-off held back longer than this (the remaining feet cannot hold the robot) is a fault.
  double max_liftoff_wait_s = 4.0;
  /// The MPC's time guard: a solve that takes longer is late, discarded (a failed solve), and the
  /// previous solution continues. kRealTime: the solve's wall-clock time, inside the MPC; the
  /// simulated latencies: the latency (the MPC then always runs its iterations).
  double mpc_time_limit_s = 0.012;
  MpcLatency mpc_latency = MpcLatency::kRealTime;
  double mpc_fixed_latency_s = 0.0;  ///< kFixed: the compute time of every solve
  /// IK baseline: a leg reference out of the leg's reach for longer than this is a fault.
  double max_unreachable_s = 0.1;
  /// This many MPC failures in a row put the robot in the safe hold.
  int max_consecutive_solver_failures = 5;
  /// A stance foot whose ankle (body estimate + leg kinematics) moves this far along its surface
  /// from where it was anchored is slipping (beyond what a pad rocking on its edge moves it): the
  /// magnets' hold is weaker than the plan believed (weak steel, paint, a foot on an edge). No
  /// magnet is released after that: the robot goes into the safe hold with every magnet on.
  double slip_threshold_m = 0.06;
};

enum class ControllerMode { kWalking, kFinished, kHolding };
enum class HoldReason {
  kNone,
  kHardwareFault,
  kSolverFailure,
  kMissedTouchdown,
  kReleaseRefused,
  kUnreachable,
  kFootSlip,
};
const char* toString(HoldReason reason);

/// What one tick did, for logs and plots.
struct ControllerTelemetry {
  double time_s = 0.0;
  ControllerMode mode = ControllerMode::kWalking;
  HoldReason hold_reason = HoldReason::kNone;
  HardwareFault hardware_fault = HardwareFault::kNone;
  int phase = 0;
  int steps_completed = 0;
  std::array<bool, kNumLegs> stance{};
  BodyReference reference;
  /// The body state the controller used this tick (the estimator's, or the one given to update()).
  BaseEstimate estimate;
  /// The estimator's own pose, also when update() was given the body state.
  Eigen::Isometry3d T_world_base_estimator = Eigen::Isometry3d::Identity();
  /// The filter (BaseStateSource::kEkf): feet it re-anchored after refusing them (slips, all
  /// feet, since start()), and the CPU time of its last update.
  int estimator_slips = 0;
  int estimator_gate_refusals = 0;   ///< foot updates refused by the innovation gate (ticks)
  int estimator_force_refusals = 0;  ///< ... and by the torque check
  double estimator_update_us = 0.0;
  /// The mean normal of the surfaces the fixed feet stand on (the plan's footholds), world.
  Eigen::Vector3d support_normal_world = Eigen::Vector3d::UnitZ();
  /// Contact forces the controller asked for (MPC), world frame; zero for the IK baseline.
  std::array<Eigen::Vector3d, kNumLegs> f_world_planned{};
  /// A solve started this tick: its wall-clock time, its thread's CPU time (knots and solve), the
  /// latency after which its result is applied (0 in real time), its iterations, and whether it
  /// iterated from the reference instead of the previous solution (MpcSolution::restarted).
  bool mpc_solved_this_tick = false;
  double mpc_solve_ms = 0.0;
  double mpc_compute_ms = 0.0;
  double mpc_latency_ms = 0.0;
  int mpc_iterations = 0;
  bool mpc_restarted = false;
  /// A solve's result came due this tick (in real time: the solve of this tick). Failed: it fell
  /// back to the previous solution (a failed solve, or a late one); late: over mpc_time_limit_s.
  bool mpc_result_this_tick = false;
  bool mpc_failed = false;
  bool mpc_late = false;
  int releases_refused = 0;
  /// Largest distance along its surface of an anchored stance ankle from where it was anchored.
  double stance_foot_drift_m = 0.0;
};

class CrawlController {
 public:
  CrawlController(const RobotModel& robot, const FootholdPlan& plan,
                  const CrawlControllerConfig& config, const Eigen::Vector3d& gravity_world);
  ~CrawlController();
  CrawlController(const CrawlController&) = delete;
  CrawlController& operator=(const CrawlController&) = delete;

  /// Starts the plan at the measurement's time: the robot stands in the plan's first stance.
  void start(const RobotMeasurement& measurement);
  /// One tick: `status` is what the hardware's read() returned. Fills `command`. The body's
  /// pose and twist come from the state estimator (CrawlControllerConfig::state_source), or from
  /// `base_state` when given (a simulator's ground truth; its q_legs/dq_legs are ignored).
  const ControllerTelemetry& update(const RobotMeasurement& measurement,
                                    const HardwareStatus& status, RobotCommand* command,
                                    const BaseEstimate* base_state = nullptr);
  /// Hands the controller a new plan from stance `at_stance` of the current one on, without
  /// stopping (GaitSchedule::splice: the same footholds and body pose there; the steps before it
  /// walk on as they are). Taken only at a step boundary that lies ahead — the shift of that
  /// stance's step has not begun, and no magnet of it is being released — or when the robot
  /// stands at the end of its plan (ControllerMode::kFinished, which it leaves). Refused while
  /// holding. Returns why it was refused; empty when taken.
  std::string replacePlan(const FootholdPlan& continuation, int at_stance);
  /// Puts the robot into the safe hold from outside (an operator's stop).
  void hold(HoldReason reason);

  const GaitSchedule& schedule() const;
  const ControllerTelemetry& telemetry() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ferroclimb

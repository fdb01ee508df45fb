#pragma once
// A closed-loop run in the simulation: the crawl controller (MPC or the IK baseline) drives the
// MuJoCo robot through the HardwareInterface toward a scene's goal, in simulation time, with the
// controller ticking synchronously so that runs are reproducible. What `ferroclimb sim` and
// `ferroclimb bench mpc` run; the record it returns feeds the report and the plots.

#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "ferroclimb/core/foothold_plan.h"
#include "ferroclimb/core/legs.h"

namespace ferroclimb {

struct Scene;
struct SceneGoal;
class RobotModel;
struct SimTruth;
class CrawlController;
struct ControllerTelemetry;

/// What the robot runs beside its controller in the loop (the autonomy loop of `ferroclimb
/// climb`: camera, map, replanning): called after every controller tick, before the physics
/// step, with the simulator's truth of the state that tick read (to render sensors from), the
/// tick's telemetry and the controller (to hand it plans).
class SimRunObserver {
 public:
  virtual ~SimRunObserver() = default;
  virtual void afterTick(const SimTruth& truth, const ControllerTelemetry& telemetry,
                         CrawlController& controller) = 0;
  /// Asked when the controller stands at the end of its plan: true ends the run, at the goal or
  /// not as atGoal() says; false keeps it standing (a new plan is coming).
  virtual bool finished() const = 0;
  virtual bool atGoal() const = 0;
  /// Asked every tick: non-empty ends the run as a failure with this reason (no way on).
  virtual std::string stopReason() const { return {}; }
};

enum class ControllerKind { kMpc, kIk };
const char* toString(ControllerKind kind);

/// How long an MPC solve takes in simulated time (docs/LOCOMOTION.md, "Time as on the robot"): its
/// result is applied that long after the tick it was started at, with the 12 ms time guard on.
enum class SimLatency {
  kFixed,     ///< SimRunOptions::mpc_fixed_latency_s for every solve: reproducible runs
  kMeasured,  ///< each solve's own CPU time (knots and solve, its thread): this machine's speed
};
const char* toString(SimLatency latency);

/// Where the controller's body state comes from (docs/LOCOMOTION.md, "State estimation").
enum class SimStateSource {
  kEstimated,  ///< the robot's Kalman filter: IMU, joint encoders and torques, magnets, surfaces
  kTruth,      ///< the simulator's ground truth (diagnosis); the filter runs beside it
  kLegs,       ///< the leg-odometry baseline (position from the legs, the IMU's own orientation)
};
const char* toString(SimStateSource source);

/// The default fixed latency: no shorter than the p99 solve time `ferroclimb bench mpc` measures
/// (docs/LOCOMOTION.md has the figure and the command).
constexpr double kDefaultMpcFixedLatency_s = 0.010;

struct SimRunOptions {
  ControllerKind controller = ControllerKind::kMpc;
  std::string goal;          ///< scene goal name; empty: the scene's first goal
  double duration_s = 60.0;  ///< simulated time limit
  double payload_kg = 0.0;   ///< carried on top of the body
  double speed_m_s = 0.0;    ///< body speed limit; 0: as fast as the controller sustains
  double record_period_s = 0.01;
  bool progress = true;  ///< a progress line on stderr
  SimStateSource state = SimStateSource::kEstimated;
  /// The robot's sensor model (config `sensors:`: IMU noise and biases, encoder counts, torque
  /// from current); off: exact sensors (diagnosis).
  bool robot_sensors = true;
  /// The filter corrects with the planes of the surfaces the feet hold (BaseEkfConfig::
  /// use_surfaces); off: the IMU and the legs alone.
  bool estimator_surfaces = true;
  /// Seed of the sensors' noise and biases.
  std::uint64_t sensor_seed = 1;
  SimLatency mpc_latency = SimLatency::kFixed;
  double mpc_fixed_latency_s = kDefaultMpcFixedLatency_s;  ///< > 0
  /// The footholds to walk (e.g. the foothold planner's, across corners); it must start at the
  /// scene's first stance. Absent: the built-in straight crawl toward the goal.
  std::optional<FootholdPlan> plan;
  /// The controller's slip threshold (CrawlControllerConfig::slip_threshold_m); absent: its
  /// default. Tests set it out of reach to show what the slip detection prevents.
  std::optional<double> slip_threshold_m;
  /// Runs beside the controller (not owned; outlives the run). With an observer the run ends at
  /// the end of the plan only when the observer says so.
  SimRunObserver* observer = nullptr;
};

/// One foot at one recorded instant, from the simulation's ground truth.
struct FootSample {
  Eigen::Vector3d p_world_foot = Eigen::Vector3d::Zero();  ///< magnet face centre (truth)
  bool contact = false;
  bool planned_stance = true;
  double normal_N = 0.0;      ///< contact force along the surface normal: > 0 pushes, < 0 pulls
  double tangential_N = 0.0;  ///< shear magnitude
  double pad_tilt_rad = 0.0;  ///< pad face against the surface it touches (NaN: none in reach)
  double capacity_N = 0.0;    ///< what the magnet can hold there now (0 if off or not on steel)
  double friction_coefficient = 0.0;
};

struct SimSample {
  double t_s = 0.0;
  Eigen::Vector3d p_world_base = Eigen::Vector3d::Zero();      ///< truth
  Eigen::Vector3d p_world_base_ref = Eigen::Vector3d::Zero();  ///< the gait's reference
  Eigen::Vector3d p_world_base_est = Eigen::Vector3d::Zero();  ///< the estimator's own estimate
  Eigen::Quaterniond q_world_base_est = Eigen::Quaterniond::Identity();
  /// Mean normal of the surfaces the fixed feet hold (ControllerTelemetry::support_normal_world).
  Eigen::Vector3d support_normal_world = Eigen::Vector3d::UnitZ();
  Eigen::Quaterniond q_world_base = Eigen::Quaterniond::Identity();
  std::array<double, kNumJoints> tau_Nm{};    ///< joint torques (the motors' output)
  std::array<double, kNumJoints> q_rad{};     ///< joint angles
  std::array<double, kNumJoints> dq_rad_s{};  ///< joint speeds
  std::array<FootSample, kNumLegs> feet{};
};

/// The estimator's own estimate (StateEstimator::estimatorPose(), whatever the controller used)
/// against the truth, every tick.
struct EstimateErrors {
  double position_error_final_m = 0.0;
  double position_error_rms_m = 0.0;
  double position_error_max_m = 0.0;
  double orientation_error_final_deg = 0.0;
  double orientation_error_rms_deg = 0.0;
  double orientation_error_max_deg = 0.0;
  /// Along the normal of the surface the fixed feet hold (ControllerTelemetry::
  /// support_normal_world), and the tilt against it (the rotation error about axes in its plane).
  double normal_error_max_m = 0.0;
  double tilt_error_max_deg = 0.0;
  /// The rotation error about the support normal (heading on the surface) and about gravity.
  double heading_error_final_deg = 0.0;
  double yaw_error_final_deg = 0.0;
  /// position_error_final_m per metre of path_length_m (0 without a path).
  double drift_per_m = 0.0;
  int slips_rejected = 0;         ///< feet the filter refused for long and re-anchored
  int gate_refusals = 0;          ///< foot updates (ticks) refused by the innovation gate
  int force_refusals = 0;         ///< ... by the torque check
  std::vector<double> update_us;  ///< CPU time of each estimator update (the filter, or the leg
                                  ///< odometry with --state legs)
  /// Percentile p (0..1, linear interpolation) of update_us; 0 without updates.
  double updatePercentile_us(double p) const;
};

struct SimRunResult {
  std::string scene;
  SimStateSource state = SimStateSource::kEstimated;
  bool robot_sensors = true;
  EstimateErrors estimate;
  ControllerKind controller = ControllerKind::kMpc;
  double payload_kg = 0.0;
  bool success = false;  ///< no fall, no safe hold, and the goal reached or the time used up
  bool fell = false;
  bool goal_reached = false;
  std::string failure;  ///< why not successful (empty if it was)
  double sim_time_s = 0.0;
  double wall_time_s = 0.0;
  /// Length of the body origin's path (truth every tick, low-passed with a 50 ms time constant so
  /// that its tremble on the joint PIDs is not counted, in chords of at least 1 mm).
  double path_length_m = 0.0;
  /// Straight-line distance from the body origin to the goal's body position at the start, less
  /// the same at the end (< 0: it ended farther away); across a corner the straight line is
  /// shorter than any walk. progress_fraction: of the distance at the start.
  double progress_m = 0.0;
  double progress_fraction = 0.0;
  double distance_m = 0.0;      ///< = progress_m
  double mean_speed_mps = 0.0;  ///< progress_m / sim_time_s
  int steps_completed = 0;
  int releases_refused = 0;  ///< magnet-off commands held back by the support check
  /// Largest pull on a magnet whose pad touches the steel (FootTruth::normal_pull_N).
  double max_normal_pull_N = 0.0;
  double max_joint_torque_Nm = 0.0;    ///< largest torque a motor applied
  double max_joint_speed_rad_s = 0.0;  ///< largest joint speed (truth)
  /// What the controller commanded, before the motors' limits, per joint and tick: the velocity
  /// set-points beyond the no-load speed (ActuatorParams::max_speed_rad_s) and the motor
  /// controllers' PID outputs kp (q* − q) + kd (q̇* − q̇) + τ_ff beyond the peak torque.
  int commands_over_speed_limit = 0;
  int commands_over_torque_limit = 0;
  double max_commanded_joint_speed_rad_s = 0.0;
  double max_commanded_torque_Nm = 0.0;
  double rms_base_position_error_m = 0.0;  ///< truth against the gait's reference
  double max_base_position_error_m = 0.0;
  /// Every MPC solve (empty for the IK baseline): wall-clock time of the solve, CPU time of the
  /// knots and the solve (its thread), the latency its result was applied after, iterations.
  std::vector<double> mpc_solve_ms;
  std::vector<double> mpc_compute_ms;
  std::vector<double> mpc_latency_ms;
  std::vector<int> mpc_iterations;
  SimLatency mpc_latency = SimLatency::kFixed;
  double mpc_fixed_latency_ms = 0.0;  ///< kFixed: the latency of every solve
  double mpc_time_limit_ms = 0.0;     ///< the time guard
  int mpc_failures = 0;     ///< solves that fell back to the previous solution (late ones included)
  int mpc_late_solves = 0;  ///< solves dropped by the time guard (their latency was over it)
  /// Solves that iterated from the reference because the previous solution cost more there
  /// (MpcConfig::restart_from_reference).
  int mpc_restarts = 0;
  /// Solves whose CPU time was over the time guard: late with `--latency measured` (with a fixed
  /// latency they were not, but the machine would not have kept up with them).
  int mpc_compute_over_limit = 0;
  Eigen::Vector3d gravity_world = Eigen::Vector3d(0, 0, -9.81);
  std::vector<SimSample> samples;  ///< every record_period_s

  /// Percentile p (0..1, linear interpolation) of mpc_solve_ms; 0 without solves.
  double mpcSolvePercentile_ms(double p) const;
  /// The same of mpc_compute_ms and mpc_latency_ms.
  double mpcComputePercentile_ms(double p) const;
  double mpcLatencyPercentile_ms(double p) const;
};

/// The goal a run of `scene` goes to (`goal_name`, empty: the first) from the scene's first
/// stance, which must give its feet; the goal's body position must not lie inside a solid.
/// InputError naming the scene file otherwise.
const SceneGoal& runGoal(const Scene& scene, const std::string& goal_name);

/// Percentile p (0..1, linear interpolation) of `values`; 0 without values. What every
/// percentile of the runs' reports is.
double percentile(std::vector<double> values, double p);

/// Runs the scene's first start stance toward the goal. Throws InputError for a bad scene, goal or
/// option, RunError when the run cannot start (the start stance cannot be placed).
SimRunResult runSimulation(const Scene& scene, const RobotModel& robot,
                           const SimRunOptions& options);

}  // namespace ferroclimb

#pragma once
// ClimbAgent: the robot's autonomy beside its controller — each camera frame perceived and fused
// into the SurfaceMap at the camera pose the state estimate gives, receding-horizon foothold
// planning on that map, and the plans handed to the CrawlController at step boundaries. It knows
// nothing of a simulator: frames, the estimate and the controller come from outside (the
// simulation's driver in climb.h, or the robot's camera and drivers).
//
// Time as on the robot. Perception, mapping and planning run on one worker, one job at a time;
// a job started at t delivers at t + its CPU time (the thread's), and the robot walks on
// meanwhile (a frame is taken only when the worker is free, as a real pipeline drops frames it
// cannot take). The controller and its MPC run beside it on their own timing.
//
// The loop (docs/AUTONOMY.md has the long form):
// 1. Looking. The map starts empty but for what the robot knows from itself: its own volume is
//    free, and the surface its four pads stand on (which no front camera sees) is inserted from
//    contact, at the lowest quality the frames give that plane nearby. It stands and fuses
//    look_frames frames before its first plan.
// 2. Targets. Planning goes to the goal once the map holds its surface (goal_seen_voxels voxels
//    near the goal's foot plane, facing it), and to intermediate targets: valid body states of
//    the planner's over seen adhesive surface within horizon_m of the body, nearest to the goal.
// 3. Segments. A plan is walked for at most segment_steps steps (to the goal: all of it when it
//    gets there within segment_steps + 2); the next plan starts from the stance that segment ends
//    in, once at most replan_steps_left of its steps are left (or the robot stands), and is
//    handed over there without a stop if it arrives in time.
//    When no plan reaches a target, the longest partial sequence the planner checked is walked
//    (min_partial_steps).
// 4. Looking farther. A plan that finds nothing while the robot stands makes the body tilt
//    nose-up (look_tilts_rad), take look_frames frames and tilt back, once per stance.
// 5. Giving up. max_failed_plans plans in a row that find nothing while the robot stands (each
//    after a new frame) end the climb with `no_path`; the controller's safe hold ends it with the
//    hold's cause.

#include <Eigen/Geometry>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "ferroclimb/core/foothold_plan.h"
#include "ferroclimb/core/robot_model.h"
#include "ferroclimb/datasets/sequence.h"
#include "ferroclimb/foothold_planner/foothold_planner.h"
#include "ferroclimb/mapping/surface_map.h"
#include "ferroclimb/perception/frame_perceiver.h"

namespace ferroclimb {

class CrawlController;
struct ControllerTelemetry;

/// Where the climb goes: the body position, its z axis there, and the tolerance.
struct ClimbGoal {
  Eigen::Vector3d position_world = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal_world = Eigen::Vector3d::UnitZ();
  double tolerance_m = 0.1;
};

/// How long the agent's jobs take in simulated time.
enum class AgentLatency {
  /// Each job delivers after its CPU time (the thread's): honest, but a run on a slower or busier
  /// machine walks differently.
  kMeasured,
  /// Each frame after fixed_frame_latency_s, each planning job after fixed_plan_latency_s,
  /// whatever it took: the same run on every machine. Jobs whose CPU time was longer are counted
  /// (ClimbAgentStats::late_frames, late_plans): with any, the robot got time it would not have
  /// had.
  kFixed,
};
const char* toString(AgentLatency latency);

struct ClimbAgentConfig {
  AgentLatency latency = AgentLatency::kMeasured;
  /// kFixed: a frame's perception and mapping (measured: 5–10 ms) and a planning job with its look
  /// (measured: a few ms to seconds when the search fails).
  double fixed_frame_latency_s = 0.02;
  double fixed_plan_latency_s = 0.5;
  /// A frame goes into the map at most this often (the camera streams faster; the robot takes
  /// the latest frame when its worker is free).
  double frame_period_s = 0.5;
  /// Frames fused, standing, before the first plan.
  int look_frames = 2;
  int segment_steps = 4;
  int replan_steps_left = 2;
  double horizon_m = 0.8;
  /// The goal's surface is seen when this many surface voxels (adhesive, normal within 30° of
  /// the goal's) lie within goal_seen_radius_m of its foot plane point (the goal position less
  /// the nominal body height along its normal).
  int goal_seen_voxels = 20;
  double goal_seen_radius_m = 0.25;
  /// Intermediate targets this much closer to the goal than the body at least.
  double min_progress_m = 0.1;
  /// Intermediate targets tried per planning job (the best ones, this far apart at least).
  int targets_per_plan = 2;
  double target_spacing_m = 0.15;
  /// Candidate targets checked for a valid body state per planning job, at most.
  int max_target_checks = 60;
  int max_failed_plans = 6;
  /// A partial sequence (a plan that stopped short of its target) is walked when it has at
  /// least this many steps and no plan reached a target.
  int min_partial_steps = 2;
  /// Looking farther: when a plan finds nothing while the robot stands, the body tilts nose-up by
  /// the first of these angles every leg still reaches (within its planning limits), raised by
  /// look_raise_m, takes look_frames frames and tilts back; once per stance.
  std::vector<double> look_tilts_rad = {0.6, 0.5, 0.4, 0.3, 0.2};
  double look_raise_m = 0.02;
  /// The robot's own volume is set free in the map with this margin around the body and links.
  double self_margin_m = 0.01;
  /// The contact-known support: the feet's hull grown by this.
  double support_margin_m = 0.05;
  FramePerceiverConfig perception;
  /// The map: as SurfaceMapConfig, but space no frame has seen counts as free in the planner's
  /// collision queries (footholds still need seen surface). The robot's own camera cannot see
  /// the space its knees sweep (they rise above the camera, whose view ends 1° below its
  /// horizon) nor, at grazing incidence, much of the space just above the surface ahead; an
  /// obstacle standing on a surface ahead shows its face to the camera and counts as occupied.
  SurfaceMapConfig map = climbMapConfig();
  /// The planner: as FootholdPlannerConfig, with the receding horizon's smaller budgets (a
  /// segment goes at most horizon_m; a replan should take well under a second), and seen planes
  /// continued 0.3 m into unseen space for the legs' and the body's collision tests (unseen space
  /// is otherwise free, above).
  FootholdPlannerConfig planner = climbPlannerConfig();

  static FootholdPlannerConfig climbPlannerConfig() {
    FootholdPlannerConfig c;
    c.max_body_paths = 3;
    c.time_budget_s = 1.5;
    c.collision_plane_extension_m = 0.3;
    return c;
  }

  static SurfaceMapConfig climbMapConfig() {
    SurfaceMapConfig c;
    c.unknown_space = UnknownSpace::kFree;
    return c;
  }
};

/// One planning job, for the report.
struct ClimbPlanRecord {
  double t_s = 0.0;  ///< when it started
  double cpu_ms = 0.0;
  int from_stance = 0;  ///< of the controller's plan
  bool to_goal = false;
  std::string status;   ///< the planner's status of the plan taken, or of the last one tried
  std::string message;  ///< the planner's reason when it found none
  /// No plan reached a target: the longest partial sequence was taken (its steps checked).
  bool partial = false;
  int targets_tried = 0;
  /// Searches of this job the planner's wall-clock guard stopped (their result depends on the
  /// machine's speed and load, whatever the latency mode).
  int wall_clock_stops = 0;
  int steps = 0;        ///< steps of the plan found (0 if none)
  int handed_over = 0;  ///< steps of it handed to the controller (0 until handed over)
  double handed_over_s = -1.0;
};

/// What the agent did, for the report.
struct ClimbAgentStats {
  int frames = 0;
  std::vector<double> perception_ms;  ///< CPU time per frame
  std::vector<double> mapping_ms;
  std::vector<double> planning_ms;  ///< per planning job (all its targets)
  std::vector<ClimbPlanRecord> plans;
  int replans = 0;  ///< plans handed over after the first
  int looks = 0;    ///< tilts to look farther
  /// AgentLatency::kFixed: frames and planning jobs whose CPU time was over their fixed latency.
  int late_frames = 0;
  int late_plans = 0;
  int support_voxels = 0;
};

class ClimbAgent {
 public:
  ClimbAgent(const RobotModel& robot, const ClimbAgentConfig& config, const ClimbGoal& goal,
             const Eigen::Vector3d& gravity_world, const CameraInfo& camera);
  ~ClimbAgent();
  ClimbAgent(const ClimbAgent&) = delete;
  ClimbAgent& operator=(const ClimbAgent&) = delete;

  /// Called by frame() with each frame and its perception, after the job's CPU time is taken:
  /// for pictures of what the robot saw, not for the robot's own work.
  using FrameObserver =
      std::function<void(double t_s, const Cloud& cloud_camera, const FramePerception& perception)>;
  void setFrameObserver(FrameObserver observer);

  /// Whether the worker is free and a frame is due at t.
  bool wantsFrame(double t_s) const;
  /// A depth frame (camera frame, organized as `camera`), taken at T_world_camera (the estimate's
  /// camera pose), at t.
  void frame(const Cloud& cloud_camera, const Eigen::Isometry3d& T_world_camera, double t_s);
  /// After every controller tick: keeps the robot's volume, plans when due, hands plans over.
  void tick(double t_s, const ControllerTelemetry& telemetry, CrawlController& controller);

  /// The plan that ends at the goal has been handed over and walked to its end, or the climb
  /// gave up (stopReason()).
  bool finished(const CrawlController& controller) const;
  bool goalSegmentWalked(const CrawlController& controller) const;
  /// Non-empty once the climb cannot go on ("no_path: ...").
  const std::string& stopReason() const;

  const SurfaceMap& map() const;
  /// Moves the map out (at the end of a climb; the agent has none after it).
  SurfaceMap takeMap();
  const ClimbAgentStats& stats() const;
  /// CPU seconds of every job so far.
  double computeSeconds() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ferroclimb

#pragma once
// An autonomous climb in the simulation (`ferroclimb climb`): the robot starts in the scene's
// first stance knowing nothing of the structure; its D435 is rendered from the simulated robot's
// pose, each frame the agent takes is perceived and fused at the camera pose the state estimate
// gives (the truth only with SimStateSource::kTruth), the agent plans on that map and hands its
// plans to the crawl controller, and the MPC walks them in MuJoCo (closed_loop's runSimulation
// with the agent as its observer). Simulated time is honest: the agent's jobs take their CPU
// time, the MPC's solves their latency.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "ferroclimb/autonomy/climb_agent.h"
#include "ferroclimb/closed_loop/sim_run.h"
#include "ferroclimb/foothold_planner/plan_checker.h"
#include "ferroclimb/mapping/map_evaluation.h"
#include "ferroclimb/perception/segmentation_image.h"

namespace ferroclimb {

struct Scene;

struct ClimbOptions {
  std::string goal;        ///< scene goal name; empty: the scene's first goal
  std::uint64_t seed = 1;  ///< the camera's noise, the sensors' noise, the planner's seed
  SimStateSource state = SimStateSource::kEstimated;  ///< kEstimated or kTruth
  double time_limit_s = 120.0;                        ///< simulated
  bool progress = true;
  /// The camera configuration file; empty: the robot's (RobotModel::cameraConfigPath()).
  std::string camera_config;
  int render_threads = 2;
  ClimbAgentConfig agent;
};

/// A frame the agent took, drawn small with its planes and corners (the climb's frame strip).
struct ClimbFrame {
  double t_s = 0.0;
  int index = 0;  ///< of the agent's frames
  int planes = 0;
  int corners = 0;
  RgbImage image;
};

/// One surface change of the executed plan (core/plan_transitions.h): its steps and the simulated
/// time from the first one's lift-off to the last one's touchdown.
struct ClimbTransition {
  int steps = 0;
  double time_s = 0.0;
  bool complete = false;
};

struct ClimbResult {
  std::string scene;
  std::string goal;
  /// goal | fell | hold | no_path | time_limit
  std::string status;
  std::string reason;         ///< the fall's, the hold's or the stop's cause (empty at the goal)
  bool reached_goal = false;  ///< the true body within the goal's tolerance at the end
  bool success = false;       ///< reached_goal and no fall, no hold
  SimRunResult walk;          ///< the closed loop's record (samples, MPC, the estimate's errors)
  ClimbAgentStats agent;
  AgentLatency agent_latency = AgentLatency::kMeasured;
  double agent_fixed_frame_latency_s = 0.0;
  double agent_fixed_plan_latency_s = 0.0;
  FootholdPlan executed;  ///< the controller's plan at the end (every segment handed over)
  int steps = 0;          ///< steps walked
  /// The walked part of `executed` (its steps walked and the one under way at the end) checked by
  /// the independent checker against the scene's true surfaces: a diagnosis of what the plans made
  /// on the perceived map would have done on the true structure (the robot never sees it).
  PlanCheckReport walked_check;
  std::vector<ClimbTransition> transitions;
  /// The robot's compute (perception, mapping, planning, the state estimator, the MPC), CPU
  /// seconds, per simulated second.
  double robot_compute_s = 0.0;
  double real_time_factor = 0.0;
  /// The run's wall-clock time less the robot's compute: physics, rendering, bookkeeping.
  double sim_compute_s = 0.0;
  double render_s = 0.0;  ///< the camera's rendering alone (wall clock)
  /// The final map against the scene's true surfaces (coverage of what the frames saw).
  SurfaceAccuracy map_accuracy;
  std::shared_ptr<const SurfaceMap> map;
  /// Evenly spaced frames of the climb (between kClimbStripFrames and twice that many once the
  /// climb has taken as many), in order.
  std::vector<ClimbFrame> strip;
};

/// The frame strip keeps about this many frames.
constexpr int kClimbStripFrames = 8;

/// Throws InputError for a bad scene, goal or option (naming it), RunError if the run cannot
/// start.
ClimbResult runClimb(const Scene& scene, const RobotModel& robot, const ClimbOptions& options);

}  // namespace ferroclimb

#include <algorithm>
#include <chrono>
#include <cmath>
#include <unordered_set>

#include "cell_key.h"
#include "ferroclimb/autonomy/climb.h"
#include "ferroclimb/core/errors.h"
#include "ferroclimb/core/plan_transitions.h"
#include "ferroclimb/datasets/scene.h"
#include "ferroclimb/datasets/scene_mesh.h"
#include "ferroclimb/locomotion/crawl_controller.h"
#include "ferroclimb/sim/depth_camera.h"
#include "ferroclimb/sim/sim_world.h"

namespace ferroclimb {
namespace {

/// Every n-th returned pixel's noise-free surface point goes into the map's evaluation
/// (coverage of what the frames saw).
constexpr int kTruthPixelStride = 8;
constexpr double kTruthCell_m = 0.01;

/// The agent in runSimulation's loop: renders the camera from the simulated robot's true pose when
/// the agent takes a frame, hands the agent the estimate's camera pose, and keeps the
/// controller's plan and schedule for the report.
class ClimbObserver : public SimRunObserver {
 public:
  ClimbObserver(const RobotModel& robot, const SceneMesh& mesh, const DepthCamera& camera,
                ClimbAgent& agent, const ClimbOptions& options)
      : robot_(robot), mesh_(mesh), camera_(camera), agent_(agent), options_(options) {
    agent_.setFrameObserver(
        [this](double t, const Cloud& cloud, const FramePerception& p) { keepFrame(t, cloud, p); });
  }

  void afterTick(const SimTruth& truth, const ControllerTelemetry& tel,
                 CrawlController& controller) override {
    controller_ = &controller;
    agent_.tick(truth.time_s, tel, controller);
    if (agent_.wantsFrame(truth.time_s)) {
      const Eigen::Isometry3d T_true = truth.T_world_base * robot_.T_base_camera();
      const Eigen::Isometry3d T_est =
          (options_.state == SimStateSource::kTruth ? truth.T_world_base
                                                    : tel.T_world_base_estimator) *
          robot_.T_base_camera();
      const auto t0 = std::chrono::steady_clock::now();
      const DepthImage image = camera_.render(mesh_, T_true, options_.seed * 1000003ull + frames_,
                                              options_.render_threads);
      render_s_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      ++frames_;
      keepTruth(image, T_true);
      agent_.frame(image.cloud_camera, T_est, truth.time_s);
    }
    if (tel.steps_completed != last_steps_ || tel.mode != last_mode_) {
      schedule_ = controller.schedule().phases();
      plan_ = controller.schedule().plan();
      last_steps_ = tel.steps_completed;
      last_mode_ = tel.mode;
    }
  }
  bool finished() const override { return controller_ != nullptr && agent_.finished(*controller_); }
  bool atGoal() const override {
    return controller_ != nullptr && agent_.goalSegmentWalked(*controller_);
  }
  std::string stopReason() const override { return agent_.stopReason(); }

  const std::vector<GaitPhase>& phases() const { return schedule_; }
  const FootholdPlan& plan() const { return plan_; }
  double render_s() const { return render_s_; }
  const std::vector<Eigen::Vector3d>& observedTruth() const { return observed_truth_; }
  std::vector<ClimbFrame> takeStrip() { return std::move(strip_); }

 private:
  /// Every stride-th frame drawn small; at twice kClimbStripFrames every other one is dropped
  /// and the stride doubles, so the kept frames stay evenly spaced over a climb of any length.
  void keepFrame(double t, const Cloud& cloud, const FramePerception& perception) {
    const int index = agent_frames_++;
    if (index % strip_stride_ != 0) return;
    ClimbFrame f;
    f.t_s = t;
    f.index = index;
    f.planes = static_cast<int>(perception.segmentation.planes.size());
    f.corners = static_cast<int>(perception.segmentation.corners.size());
    f.image = drawSegmentationThumbnail(perception.segmentation, cloud, kStripWidth_px);
    strip_.push_back(std::move(f));
    if (static_cast<int>(strip_.size()) >= 2 * kClimbStripFrames) {
      std::vector<ClimbFrame> every_other;
      for (size_t i = 0; i < strip_.size(); i += 2) every_other.push_back(std::move(strip_[i]));
      strip_.swap(every_other);
      strip_stride_ *= 2;
    }
  }

  static constexpr int kStripWidth_px = 320;
  void keepTruth(const DepthImage& image, const Eigen::Isometry3d& T_world_camera) {
    const CameraInfo& info = camera_.info();
    for (int v = 0; v < image.height; v += kTruthPixelStride) {
      for (int u = 0; u < image.width; u += kTruthPixelStride) {
        // What the camera returned (a dropped pixel was not seen), at its true depth.
        const pcl::PointXYZ& seen = image.cloud_camera.at(u, v);
        const float z = image.trueDepth(u, v);
        if (!std::isfinite(seen.z) || !std::isfinite(z) || z > options_.agent.map.max_range_m)
          continue;
        const Eigen::Vector3d p = T_world_camera * Eigen::Vector3d((u - info.cx) / info.fx * z,
                                                                   (v - info.cy) / info.fy * z, z);
        // One point per cell of half the map's resolution: what was seen, not how often (a long
        // climb's frames would otherwise grow this without bound).
        if (truth_cells_.insert(autonomy_detail::cellKey(p, kTruthCell_m)).second)
          observed_truth_.push_back(p);
      }
    }
  }

  const RobotModel& robot_;
  const SceneMesh& mesh_;
  const DepthCamera& camera_;
  ClimbAgent& agent_;
  const ClimbOptions& options_;
  CrawlController* controller_ = nullptr;
  int frames_ = 0;
  int agent_frames_ = 0;
  int strip_stride_ = 1;
  std::vector<ClimbFrame> strip_;
  double render_s_ = 0.0;
  std::vector<Eigen::Vector3d> observed_truth_;
  std::unordered_set<uint64_t> truth_cells_;
  std::vector<GaitPhase> schedule_;
  FootholdPlan plan_;
  int last_steps_ = -1;
  ControllerMode last_mode_ = ControllerMode::kWalking;
};

}  // namespace

ClimbResult runClimb(const Scene& scene, const RobotModel& robot, const ClimbOptions& options) {
  if (!(options.time_limit_s > 0.0) || !std::isfinite(options.time_limit_s)) {
    throw InputError("climb: --time-limit must be a positive number of seconds");
  }
  if (options.state != SimStateSource::kEstimated && options.state != SimStateSource::kTruth) {
    throw InputError("climb: --state must be estimated or truth");
  }
  const SceneGoal* goal = &runGoal(scene, options.goal);
  const SceneStance& start = scene.stances.front();
  const DepthCamera camera = DepthCamera::load(
      options.camera_config.empty() ? robot.cameraConfigPath() : options.camera_config);
  const SceneMesh mesh(scene);

  // The robot stands in its start stance: a plan without steps, until the agent hands it one.
  FootholdPlan stand;
  PlanStance s0;
  s0.T_world_base.linear() = start.R_world_base.normalized().toRotationMatrix();
  s0.T_world_base.translation() = start.base_position_world;
  for (Leg leg : kAllLegs) {
    Foothold& f = s0.feet[index(leg)];
    f.p_world = (*start.feet_world)[index(leg)];
    f.n_world = s0.T_world_base.linear().col(2);
  }
  stand.stances.push_back(s0);
  stand.T_world_base_final = s0.T_world_base;

  ClimbGoal climb_goal;
  climb_goal.position_world = goal->base_position_world;
  climb_goal.normal_world = goal->base_normal_world;
  climb_goal.tolerance_m = goal->tolerance_m;
  ClimbAgentConfig agent_config = options.agent;
  agent_config.planner.seed = static_cast<unsigned int>(options.seed);
  ClimbAgent agent(robot, agent_config, climb_goal, scene.gravity_world, camera.info());
  ClimbObserver observer(robot, mesh, camera, agent, options);

  SimRunOptions run;
  run.controller = ControllerKind::kMpc;
  run.goal = goal->name;
  run.duration_s = options.time_limit_s;
  run.progress = options.progress;
  run.state = options.state;
  run.sensor_seed = options.seed;
  run.plan = stand;
  run.observer = &observer;

  ClimbResult result;
  result.scene = scene.name;
  result.goal = goal->name;
  result.walk = runSimulation(scene, robot, run);
  const SimRunResult& walk = result.walk;
  result.agent = agent.stats();
  result.agent_latency = agent_config.latency;
  result.agent_fixed_frame_latency_s = agent_config.fixed_frame_latency_s;
  result.agent_fixed_plan_latency_s = agent_config.fixed_plan_latency_s;
  result.executed = observer.plan();
  result.strip = observer.takeStrip();
  result.steps = walk.steps_completed;
  result.render_s = observer.render_s();
  const Eigen::Vector3d p_end =
      walk.samples.empty() ? start.base_position_world : walk.samples.back().p_world_base;
  result.reached_goal =
      !walk.fell && (p_end - goal->base_position_world).norm() <= goal->tolerance_m;
  if (walk.fell) {
    result.status = "fell";
    result.reason = walk.failure;
  } else if (walk.failure.rfind("safe hold", 0) == 0) {
    result.status = "hold";
    result.reason = walk.failure;
  } else if (!agent.stopReason().empty()) {
    result.status = "no_path";
    result.reason = agent.stopReason();
  } else if (walk.goal_reached && result.reached_goal) {
    result.status = "goal";
  } else {
    result.status = "time_limit";
    result.reason = walk.failure.empty() ? "the time limit passed before the goal" : walk.failure;
  }
  result.success = result.status == "goal";

  {
    FootholdPlan walked = result.executed;
    // The steps walked and the one under way when the run ended.
    const int reached = std::min<int>(result.steps + 1, walked.steps.size());
    walked.steps.resize(reached);
    walked.stances.resize(reached + 1);
    walked.T_world_base_final = walked.stances.back().T_world_base;
    result.walked_check = checkPlan(mesh, robot, walked, std::nullopt);
  }
  // Transitions of what was walked, timed by the schedule the controller ran.
  const std::vector<GaitPhase>& phases = observer.phases();
  for (const PlanTransition& tr : planTransitions(result.executed)) {
    if (tr.last_step >= result.steps) break;  // not walked to its end
    ClimbTransition c;
    c.steps = tr.steps();
    c.complete = tr.complete;
    const size_t lift = static_cast<size_t>(2 * tr.first_step + 1);
    const size_t land = static_cast<size_t>(2 * tr.last_step + 1);
    if (land < phases.size()) c.time_s = phases[land].end_s - phases[lift].start_s;
    result.transitions.push_back(c);
  }

  double mpc_s = 0.0;
  for (double ms : walk.mpc_compute_ms) mpc_s += 1e-3 * ms;
  double estimator_s = 0.0;
  for (double us : walk.estimate.update_us) estimator_s += 1e-6 * us;
  result.robot_compute_s = agent.computeSeconds() + mpc_s + estimator_s;
  result.real_time_factor = walk.sim_time_s > 0.0 ? result.robot_compute_s / walk.sim_time_s : 0.0;
  result.sim_compute_s = std::max(0.0, walk.wall_time_s - result.robot_compute_s);

  auto map = std::make_shared<SurfaceMap>(agent.takeMap());
  result.map_accuracy = evaluateSurfaceAccuracy(map->allSurfaceVoxels(), map->resolution(), mesh,
                                                observer.observedTruth());
  result.map = map;
  return result;
}

}  // namespace ferroclimb

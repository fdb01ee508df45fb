#include "ferroclimb/autonomy/climb_agent.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <unordered_set>

#include "cell_key.h"
#include "ferroclimb/closed_loop/sim_run.h"
#include "ferroclimb/core/errors.h"
#include "ferroclimb/core/thread_cpu_time.h"
#include "ferroclimb/locomotion/crawl_controller.h"

namespace ferroclimb {
namespace {

/// The oriented box around a capsule from a to b of radius r, grown by `margin` (world).
void capsuleBox(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double r, double margin,
                Eigen::Isometry3d* T, Eigen::Vector3d* size) {
  const Eigen::Vector3d axis = b - a;
  const double length = axis.norm();
  *T = Eigen::Isometry3d::Identity();
  T->translation() = 0.5 * (a + b);
  if (length > 1e-9) {
    T->linear() = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), axis / length)
                      .toRotationMatrix();
  }
  const double w = 2.0 * (r + margin);
  *size = Eigen::Vector3d(w, w, length + w);
}

}  // namespace

const char* toString(AgentLatency latency) {
  return latency == AgentLatency::kFixed ? "fixed" : "measured";
}

struct ClimbAgent::Impl {
  Impl(const RobotModel& r, const ClimbAgentConfig& c, const ClimbGoal& g,
       const Eigen::Vector3d& gravity_world, const CameraInfo& cam)
      : robot(r),
        config(c),
        goal(g),
        gravity(gravity_world),
        camera(cam),
        perceiver(c.perception, r.adhesion()),
        map(c.map) {
    goal.normal_world.normalize();
  }

  const RobotModel& robot;
  ClimbAgentConfig config;
  ClimbGoal goal;
  Eigen::Vector3d gravity;
  CameraInfo camera;
  FramePerceiver perceiver;
  SurfaceMap map;
  ClimbAgentStats stats;
  double compute_s = 0.0;

  double busy_until_s = -std::numeric_limits<double>::infinity();
  double last_frame_s = -std::numeric_limits<double>::infinity();
  int frames_since_plan = 0;
  int failed_plans = 0;
  bool support_done = false;
  /// The estimate of the last tick (the robot's volume, the body for targets).
  Eigen::Isometry3d T_world_base = Eigen::Isometry3d::Identity();
  std::array<Eigen::Vector3d, kNumLegs> q_legs{};
  bool have_estimate = false;

  // The plan under way to the controller.
  bool pending = false;
  FootholdPlan segment;
  int pending_at = -1;
  double ready_s = 0.0;
  bool pending_to_goal_end = false;
  size_t pending_record = 0;
  int planned_from = -1;  ///< stance of the controller's plan the pending/handed plan starts at
  bool goal_segment_handed = false;
  int hand_overs = 0;
  // Looking (a failed plan while standing): the body tilts nose-up to see farther, frames are
  // taken, it tilts back. kNone, tilting, looking, returning.
  enum class Look { kNone, kTilting, kLooking, kReturning } look = Look::kNone;
  int looked_from = -1;  ///< the stance a look was made from (one look per stance)
  Eigen::Isometry3d look_from_pose = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d look_pose = Eigen::Isometry3d::Identity();
  std::string stop;
  ClimbAgent::FrameObserver frame_observer;
  // The planning job under way (its plan and its look are one job): started at, CPU so far.
  double job_start_s = 0.0;
  double job_cpu_s = 0.0;

  /// When a job that started at t and took `cpu` seconds delivers (the worker is busy until
  /// then).
  double delivery(double t, double cpu, bool frame) const {
    if (config.latency == AgentLatency::kMeasured) return t + cpu;
    return t + (frame ? config.fixed_frame_latency_s : config.fixed_plan_latency_s);
  }

  void markRobotFree() {
    if (!have_estimate) return;
    const double m = config.self_margin_m;
    // The body as the planner tests it (grown by its clearance), and a margin for the estimate.
    map.markFree(T_world_base,
                 robot.bodySize_m() +
                     Eigen::Vector3d::Constant(2.0 * (config.planner.body_clearance_m + m)));
    for (Leg leg : kAllLegs) {
      for (const LegCollisionShape& s : robot.leg(leg).collisionShapes_base(q_legs[index(leg)])) {
        Eigen::Isometry3d T;
        Eigen::Vector3d size;
        capsuleBox(T_world_base * s.a, T_world_base * s.b, s.radius_m, m, &T, &size);
        map.markFree(T, size);
      }
    }
  }

  /// The contact-known surface under the start stance, at the 10th percentile of the quality the
  /// frames give that plane within a metre (nothing until they give any).
  void insertSupport(const PlanStance& stance) {
    std::vector<Eigen::Vector3d> feet;
    Eigen::Vector3d n = Eigen::Vector3d::Zero();
    for (const Foothold& f : stance.feet) {
      feet.push_back(f.p_world);
      n += f.n_world.normalized();
    }
    n.normalize();
    Eigen::Vector3d p0 = Eigen::Vector3d::Zero();
    for (const Eigen::Vector3d& f : feet) p0 += f / 4.0;
    const Eigen::AlignedBox3d near(p0 - Eigen::Vector3d::Constant(1.0),
                                   p0 + Eigen::Vector3d::Constant(1.0));
    std::vector<double> qualities;
    for (const SurfaceVoxel& v : map.surfaceVoxels(near)) {
      if (!v.hasNormal() || v.plane_id < 0 || v.n_world.dot(n) < std::cos(10.0 * M_PI / 180.0))
        continue;
      if (std::abs(n.dot(v.surface_point_world - p0)) > 0.02) continue;
      qualities.push_back(v.quality);
    }
    if (qualities.size() < 10) return;
    const double q = percentile(std::move(qualities), 0.1);
    stats.support_voxels =
        map.integrateSupport(feet, n, q, config.support_margin_m, robot.nominalHeight_m());
    support_done = true;
  }

  bool goalSeen() const {
    const double h = robot.nominalHeight_m();
    const Eigen::Vector3d foot_plane = goal.position_world - h * goal.normal_world;
    const double r = config.goal_seen_radius_m;
    int seen = 0;
    for (const SurfaceVoxel& v :
         map.surfaceVoxels(Eigen::AlignedBox3d(foot_plane - Eigen::Vector3d::Constant(r),
                                               foot_plane + Eigen::Vector3d::Constant(r)),
                           config.planner.min_quality)) {
      if (!v.hasNormal() || v.n_world.dot(goal.normal_world) < std::cos(30.0 * M_PI / 180.0))
        continue;
      if ((v.surface_point_world - foot_plane).norm() <= r) ++seen;
    }
    return seen >= config.goal_seen_voxels;
  }

  /// Intermediate body targets: over seen adhesive surface within the horizon, nearest to the
  /// goal first, at least target_spacing_m apart, each a valid body state of the planner's (the
  /// body free, every leg's workspace on surface) heading for the goal; `normals` gets the body
  /// normal there (the planner's normal field, which turns near a corner).
  std::vector<Eigen::Vector3d> intermediateTargets(const FootholdPlanner& planner,
                                                   const Eigen::Vector3d& p_body,
                                                   std::vector<Eigen::Vector3d>* normals) const {
    const double h = robot.nominalHeight_m();
    const double r = config.horizon_m;
    const double now_to_goal = (goal.position_world - p_body).norm();
    struct Candidate {
      double to_goal;
      Eigen::Vector3d body;
    };
    std::vector<Candidate> candidates;
    // Body positions over seen surface at the nominal height and farther off it (near a corner
    // the body stands tilted between the two surfaces, farther from each), one per 3 cm cell.
    std::unordered_set<uint64_t> cells;
    for (const SurfaceVoxel& v :
         map.surfaceVoxels(Eigen::AlignedBox3d(p_body - Eigen::Vector3d::Constant(r),
                                               p_body + Eigen::Vector3d::Constant(r)),
                           config.planner.min_quality)) {
      if (!v.hasNormal() || v.plane_id < 0) continue;
      // Its free side faces the robot (not the far face of a plate).
      if (v.n_world.dot(p_body - v.surface_point_world) <= 0.0) continue;
      for (double standoff : {h, 1.5 * h, 2.0 * h}) {
        const Eigen::Vector3d body = v.surface_point_world + standoff * v.n_world;
        if ((body - p_body).norm() > r) continue;
        const double to_goal = (goal.position_world - body).norm();
        if (to_goal > now_to_goal - config.min_progress_m) continue;
        if (!cells.insert(autonomy_detail::cellKey(body, 0.03)).second) continue;
        candidates.push_back({to_goal, body});
      }
    }
    std::sort(candidates.begin(), candidates.end(),
              [](const Candidate& a, const Candidate& b) { return a.to_goal < b.to_goal; });
    // Checked nearest to the goal first, but spread over the whole list when it is longer than
    // the checks allow (the nearest ones often lie deep in what the legs cannot reach yet).
    if (static_cast<int>(candidates.size()) > config.max_target_checks) {
      std::vector<Candidate> spread;
      const double stride = static_cast<double>(candidates.size()) / config.max_target_checks;
      for (int i = 0; i < config.max_target_checks; ++i)
        spread.push_back(candidates[static_cast<size_t>(i * stride)]);
      candidates.swap(spread);
    }
    std::vector<Eigen::Vector3d> out, checked;
    const double check_spacing = 0.5 * config.target_spacing_m;
    for (const Candidate& c : candidates) {
      bool spaced = true;
      for (const Eigen::Vector3d& o : out)
        spaced = spaced && (o - c.body).norm() >= config.target_spacing_m;
      for (const Eigen::Vector3d& o : checked)
        spaced = spaced && (o - c.body).norm() >= check_spacing;
      if (!spaced) continue;
      checked.push_back(c.body);
      // Heading for the goal: ψ that turns the reference heading's x axis onto the way there.
      const std::optional<Eigen::Isometry3d> T0 = planner.bodyPose(c.body, 0.0);
      if (!T0) continue;
      const Eigen::Vector3d z = T0->linear().col(2);
      Eigen::Vector3d way = goal.position_world - c.body;
      way -= z.dot(way) * z;
      const Eigen::Vector3d x0 = T0->linear().col(0);
      const double psi = way.norm() > 1e-6 ? std::atan2(x0.cross(way).dot(z), x0.dot(way)) : 0.0;
      if (!planner.bodyStateProblem(c.body, psi).empty()) continue;
      out.push_back(c.body);
      normals->push_back(z);
      if (static_cast<int>(out.size()) >= config.targets_per_plan) break;
    }
    return out;
  }

  /// The feet's quality and surface from the map (frames since the plan that chose them).
  void refreshFeet(PlanStance* stance) const {
    const double radius = 2.0 * map.resolution();
    for (Foothold& f : stance->feet) {
      const std::optional<SurfaceVoxel> v = map.nearestSurface(f.p_world, radius);
      if (!v || !v->hasNormal() || v->n_world.dot(f.n_world.normalized()) < std::cos(0.5)) {
        continue;
      }
      f.quality = v->quality;
      f.surface_id = map.resolvePlaneId(v->plane_id);
    }
  }

  void plan(double t, const ControllerTelemetry& tel, const CrawlController& controller) {
    const double cpu0 = threadCpu_s();
    const FootholdPlan& current = controller.schedule().plan();
    const int from = static_cast<int>(current.stances.size()) - 1;
    markRobotFree();
    if (!support_done) insertSupport(current.stances.front());
    PlanRequest request;
    request.start = current.stances.back();
    if (tel.mode == ControllerMode::kFinished) {
      request.start.T_world_base = controller.schedule().body(t).T_world_base;
    }
    refreshFeet(&request.start);
    request.gravity_world = gravity;
    ClimbPlanRecord record;
    record.t_s = t;
    record.from_stance = from;
    std::vector<Eigen::Vector3d> targets, normals;
    // The goal once its surface is seen; intermediate targets after it (and alone before): the
    // goal's surface may be seen before the space its body needs is.
    const bool goal_seen = goalSeen();
    if (goal_seen) {
      targets.push_back(goal.position_world);
      normals.push_back(goal.normal_world);
    }
    FootholdPlanner planner(robot, map, config.planner);
    for (const Eigen::Vector3d& t :
         intermediateTargets(planner, request.start.T_world_base.translation(), &normals))
      targets.push_back(t);
    PlanResult found;
    bool ok = false;
    // The best partial sequence of a plan that did not reach its target (the planner checked
    // every step of it): walked when nothing reaches a target, as far as a segment goes.
    PlanResult partial;
    for (size_t i = 0; i < targets.size() && !ok; ++i) {
      request.goal_position_world = targets[i];
      request.goal_normal_world = normals[i];
      const bool to_goal = goal_seen && i == 0;
      request.goal_tolerance_m = to_goal ? goal.tolerance_m : 0.1;
      PlanResult result = planner.plan(request);
      record.to_goal = to_goal;
      ++record.targets_tried;
      if (result.wall_clock_guard) ++record.wall_clock_stops;
      record.status = toString(result.status);
      record.message = result.message;
      if (result.status == PlanStatus::kFound) {
        found = std::move(result);
        ok = true;
      } else if ((result.status == PlanStatus::kNoPath || result.status == PlanStatus::kTimeout) &&
                 result.plan.consistencyError().empty() &&
                 result.plan.steps.size() > partial.plan.steps.size()) {
        partial = std::move(result);
      }
    }
    if (!ok && static_cast<int>(partial.plan.steps.size()) >= config.min_partial_steps) {
      found = std::move(partial);
      record.to_goal = false;
      record.partial = true;
      ok = true;
    }
    if (targets.empty()) record.status = "no_target";
    if (ok) {
      FootholdPlan& p = found.plan;
      record.steps = static_cast<int>(p.steps.size());
      const int whole_limit = config.segment_steps + 2;
      pending_to_goal_end = record.to_goal && !record.partial && record.steps <= whole_limit;
      if (!pending_to_goal_end) {
        const int keep = std::min<int>(config.segment_steps, p.steps.size());
        p.steps.resize(keep);
        p.stances.resize(keep + 1);
        p.T_world_base_final = p.stances.back().T_world_base;
      }
      segment = p;
      pending = segment.steps.size() > 0 || pending_to_goal_end;
      pending_at = from;
      planned_from = pending ? from : -1;
      if (!pending) record.status = "no_step";
    }
    if (pending) {
      failed_plans = 0;
    } else if (tel.mode == ControllerMode::kFinished) {
      // Only a robot that stands counts its failed plans (walking, it sees more on the way).
      ++failed_plans;
      if (failed_plans >= config.max_failed_plans) {
        stop = "no_path: " + std::to_string(failed_plans) +
               " plans in a row found no way on (last: " + record.status +
               (record.message.empty() ? "" : ": " + record.message) + ")";
      }
    }
    const double cpu = threadCpu_s() - cpu0;
    compute_s += cpu;
    record.cpu_ms = 1e3 * cpu;
    stats.planning_ms.push_back(record.cpu_ms);
    stats.plans.push_back(record);
    pending_record = stats.plans.size() - 1;
    job_start_s = t;
    job_cpu_s = cpu;
    busy_until_s = delivery(t, cpu, false);
    ready_s = busy_until_s;
    frames_since_plan = 0;
  }

  /// A plan without steps whose final shift takes the body from `from` to `to` over the current
  /// last stance's feet.
  FootholdPlan standingShift(const PlanStance& stance, const Eigen::Isometry3d& from,
                             const Eigen::Isometry3d& to) const {
    FootholdPlan p;
    PlanStance s = stance;
    s.T_world_base = from;
    p.stances.push_back(s);
    p.T_world_base_final = to;
    return p;
  }

  /// The body tilted nose-up (about its lateral axis, raised a little) so that the camera looks
  /// farther along and off the surface, as far as every leg still reaches its foot within its
  /// planning limits and the body stays free; nullopt if no tilt is.
  std::optional<Eigen::Isometry3d> lookPose(const PlanStance& stance,
                                            const Eigen::Isometry3d& T0) const {
    const FootholdPlanner planner(robot, map, config.planner);
    for (double tilt : config.look_tilts_rad) {
      Eigen::Isometry3d T = T0;
      T.linear() =
          T0.linear() * Eigen::AngleAxisd(-tilt, Eigen::Vector3d::UnitY()).toRotationMatrix();
      T.translation() += config.look_raise_m * T0.linear().col(2);
      bool ok = map.boxFree(
          T, robot.bodySize_m() + Eigen::Vector3d::Constant(2.0 * config.planner.body_clearance_m));
      const Eigen::Isometry3d T_base_world = T.inverse();
      for (Leg leg : kAllLegs) {
        const Foothold& f = stance.feet[index(leg)];
        const IkResult ik =
            robot.leg(leg).inverseFoot(T_base_world * f.p_world, T_base_world.linear() * f.n_world);
        ok = ok && ik.status == IkStatus::kOk && robot.leg(leg).withinPlanningLimits(ik.q);
      }
      // The legs and the body clear of what the map holds (and of the seen planes' continuations),
      // as a stance of the plan is.
      PlanStance tilted = stance;
      tilted.T_world_base = T;
      ok = ok && planner.stanceProblem(tilted, gravity).empty();
      if (ok) return T;
    }
    return std::nullopt;
  }

  /// Drives a look: started when a plan failed while standing, ended standing where it began.
  /// Returns true while it runs (no planning meanwhile).
  bool stepLook(const ControllerTelemetry& tel, CrawlController& controller) {
    const bool standing = tel.mode == ControllerMode::kFinished;
    const FootholdPlan& current = controller.schedule().plan();
    switch (look) {
      case Look::kNone:
        return false;
      case Look::kTilting:
        if (standing) {
          look = Look::kLooking;
          frames_since_plan = 0;
        }
        return true;
      case Look::kLooking:
        if (frames_since_plan < std::max(1, config.look_frames)) return true;
        if (controller
                .replacePlan(standingShift(current.stances.back(), look_pose, look_from_pose),
                             static_cast<int>(current.stances.size()) - 1)
                .empty()) {
          look = Look::kReturning;
        }
        return true;
      case Look::kReturning:
        if (!standing) return true;
        look = Look::kNone;
        return false;
    }
    return false;
  }

  void startLook(double t, CrawlController& controller) {
    const FootholdPlan& current = controller.schedule().plan();
    const int last = static_cast<int>(current.stances.size()) - 1;
    if (looked_from == last) return;
    looked_from = last;
    const Eigen::Isometry3d T0 = controller.schedule().body(t).T_world_base;
    // Choosing the look pose is a job of the worker too: it takes its CPU time after the plan's.
    const double cpu0 = threadCpu_s();
    const std::optional<Eigen::Isometry3d> T = lookPose(current.stances.back(), T0);
    const double cpu = threadCpu_s() - cpu0;
    compute_s += cpu;
    stats.planning_ms.back() += 1e3 * cpu;
    stats.plans.back().cpu_ms += 1e3 * cpu;
    job_cpu_s += cpu;
    busy_until_s = delivery(job_start_s, job_cpu_s, false);
    if (!T) return;
    if (!controller.replacePlan(standingShift(current.stances.back(), T0, *T), last).empty())
      return;
    look_from_pose = T0;
    look_pose = *T;
    look = Look::kTilting;
    ++stats.looks;
    --failed_plans;  // the plan that found nothing is tried again after the look
  }

  void handOver(double t, CrawlController& controller) {
    const std::string why = controller.replacePlan(segment, pending_at);
    if (!why.empty()) return;  // the final shift still moves: the next tick
    pending = false;
    ClimbPlanRecord& record = stats.plans[pending_record];
    record.handed_over = static_cast<int>(segment.steps.size());
    record.handed_over_s = t;
    if (++hand_overs > 1) ++stats.replans;
    if (pending_to_goal_end) {
      goal_segment_handed = true;
    }
  }
};

ClimbAgent::ClimbAgent(const RobotModel& robot, const ClimbAgentConfig& config,
                       const ClimbGoal& goal, const Eigen::Vector3d& gravity_world,
                       const CameraInfo& camera)
    : impl_(std::make_unique<Impl>(robot, config, goal, gravity_world, camera)) {
  if (!(config.frame_period_s > 0.0) || config.look_frames < 0 || config.segment_steps < 1 ||
      config.replan_steps_left < 0 || !(config.horizon_m > 0.0) || config.max_failed_plans < 1 ||
      config.targets_per_plan < 1 || config.max_target_checks < 1 || config.min_partial_steps < 1 ||
      !(config.fixed_frame_latency_s > 0.0) || !(config.fixed_plan_latency_s > 0.0) ||
      !std::isfinite(config.fixed_frame_latency_s) || !std::isfinite(config.fixed_plan_latency_s)) {
    throw InputError("climb: the agent's periods, counts and horizon must be positive");
  }
}
ClimbAgent::~ClimbAgent() = default;

void ClimbAgent::setFrameObserver(FrameObserver observer) {
  impl_->frame_observer = std::move(observer);
}

bool ClimbAgent::wantsFrame(double t_s) const {
  const Impl& d = *impl_;
  return d.stop.empty() && t_s >= d.busy_until_s &&
         t_s - d.last_frame_s >= d.config.frame_period_s - 1e-9;
}

void ClimbAgent::frame(const Cloud& cloud_camera, const Eigen::Isometry3d& T_world_camera,
                       double t_s) {
  Impl& d = *impl_;
  const double cpu0 = threadCpu_s();
  const FramePerception perception = d.perceiver.perceive(cloud_camera);
  const double cpu1 = threadCpu_s();
  std::vector<double> quality(perception.segmentation.planes.size(), 0.0);
  for (size_t p = 0; p < perception.quality.size() && p < quality.size(); ++p)
    quality[p] = std::clamp(perception.quality[p].adhesion, 0.0, 1.0);
  d.map.integrate(cloud_camera, T_world_camera, perception.segmentation, quality, d.camera);
  d.markRobotFree();
  const double cpu2 = threadCpu_s();
  d.stats.perception_ms.push_back(1e3 * (cpu1 - cpu0));
  d.stats.mapping_ms.push_back(1e3 * (cpu2 - cpu1));
  d.compute_s += cpu2 - cpu0;
  ++d.stats.frames;
  ++d.frames_since_plan;
  d.last_frame_s = t_s;
  d.busy_until_s = d.delivery(t_s, cpu2 - cpu0, true);
  if (d.config.latency == AgentLatency::kFixed && cpu2 - cpu0 > d.config.fixed_frame_latency_s)
    ++d.stats.late_frames;
  if (d.frame_observer) d.frame_observer(t_s, cloud_camera, perception);
}

void ClimbAgent::tick(double t_s, const ControllerTelemetry& tel, CrawlController& controller) {
  Impl& d = *impl_;
  d.T_world_base = tel.estimate.T_world_base;
  d.q_legs = tel.estimate.q_legs;
  d.have_estimate = true;
  if (tel.mode == ControllerMode::kHolding || !d.stop.empty()) return;
  if (d.pending && t_s >= d.ready_s) d.handOver(t_s, controller);
  if (d.pending || d.goal_segment_handed || t_s < d.busy_until_s) return;
  if (d.stepLook(tel, controller)) return;
  const int last = static_cast<int>(controller.schedule().plan().stances.size()) - 1;
  const bool standing = tel.mode == ControllerMode::kFinished;
  const int left = last - tel.steps_completed;
  const bool due = d.planned_from != last && (standing || left <= d.config.replan_steps_left) &&
                   d.stats.frames >= d.config.look_frames && d.frames_since_plan >= 1;
  if (!due) return;
  d.plan(t_s, tel, controller);
  // Nothing to walk and standing: look farther before trying again.
  if (!d.pending && d.stop.empty() && standing) d.startLook(t_s, controller);
  // The job (the plan and its look) is done: did it take longer than its fixed time?
  if (d.config.latency == AgentLatency::kFixed && d.job_cpu_s > d.config.fixed_plan_latency_s)
    ++d.stats.late_plans;
}

bool ClimbAgent::goalSegmentWalked(const CrawlController& controller) const {
  const Impl& d = *impl_;
  return d.goal_segment_handed && controller.telemetry().mode == ControllerMode::kFinished;
}

bool ClimbAgent::finished(const CrawlController& controller) const {
  return goalSegmentWalked(controller) || !impl_->stop.empty();
}

const std::string& ClimbAgent::stopReason() const { return impl_->stop; }
const SurfaceMap& ClimbAgent::map() const { return impl_->map; }
SurfaceMap ClimbAgent::takeMap() { return std::move(impl_->map); }
const ClimbAgentStats& ClimbAgent::stats() const { return impl_->stats; }
double ClimbAgent::computeSeconds() const { return impl_->compute_s; }

}  // namespace ferroclimb

#include "ferroclimb/closed_loop/sim_run.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>

#include "ferroclimb/core/errors.h"
#include "ferroclimb/core/robot_model.h"
#include "ferroclimb/datasets/scene.h"
#include "ferroclimb/datasets/scene_mesh.h"
#include "ferroclimb/locomotion/crawl_controller.h"
#include "ferroclimb/locomotion/crawl_generator.h"
#include "ferroclimb/sim/sim_world.h"
#include "path_length.h"

namespace ferroclimb {
namespace {

/// The body's path: low-passed with this time constant (its tremble on the joint PIDs is gone, a
/// step's motion over 0.3–0.6 s is kept), in chords of at least this length.
constexpr double kPathSmoothing_s = 0.05;
constexpr double kPathResolution_m = 0.001;

}  // namespace

const SceneGoal& runGoal(const Scene& scene, const std::string& goal_name) {
  if (scene.stances.empty()) throw InputError(scene.source_file + ": the scene has no stance");
  if (scene.goals.empty())
    throw InputError(scene.source_file + ": the scene has no goal to walk to");
  const SceneGoal* goal = goal_name.empty() ? &scene.goals.front() : scene.findGoal(goal_name);
  if (goal == nullptr) throw InputError(scene.source_file + ": no goal named '" + goal_name + "'");
  // No body reaches a goal inside a solid: the scene is wrong, not the run.
  if (SceneMesh(scene).inside(goal->base_position_world)) {
    throw InputError(scene.source_file + ": goal '" + goal->name + "' lies inside a solid");
  }
  const SceneStance& start = scene.stances.front();
  if (!start.feet_world) {
    throw InputError(scene.source_file + ": stance '" + start.name +
                     "' has no feet; a run starts standing on given footholds");
  }
  return *goal;
}

SimRunResult runSimulation(const Scene& scene, const RobotModel& robot,
                           const SimRunOptions& options) {
  if (!(options.duration_s > 0.0) || !std::isfinite(options.duration_s)) {
    throw InputError("sim: --duration must be a positive number of seconds");
  }
  if (!(options.payload_kg >= 0.0) || !std::isfinite(options.payload_kg)) {
    throw InputError("sim: --payload-kg must be >= 0");
  }
  if (!(options.speed_m_s >= 0.0) || !std::isfinite(options.speed_m_s)) {
    throw InputError("sim: --speed must be >= 0 (0: as fast as the controller sustains)");
  }
  if (options.mpc_latency == SimLatency::kFixed &&
      (!(options.mpc_fixed_latency_s > 0.0) || !std::isfinite(options.mpc_fixed_latency_s))) {
    throw InputError("sim: --latency fixed:MS needs a positive number of milliseconds");
  }
  const SceneGoal* goal = &runGoal(scene, options.goal);
  const SceneStance& start = scene.stances.front();

  // The crawl and its timing. A speed limit stretches the four-feet phases so that the body's mean
  // speed over a cycle is at most that speed.
  CrawlConfig crawl;
  GaitConfig gait = GaitConfig::forMagnet(robot.magnet());
  if (options.controller == ControllerKind::kIk) {
    // The IK baseline has no force control: its stance legs fight each other at touchdowns and
    // faster steps, so it walks the gait the published baseline was compared with (shorter
    // strides, slower swings) instead of the MPC's.
    crawl.stride_m = 0.24;
    crawl.ground_stride_m = 0.24;
    gait.swing_duration_s = 0.5;
    gait.swing_duration_ground_s = 0.4;
    gait.max_body_speed_m_s = 0.25;
  }
  if (options.speed_m_s > 0.0) {
    const double ground_step_s = crawl.ground_stride_m / (4.0 * options.speed_m_s);
    const double step_s = crawl.stride_m / (4.0 * options.speed_m_s);
    gait.four_feet_ground_s =
        std::max(gait.four_feet_ground_s, ground_step_s - gait.swing_duration_ground_s);
    gait.four_feet_climbing_s = std::max(gait.four_feet_climbing_s, step_s - gait.swing_duration_s);
  }
  Eigen::Isometry3d T_start = Eigen::Isometry3d::Identity();
  T_start.linear() = start.R_world_base.normalized().toRotationMatrix();
  T_start.translation() = start.base_position_world;
  FootholdPlan plan;
  if (options.plan) {
    plan = *options.plan;
    const std::string inconsistent = plan.consistencyError();
    if (!inconsistent.empty()) throw InputError("sim: the plan is inconsistent: " + inconsistent);
    const PlanStance& s0 = plan.stances.front();
    bool same_start = (s0.T_world_base.translation() - T_start.translation()).norm() < 0.01;
    for (Leg leg : kAllLegs) {
      same_start = same_start &&
                   (s0.feet[index(leg)].p_world - (*start.feet_world)[index(leg)]).norm() < 0.01;
    }
    if (!same_start) {
      throw InputError("sim: the plan does not start at stance '" + start.name + "' of " +
                       scene.source_file);
    }
    // Joint angles of every stance: the plan's own (the branch the planner checked), where they
    // stand on the stance's foothold; else (a plan file written without them) the leg IK.
    for (size_t k = 0; k < plan.stances.size(); ++k) {
      PlanStance& s = plan.stances[k];
      const Eigen::Isometry3d T_base_world = s.T_world_base.inverse();
      for (Leg leg : kAllLegs) {
        const Foothold& f = s.feet[index(leg)];
        const Eigen::Vector3d n_base = T_base_world.linear() * f.n_world;
        const LegKinematics& kin = robot.leg(leg);
        const Eigen::Vector3d& q_plan = s.q[index(leg)];
        const Eigen::Vector3d ankle =
            T_base_world * f.p_world + kin.geometry().foot_length_m * n_base.normalized();
        if (q_plan.allFinite() && kin.withinLimits(q_plan) &&
            (kin.ankle_base(q_plan) - ankle).norm() < 1e-3) {
          continue;
        }
        const IkResult ik = kin.inverseFoot(T_base_world * f.p_world, n_base);
        if (ik.status != IkStatus::kOk) {
          throw InputError("sim: plan stance " + std::to_string(k) + ": leg " + toString(leg) +
                           " cannot reach its foothold (" + toString(ik.status) + ")");
        }
        s.q[index(leg)] = ik.q;
      }
    }
  } else {
    plan = generateCrawl(robot, T_start, *start.feet_world, goal->base_position_world,
                         scene.gravity_world, crawl);
  }

  SimConfig sim_config;
  sim_config.payload_kg = options.payload_kg;
  sim_config.robot_sensors = options.robot_sensors;
  sim_config.seed = options.sensor_seed;
  SimWorld world(scene, robot, sim_config);
  world.reset(start);

  CrawlControllerConfig cc;
  cc.source =
      options.controller == ControllerKind::kMpc ? JointTargetSource::kMpc : JointTargetSource::kIk;
  cc.gait = gait;
  // Simulated time: a solve's result is applied after its latency, with the robot's time guard.
  cc.mpc_latency =
      options.mpc_latency == SimLatency::kFixed ? MpcLatency::kFixed : MpcLatency::kMeasuredCpu;
  cc.mpc_fixed_latency_s = options.mpc_fixed_latency_s;
  cc.payload_kg = options.payload_kg;
  cc.state_source = options.state == SimStateSource::kLegs ? BaseStateSource::kLegOdometry
                                                           : BaseStateSource::kEkf;
  cc.ekf = BaseEkfConfig::fromRobot(robot);
  cc.ekf->use_surfaces = options.estimator_surfaces;
  if (options.slip_threshold_m) {
    if (!(*options.slip_threshold_m > 0.0))
      throw InputError("sim: the slip threshold must be a positive distance");
    cc.slip_threshold_m = *options.slip_threshold_m;
  }
  cc.payload_position_base = sim_config.payload_position_base;
  CrawlController controller(robot, plan, cc, scene.gravity_world);

  SimRunResult result;
  result.scene = scene.name;
  result.state = options.state;
  result.robot_sensors = options.robot_sensors;
  result.controller = options.controller;
  result.payload_kg = options.payload_kg;
  result.gravity_world = scene.gravity_world;
  result.mpc_latency = options.mpc_latency;
  result.mpc_fixed_latency_ms =
      options.mpc_latency == SimLatency::kFixed ? 1e3 * options.mpc_fixed_latency_s : 0.0;
  result.mpc_time_limit_ms = 1e3 * cc.mpc_time_limit_s;
  const double max_speed_rad_s = robot.actuator().max_speed_rad_s;
  const double peak_torque_Nm = robot.actuator().peak_torque_Nm;

  HardwareInterface& hardware = world.hardware();
  RobotMeasurement measurement;
  RobotCommand command;
  HardwareStatus status = hardware.read(&measurement);
  controller.start(measurement);

  const Eigen::Vector3d p_start = world.truth().T_world_base.translation();
  const double start_to_goal_m = (goal->base_position_world - p_start).norm();
  PathLength path(p_start, kPathSmoothing_s, kPathResolution_m);

  const auto wall_start = std::chrono::steady_clock::now();
  double next_record = 0.0, next_progress = 1.0;
  double err_sq_sum = 0.0;
  int err_count = 0;
  const double tick = cc.tick_period_s;
  auto record = [&](const SimTruth& truth, const ControllerTelemetry& tel) {
    SimSample s;
    s.t_s = truth.time_s;
    s.p_world_base = truth.T_world_base.translation();
    s.p_world_base_ref = tel.reference.T_world_base.translation();
    s.p_world_base_est = tel.T_world_base_estimator.translation();
    s.q_world_base_est = Eigen::Quaterniond(tel.T_world_base_estimator.linear());
    s.support_normal_world = tel.support_normal_world;
    s.q_world_base = Eigen::Quaterniond(truth.T_world_base.linear());
    for (int i = 0; i < kNumJoints; ++i) {
      s.tau_Nm[i] = truth.tau[i];
      s.q_rad[i] = truth.q[i];
      s.dq_rad_s[i] = truth.dq[i];
    }
    for (Leg leg : kAllLegs) {
      const FootTruth& f = truth.feet[index(leg)];
      FootSample& fs = s.feet[index(leg)];
      fs.p_world_foot = f.p_world_foot;
      fs.contact = f.in_contact;
      fs.planned_stance = tel.stance[index(leg)];
      const Eigen::Vector3d nf = f.n_world;
      fs.normal_N = f.in_contact ? f.f_world_contact.dot(nf) : 0.0;
      fs.tangential_N = f.tangential_N;
      fs.capacity_N = f.adhesion_capacity_N;
      fs.pad_tilt_rad = f.pad_tilt_rad;
      fs.friction_coefficient = robot.magnet().friction_coefficient();
    }
    result.samples.push_back(s);
  };

  // The estimator's errors, every tick (against the state the tick read).
  double est_p_sq = 0.0, est_r_sq = 0.0;
  long est_count = 0;
  EstimateErrors& est = result.estimate;
  const auto trackEstimate = [&](const SimTruth& now, const ControllerTelemetry& tel) {
    const Eigen::Isometry3d& T_est = tel.T_world_base_estimator;
    const Eigen::Vector3d e = now.T_world_base.translation() - T_est.translation();
    // The rotation error in world axes: R_true = Exp(φ) R_est.
    const Eigen::AngleAxisd aa(now.T_world_base.linear() * T_est.linear().transpose());
    const Eigen::Vector3d phi = aa.angle() * aa.axis();
    const Eigen::Vector3d& n = tel.support_normal_world;
    const double deg = 180.0 / 3.14159265358979323846;
    est.position_error_final_m = e.norm();
    est.position_error_max_m = std::max(est.position_error_max_m, e.norm());
    est.orientation_error_final_deg = phi.norm() * deg;
    est.orientation_error_max_deg = std::max(est.orientation_error_max_deg, phi.norm() * deg);
    est.normal_error_max_m = std::max(est.normal_error_max_m, std::abs(n.dot(e)));
    est.tilt_error_max_deg = std::max(est.tilt_error_max_deg, (phi - n.dot(phi) * n).norm() * deg);
    est.heading_error_final_deg = n.dot(phi) * deg;
    est.yaw_error_final_deg = -result.gravity_world.normalized().dot(phi) * deg;
    est_p_sq += e.squaredNorm();
    est_r_sq += phi.squaredNorm() * deg * deg;
    ++est_count;
    est.slips_rejected = tel.estimator_slips;
    est.gate_refusals = tel.estimator_gate_refusals;
    est.force_refusals = tel.estimator_force_refusals;
    est.update_us.push_back(tel.estimator_update_us);
  };

  bool hold_reported = false;
  double hold_since = -1.0;
  SimTruth truth = world.truth();  // of the state the next tick reads
  while (world.time_s() < options.duration_s - 1e-9) {
    status = hardware.read(&measurement);
    BaseEstimate truth_state;
    const bool use_truth = options.state == SimStateSource::kTruth;
    if (use_truth) {
      truth_state.T_world_base = truth.T_world_base;
      truth_state.v_world_base = truth.v_world_base;
      truth_state.w_base = truth.T_world_base.linear().transpose() * truth.w_world_base;
    }
    const ControllerTelemetry& tel =
        controller.update(measurement, status, &command, use_truth ? &truth_state : nullptr);
    hardware.write(command);
    if (options.observer != nullptr) options.observer->afterTick(truth, tel, controller);
    trackEstimate(truth, tel);
    if (tel.mpc_solved_this_tick) {
      result.mpc_solve_ms.push_back(tel.mpc_solve_ms);
      result.mpc_compute_ms.push_back(tel.mpc_compute_ms);
      result.mpc_latency_ms.push_back(tel.mpc_latency_ms);
      result.mpc_iterations.push_back(tel.mpc_iterations);
      if (tel.mpc_compute_ms > result.mpc_time_limit_ms) ++result.mpc_compute_over_limit;
      if (tel.mpc_restarted) ++result.mpc_restarts;
    }
    if (tel.mpc_result_this_tick) {
      if (tel.mpc_failed) ++result.mpc_failures;
      if (tel.mpc_late) ++result.mpc_late_solves;
    }
    for (const JointCommand& jc : command.joints) {
      const double speed = std::abs(jc.velocity_rad_s);
      result.max_commanded_joint_speed_rad_s =
          std::max(result.max_commanded_joint_speed_rad_s, speed);
      if (speed > max_speed_rad_s) ++result.commands_over_speed_limit;
    }
    world.step(tick);
    truth = world.truth();
    path.add(truth.T_world_base.translation(), tick);
    for (int i = 0; i < kNumJoints; ++i) {
      result.max_joint_torque_Nm = std::max(result.max_joint_torque_Nm, std::abs(truth.tau[i]));
      result.max_joint_speed_rad_s = std::max(result.max_joint_speed_rad_s, std::abs(truth.dq[i]));
      const double commanded = std::abs(truth.tau_commanded[i]);
      result.max_commanded_torque_Nm = std::max(result.max_commanded_torque_Nm, commanded);
      if (commanded > peak_torque_Nm) ++result.commands_over_torque_limit;
    }
    for (const FootTruth& f : truth.feet) {
      // A pad that does not touch is not being pulled off (its magnet pulls it across the gap).
      if (f.in_contact)
        result.max_normal_pull_N = std::max(result.max_normal_pull_N, f.normal_pull_N);
    }
    const double err =
        (truth.T_world_base.translation() - tel.reference.T_world_base.translation()).norm();
    err_sq_sum += err * err;
    ++err_count;
    result.max_base_position_error_m = std::max(result.max_base_position_error_m, err);
    if (truth.time_s + 1e-9 >= next_record) {
      record(truth, tel);
      next_record += options.record_period_s;
    }
    result.steps_completed = tel.steps_completed;
    result.releases_refused = tel.releases_refused;
    if (options.progress && truth.time_s + 1e-9 >= next_progress) {
      const double d =
          start_to_goal_m - (goal->base_position_world - truth.T_world_base.translation()).norm();
      std::fprintf(stderr, "\rsim: %s %s  t %.1f/%.1f s  progress %.3f m  steps %d%s",
                   scene.name.c_str(), toString(options.controller), truth.time_s,
                   options.duration_s, d, tel.steps_completed,
                   result.mpc_solve_ms.empty()
                       ? ""
                       : (std::string("  mpc median ") +
                          std::to_string(result.mpcSolvePercentile_ms(0.5)).substr(0, 5) + " ms")
                             .c_str());
      next_progress += 1.0;
    }
    if (world.fell()) {
      result.fell = true;
      result.failure = "fell: " + world.fallReason();
      break;
    }
    if (tel.mode == ControllerMode::kHolding) {
      if (!hold_reported) {
        hold_reported = true;
        hold_since = truth.time_s;
        result.failure = std::string("safe hold: ") + toString(tel.hold_reason);
      }
      // Keep simulating a while to show that the hold holds, then stop.
      if (truth.time_s - hold_since > 2.0) break;
    }
    if (options.observer != nullptr) {
      const std::string why = options.observer->stopReason();
      if (!why.empty()) {
        result.failure = why;
        break;
      }
    }
    if (tel.mode == ControllerMode::kFinished &&
        (options.observer == nullptr || options.observer->finished())) {
      result.goal_reached = options.observer == nullptr || options.observer->atGoal();
      if (!result.goal_reached) result.failure = "stopped short of the goal";
      break;
    }
  }
  if (options.progress) std::fprintf(stderr, "\n");
  result.sim_time_s = truth.time_s;
  result.wall_time_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  const Eigen::Vector3d p_end = truth.T_world_base.translation();
  result.path_length_m = path.length_m(p_end);
  result.progress_m = start_to_goal_m - (goal->base_position_world - p_end).norm();
  result.progress_fraction = start_to_goal_m > 0.0 ? result.progress_m / start_to_goal_m : 0.0;
  result.distance_m = result.progress_m;
  result.mean_speed_mps = result.sim_time_s > 0.0 ? result.progress_m / result.sim_time_s : 0.0;
  result.rms_base_position_error_m = err_count > 0 ? std::sqrt(err_sq_sum / err_count) : 0.0;
  if (est_count > 0) {
    est.position_error_rms_m = std::sqrt(est_p_sq / est_count);
    est.orientation_error_rms_deg = std::sqrt(est_r_sq / est_count);
  }
  est.drift_per_m =
      result.path_length_m > 0.0 ? est.position_error_final_m / result.path_length_m : 0.0;
  if (!result.goal_reached && result.failure.empty() &&
      (truth.T_world_base.translation() - goal->base_position_world).norm() <= goal->tolerance_m) {
    result.goal_reached = true;
  }
  result.success = !result.fell && result.failure.empty();
  return result;
}

}  // namespace ferroclimb

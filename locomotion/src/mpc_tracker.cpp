#include "mpc_tracker.h"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>

#include "ferroclimb/core/errors.h"
#include "ferroclimb/core/thread_cpu_time.h"

namespace ferroclimb {

namespace {

// The planned start of the swing under way at `t_s` (its foothold ankle).
Eigen::Vector3d swingStart(const GaitSchedule& schedule, Leg leg, double t_s) {
  const GaitPhase& p = schedule.phases()[schedule.phaseAt(t_s)];
  return schedule.foot(leg, p.start_s).ankle_world.p;
}

// CPU time of this thread: what the solve costs on one core, whatever else the machine runs.
// In simulated time the MPC runs without its wall-clock guard: the tracker applies the guard to
// the latency, and the solve's iterations do not depend on the machine's load.
MpcConfig withoutWallClockGuard(MpcConfig config, MpcLatency latency) {
  if (latency != MpcLatency::kRealTime) config.time_limit_s = 3600.0;
  return config;
}

// 1 at lift-off, 0 from the end of the swing's motion, smooth in between.
double swingOffsetWeight(const GaitSchedule& schedule, double t_s) {
  const GaitPhase& p = schedule.phases()[schedule.phaseAt(t_s)];
  const double s = std::clamp((t_s - p.start_s) / std::max(p.motion_s, 1e-6), 0.0, 1.0);
  return 1.0 - s * s * (3.0 - 2.0 * s);
}

// The plan's joints of `leg` in the stance it holds during `phase`: the stance before the step
// (the stance after it for the step's own leg, landed early), the last stance in the final shift.
const Eigen::Vector3d& plannedStanceJoints(const GaitSchedule& schedule, int phase, Leg leg) {
  const FootholdPlan& plan = schedule.plan();
  const int step = schedule.phases()[phase].step;
  size_t k = plan.stances.size() - 1;
  if (step >= 0) k = plan.steps[step].leg == leg ? step + 1 : step;
  return plan.stances[std::min(k, plan.stances.size() - 1)].q[index(leg)];
}

// A stance knee is held bent at least this much to its planned side (the ankle then reaches
// 0.5 mm short of the stretched leg).
constexpr double kMinStanceKneeBend_rad = 0.1;

}  // namespace

bool ankleIkFrom(const LegKinematics& leg, const Eigen::Vector3d& p_base_ankle,
                 Eigen::Vector3d* q) {
  constexpr double kTolerance_m = 1e-4;
  for (int it = 0; it < 10; ++it) {
    const Eigen::Vector3d e = p_base_ankle - leg.ankle_base(*q);
    if (e.norm() < 1e-9) break;
    const Eigen::PartialPivLU<Eigen::Matrix3d> lu(leg.jacobian(*q));
    if (!(std::abs(lu.determinant()) > 1e-9)) return false;
    Eigen::Vector3d step = lu.solve(e);
    // Large steps leave the region where the linearisation holds (and may cross a singularity).
    const double max_step_rad = 0.3;
    if (step.norm() > max_step_rad) step *= max_step_rad / step.norm();
    *q += step;
  }
  return (p_base_ankle - leg.ankle_base(*q)).norm() < kTolerance_m && leg.withinLimits(*q) &&
         q->allFinite();
}

MpcTracker::MpcTracker(const RobotModel& robot, const MpcConfig& mpc_config,
                       double adhesion_safety_factor, double mpc_period_s, double tick_period_s,
                       int max_consecutive_failures, const Eigen::Vector3d& gravity_world,
                       MpcLatency latency, double fixed_latency_s)
    : robot_(robot),
      mpc_(robot, withoutWallClockGuard(mpc_config, latency)),
      safety_factor_(adhesion_safety_factor),
      mpc_period_s_(mpc_period_s),
      tick_period_s_(tick_period_s),
      max_failures_(max_consecutive_failures),
      gravity_world_(gravity_world),
      latency_(latency),
      fixed_latency_s_(fixed_latency_s),
      time_limit_s_(mpc_config.time_limit_s) {
  if (latency == MpcLatency::kFixed && !(fixed_latency_s > 0.0 && std::isfinite(fixed_latency_s))) {
    throw InputError("MPC: a fixed latency must be a positive number of seconds, got " +
                     std::to_string(fixed_latency_s));
  }
  knots_.resize(mpc_.knotTimes_s().size());
  active_.predicted.resize(knots_.size());
  pending_.predicted.resize(knots_.size());
}

void MpcTracker::reset() {
  mpc_.reset();
  out_ = MpcTrackerOutput{};
  last_solve_s_ = -1e9;
  last_start_s_ = -1e9;
  last_compute_s_ = 0.0;
  consecutive_failures_ = 0;
  solving_ = false;
  was_stance_.fill(true);
  for (Eigen::Vector3d& o : swing_offset_) o.setZero();
}

void MpcTracker::fillKnots(const MpcTrackerInput& in, double t0_s) {
  const GaitSchedule& schedule = *in.schedule;
  const std::vector<double>& times = mpc_.knotTimes_s();
  const MagnetParams& mp = robot_.magnet();
  const double foot_length = robot_.legGeometry().foot_length_m;
  const double full_force_s = mp.pulses_for_full_force * mp.switch_on_s;
  // Per leg: the time its magnet is planned to have let go for its next lift-off (the schedule's
  // switch-off command plus the switch-off time), and whether it is still in the stance it stands
  // in now. Once a leg has swung within the horizon, its later stance is the plan's new foothold,
  // magnetised from its touchdown; only the stance it stands in now is held where the controller
  // holds the ankle, with the adhesion of the commands already sent.
  std::array<double, kNumLegs> release_s;
  std::array<bool, kNumLegs> same_stance;
  std::array<Eigen::Vector3d, kNumLegs> q_prev = in.estimate->q_legs;
  std::array<Eigen::Vector3d, kNumLegs> held_ankle;
  for (Leg leg : kAllLegs) {
    held_ankle[index(leg)] =
        in.estimate->T_world_base * robot_.leg(leg).ankle_base(in.estimate->q_legs[index(leg)]);
  }
  release_s.fill(std::numeric_limits<double>::infinity());
  const std::vector<GaitPhase>& phases = schedule.phases();
  for (Leg leg : kAllLegs) {
    const int i = index(leg);
    same_stance[i] = in.stance[i];
    for (size_t p = static_cast<size_t>(std::max(in.phase, 0)); p < phases.size(); ++p) {
      if (phases[p].type != PhaseType::kShift) continue;
      if (schedule.plan().steps[phases[p].step].leg != leg) continue;
      release_s[i] = schedule.magnetOffTime_s(phases[p].step) + mp.switch_off_s;
      break;
    }
  }
  for (size_t k = 0; k < times.size(); ++k) {
    const double tk = t0_s + times[k];
    const BodyReference body = schedule.body(tk);
    MpcKnot& knot = knots_[k];
    knot.p_world_base = body.T_world_base.translation();
    knot.q_world_base = Eigen::Quaterniond(body.T_world_base.linear());
    knot.v_world_base = body.v_world_base;
    knot.w_base = body.T_world_base.linear().transpose() * body.w_world_base;
    knot.gravity_world = gravity_world_;
    const Eigen::Isometry3d T_base_world = body.T_world_base.inverse();
    for (Leg leg : kAllLegs) {
      const int i = index(leg);
      // Now: the controller's own contact state; later: the schedule's.
      const bool stance_k =
          k == 0 ? in.stance[i] : schedule.inStance(leg, tk) && tk >= in.unloaded_until_s[i];
      FootReference ref = schedule.foot(leg, tk);
      if (!stance_k && k > 0) {
        // A swing starts where its foot stands, not where the plan put it: the offset fades out
        // over the swing (the swing under way keeps the offset it lifted with).
        Eigen::Vector3d offset = Eigen::Vector3d::Zero();
        if (!in.stance[i]) {
          offset = swing_offset_[i];
        } else if (same_stance[i]) {
          offset = held_ankle[i] - swingStart(schedule, leg, tk);
        }
        ref.ankle_world.p += swingOffsetWeight(schedule, tk) * offset;
        // A foot the controller places itself (a pad it rolls flat, a touchdown it searches for
        // down the normal from the curve's end): its ankle stays about where the controller has
        // it over the horizon (the schedule would roll it in the air, then search on).
        if (in.ankle_override[i]) {
          ref.ankle_world.p = in.ankle_override_p_world[i];
          ref.ankle_world.v.setZero();
        }
      }
      if (!stance_k) same_stance[i] = false;
      const bool held_now = stance_k && same_stance[i];
      if (held_now) {
        ref.ankle_world.p = held_ankle[i];
        ref.ankle_world.v.setZero();
      }
      MpcLegReference& lr = knot.legs[i];
      lr.stance = stance_k;
      lr.n_world = ref.n_world;
      lr.p_world_foot = ref.ankle_world.p - foot_length * ref.n_world;
      lr.v_world_foot = ref.ankle_world.v;
      // A pad on the passive ankle tips over an edge once the shear at the ankle, foot_length
      // above the face, moves the centre of pressure off the pad: |f_t| L > r (f_n + F_mag). With
      // r / L = 0.5 below μ = 0.57 that binds first; freshly landed feet without adhesion, loaded
      // to the friction cone, rolled onto an edge and peeled off the wall. The planner and the
      // release check use the same coefficient (RobotModel::stanceFrictionCoefficient).
      lr.friction_coefficient = robot_.stanceFrictionCoefficient();
      // Adhesion the magnet will have then, by the commands sent and planned.
      double adhesion = 0.0;
      if (held_now) {
        adhesion = tk >= release_s[i] ? 0.0 : in.allowed_adhesion_N(leg, tk, ref.quality);
      } else if (stance_k) {
        // Lands later in the horizon: full force two pulses after its touchdown.
        adhesion = ref.since_touchdown_s >= full_force_s
                       ? mp.normal_hold_N * ref.quality / safety_factor_
                       : 0.0;
      }
      lr.adhesion_N = adhesion;
      // The friction cone takes what the magnet holds, the pull keeps the safety factor (the rule
      // of the controller's support check).
      lr.holding_N = adhesion * safety_factor_;
      lr.recent_touchdown = stance_k && ref.since_touchdown_s < full_force_s;
      // Joint reference: IK of the reference ankle under the reference body, continued from the
      // previous knot (an unreachable point keeps the previous knot's joints).
      Eigen::Vector3d q = q_prev[i];
      if (ankleIkFrom(robot_.leg(leg), T_base_world * ref.ankle_world.p, &q)) q_prev[i] = q;
      for (int j = 0; j < kJointsPerLeg; ++j) knot.q_joints[jointIndex(leg, j)] = q_prev[i][j];
    }
    // A magnetising foot is asked to push only while the other three feet stand too: with one of
    // them in the air, statics alone fix the three normal forces (on the ground, with the centre
    // of mass a few centimetres inside the support triangle, the landed foot may carry less than
    // the touchdown push), and the push would have to come from large tangential forces.
    bool all_stance = true;
    for (const MpcLegReference& lr : knot.legs) all_stance = all_stance && lr.stance;
    if (!all_stance) {
      for (MpcLegReference& lr : knot.legs) lr.recent_touchdown = false;
    }
  }
}

const MpcTrackerOutput& MpcTracker::update(const MpcTrackerInput& in) {
  const double t = in.t_s;
  for (Leg leg : kAllLegs) {
    const int i = index(leg);
    const Eigen::Vector3d ankle =
        in.estimate->T_world_base * robot_.leg(leg).ankle_base(in.estimate->q_legs[i]);
    if (in.stance[i]) {
      if (!was_stance_[i]) landed_ankle_[i] = ankle;
      last_stance_ankle_[i] = ankle;
    } else if (was_stance_[i]) {
      swing_offset_[i] = last_stance_ankle_[i] - swingStart(*in.schedule, leg, t);
    }
    was_stance_[i] = in.stance[i];
  }
  out_.solved_this_tick = false;
  out_.result_this_tick = false;
  out_.failed = false;
  out_.late = false;
  // The solve under way delivers once its latency has passed; only then may the next one start.
  if (solving_ && t >= pending_.due_s - 1e-9) deliver();
  if (out_.fatal) return out_;
  if (!solving_ && t - last_start_s_ >= mpc_period_s_ - 1e-9) {
    startSolve(in);
    if (t >= pending_.due_s - 1e-9) deliver();  // in real time: now
    if (out_.fatal) return out_;
  }
  if (!out_.have_solution) return out_;
  const double since_solve = t - active_.start_s + tick_period_s_;
  for (Leg leg : kAllLegs) {
    if (in.stance[index(leg)]) {
      stanceSetpoint(in, leg, since_solve);
    } else {
      swingSetpoint(in, leg);
    }
  }
  return out_;
}

double MpcTracker::expectedLatency_s() const {
  auto whole_ticks = [this](double s) {
    return std::ceil(s / tick_period_s_ - 1e-6) * tick_period_s_;
  };
  switch (latency_) {
    case MpcLatency::kRealTime:
      return 0.0;
    case MpcLatency::kFixed:
      return whole_ticks(fixed_latency_s_);
    case MpcLatency::kMeasuredCpu:
      // The last solve's time: a solve takes about what the one before took.
      return std::min(whole_ticks(last_compute_s_),
                      std::floor(time_limit_s_ / tick_period_s_ + 1e-6) * tick_period_s_);
  }
  return 0.0;
}

MpcState MpcTracker::stateAt(const Solution& solution, double since_start_s) const {
  // Within the knot interval that holds the time: constant acceleration from the knot's velocity
  // to the next one's, rotation at the knot's rate, joints linear.
  const std::vector<double>& times = mpc_.knotTimes_s();
  const std::vector<MpcState>& predicted = solution.predicted;
  size_t k = 0;
  while (k + 2 < predicted.size() && times[k + 1] <= since_start_s) ++k;
  const MpcState& from = predicted[k];
  const MpcState& to = predicted[k + 1];
  const double interval_s = times[k + 1] - times[k];
  const double s = since_start_s - times[k];
  const Eigen::Vector3d a = (to.v_world_base - from.v_world_base) / interval_s;
  MpcState out;
  out.p_world_base = from.p_world_base + s * from.v_world_base + 0.5 * s * s * a;
  out.v_world_base = from.v_world_base + s * a;
  out.w_base = from.w_base;
  const Eigen::Vector3d rotation = s * from.w_base;
  out.q_world_base = from.q_world_base.normalized();
  if (rotation.norm() > 1e-12) {
    out.q_world_base = out.q_world_base * Eigen::Quaterniond(Eigen::AngleAxisd(
                                              rotation.norm(), rotation.normalized()));
  }
  const double w = s / interval_s;
  for (int j = 0; j < kNumJoints; ++j) {
    out.q_joints[j] = from.q_joints[j] + w * (to.q_joints[j] - from.q_joints[j]);
  }
  return out;
}

void MpcTracker::startSolve(const MpcTrackerInput& in) {
  const double t = in.t_s;
  const double cpu_start_s = threadCpu_s();
  // The result takes over `ahead` from now (the expected latency, in whole ticks), so the problem
  // is posed from then: knots from then, and the measured state carried forward by the change the
  // running solution predicts until then (it drives the robot meanwhile). Posed from now instead,
  // a result applied one MPC period late corrected what the previous result was already
  // correcting: consecutive solves alternated and the closed loop oscillated at 50 Hz.
  const double ahead = out_.have_solution ? expectedLatency_s() : 0.0;
  const double t0 = t + ahead;  // the solve's knot 0
  fillKnots(in, t0);
  MpcState x0;
  x0.p_world_base = in.estimate->T_world_base.translation();
  x0.q_world_base = Eigen::Quaterniond(in.estimate->T_world_base.linear());
  x0.v_world_base = in.estimate->v_world_base;
  x0.w_base = in.estimate->w_base;
  for (int i = 0; i < kNumJoints; ++i) x0.q_joints[i] = in.measurement->joints[i].position_rad;
  if (ahead > 0.0) {
    const MpcState now = stateAt(active_, t - active_.start_s);
    const MpcState then = stateAt(active_, t + ahead - active_.start_s);
    x0.p_world_base += then.p_world_base - now.p_world_base;
    x0.v_world_base += then.v_world_base - now.v_world_base;
    x0.w_base += then.w_base - now.w_base;
    x0.q_world_base =
        (x0.q_world_base * (now.q_world_base.conjugate() * then.q_world_base)).normalized();
    for (int i = 0; i < kNumJoints; ++i) x0.q_joints[i] += then.q_joints[i] - now.q_joints[i];
  }
  const double elapsed = out_.have_solution ? t0 - last_solve_s_ : -1.0;
  const MpcSolution& sol = mpc_.solve(x0, knots_, elapsed);
  const double compute_s = threadCpu_s() - cpu_start_s;
  last_start_s_ = t;
  last_solve_s_ = t0;
  last_compute_s_ = compute_s;
  double latency_s = 0.0;
  if (latency_ == MpcLatency::kMeasuredCpu) latency_s = compute_s;
  if (latency_ == MpcLatency::kFixed) latency_s = fixed_latency_s_;
  out_.solved_this_tick = true;
  out_.solve_ms = sol.solve_time_ms;
  out_.compute_ms = 1e3 * compute_s;
  out_.latency_ms = 1e3 * latency_s;
  out_.iterations = sol.iterations;
  out_.restarted = sol.restarted;

  Solution& p = pending_;
  p.start_s = t0;
  // Late on the robot: the MPC's guard stopped it (kTimeLimit). In simulated time: its latency is
  // over the guard; the core is free again when the guard drops it. A result that comes before
  // the time it was posed for waits for it.
  p.late = latency_ == MpcLatency::kRealTime ? sol.status == MpcStatus::kTimeLimit
                                             : latency_s > time_limit_s_;
  p.due_s =
      p.late && latency_ != MpcLatency::kRealTime ? t + time_limit_s_ : std::max(t + latency_s, t0);
  p.failed = p.late || !isFresh(sol.status);
  p.fatal = sol.status == MpcStatus::kFailedNoPrevious;
  for (Leg leg : kAllLegs) {
    const int i = index(leg);
    for (int j = 0; j < kJointsPerLeg; ++j) {
      p.q_at_solve[i][j] = sol.predicted[0].q_joints[jointIndex(leg, j)];
      p.dq[i][j] = sol.dq_joints[jointIndex(leg, j)];
      p.tau_ff[i][j] = in.stance[i] ? sol.tau_joints[jointIndex(leg, j)] : 0.0;
    }
    p.f_world[i] = sol.f_world_foot[i];
    const MpcLegReference& now = knots_[0].legs[i];
    p.held_at_solve[i] = now.p_world_foot + robot_.legGeometry().foot_length_m * now.n_world;
    p.stance_at_solve[i] = in.stance[i];
  }
  std::copy(sol.predicted.begin(), sol.predicted.end(), p.predicted.begin());
  solving_ = true;
}

void MpcTracker::deliver() {
  solving_ = false;
  out_.result_this_tick = true;
  out_.failed = pending_.failed;
  out_.late = pending_.late;
  consecutive_failures_ = pending_.failed ? consecutive_failures_ + 1 : 0;
  if (consecutive_failures_ >= max_failures_ || pending_.fatal) {
    out_.fatal = true;
    return;
  }
  // A late result in simulated time is dropped: the previous solution continues. (In real time
  // and after a failed solve the MPC's outputs already are the previous solution, shifted to the
  // solve's start.)
  if (pending_.late && latency_ != MpcLatency::kRealTime) return;
  std::swap(active_, pending_);  // no allocation: the buffers trade places
  out_.tau_ff = active_.tau_ff;
  out_.f_world = active_.f_world;
  out_.have_solution = true;
}

void MpcTracker::stanceSetpoint(const MpcTrackerInput& in, Leg leg, double since_solve_s) {
  // The body pose the solution predicts at the set-point's time (its first interval: constant
  // acceleration, rotation at the knot-0 rate), and the ankle held where the solve found it under
  // that pose: the joint PIDs move the body along the plan while the feed-forward torques carry the
  // planned forces. Holding the ankle anywhere else (the planned foothold of a foot that landed a
  // centimetre off) would add PID forces the plan does not know of: they slid freshly landed feet
  // with no adhesion yet and twisted the body on the wall.
  // With a latency the solution may be older than its first knot interval: the interval that
  // holds the set-point's time is used.
  const int i = index(leg);
  const MpcState body = stateAt(active_, since_solve_s);
  const Eigen::Vector3d& p = body.p_world_base;
  const Eigen::Vector3d& v = body.v_world_base;
  const Eigen::Vector3d& w_base = body.w_base;
  const Eigen::Quaterniond& q_world_base = body.q_world_base;
  const Eigen::Matrix3d R = q_world_base.toRotationMatrix();
  // A foot that landed after the solve was posed (its swing reference then may lie centimetres
  // off: the pad's roll is the controller's own) is held where it landed.
  const Eigen::Vector3d& held =
      active_.stance_at_solve[i] ? active_.held_at_solve[i] : landed_ankle_[i];
  const Eigen::Vector3d r_world = held - p;
  const Eigen::Vector3d p_base_ankle = R.transpose() * r_world;
  const Eigen::Vector3d q_solution = active_.q_at_solve[i] + active_.dq[i] * since_solve_s;
  const LegKinematics& kin = robot_.leg(leg);
  Eigen::Vector3d q = q_solution;
  const bool reached = ankleIkFrom(kin, p_base_ankle, &q);
  // On the branch the plan stands on, never stretched: a pad that rolled flat a centimetre beyond
  // its foothold left a leg planned 1.5 cm short of its full reach stretched; the set-point,
  // following the measured joints, let its knee pass straight (wall_to_ceiling, seed 2, LF, on the
  // ceiling) onto the other branch, where the knee met the ceiling as the body turned up to it.
  const Eigen::Vector3d& q_branch = plannedStanceJoints(*in.schedule, in.phase, leg);
  if (q_branch.allFinite() && (!reached || kin.kneeUp(q) != kin.kneeUp(q_branch) ||
                               std::abs(q[2]) < kMinStanceKneeBend_rad)) {
    const Eigen::Vector3d q_held =
        kin.reachOnBranch(p_base_ankle, q_branch, kMinStanceKneeBend_rad);
    if (kin.withinLimits(q_held)) {
      // Held at the bend (or back on its branch): the joints stand, and the PID's stiffness pulls
      // the ankle towards the reach.
      out_.q[i] = q_held;
      out_.dq[i].setZero();
      return;
    }
  }
  if (!reached) {
    // Out of reach or limits: the solution's own joint motion.
    out_.q[i] = q_solution;
    out_.dq[i] = active_.dq[i];
    return;
  }
  // The ankle still in the world: 0 = v + R (ω × r_base + J q̇).
  const Eigen::Vector3d v_base_ankle = -(R.transpose() * v) - w_base.cross(p_base_ankle);
  const Eigen::PartialPivLU<Eigen::Matrix3d> lu(kin.jacobian(q));
  out_.q[i] = q;
  out_.dq[i] =
      std::abs(lu.determinant()) > 1e-9 ? Eigen::Vector3d(lu.solve(v_base_ankle)) : active_.dq[i];
}

void MpcTracker::swingSetpoint(const MpcTrackerInput& in, Leg leg) {
  // A swing foot follows its trajectory in the world from where the body is: the MPC plans the
  // same path (the swing rows of its cost), but set-points re-anchored on the measured joints at
  // every solve would never press a landing foot onto the surface, and the touchdown signals
  // (push and gap) need it to. The controller keeps a late swing phase ending one tick ahead while
  // the foot searches for the surface: the reference is taken within the phase, where it keeps
  // descending. The trajectory is shifted by where the foot lifted off (fading out): a jump of
  // the set-point at lift-off kicked the foot into the wall.
  const int i = index(leg);
  double t_next = in.t_s + tick_period_s_;
  const GaitPhase& phase = in.schedule->phases()[in.phase];
  if (phase.type == PhaseType::kSwing) {
    t_next = std::clamp(t_next, phase.start_s, phase.end_s - 1e-6);
  }
  FootReference ref = in.schedule->foot(leg, t_next);
  ref.ankle_world.p += swingOffsetWeight(*in.schedule, t_next) * swing_offset_[i];
  if (in.ankle_override[i]) {
    ref.ankle_world.p = in.ankle_override_p_world[i];
    ref.ankle_world.v = in.ankle_override_v_world[i];
  }
  const Eigen::Isometry3d& T_world_base = in.estimate->T_world_base;
  const Eigen::Matrix3d R_base_world = T_world_base.linear().transpose();
  Eigen::Vector3d q = in.estimate->q_legs[i];
  if (!ankleIkFrom(robot_.leg(leg), T_world_base.inverse() * ref.ankle_world.p, &q)) {
    if (in.ankle_override[i]) {
      // Beyond the leg's reach: the foot stays where its last set-point put it (the solution's
      // joints would carry it back along the swing).
      out_.dq[i].setZero();
      return;
    }
    out_.q[i] = active_.q_at_solve[i] + active_.dq[i] * (in.t_s - active_.start_s + tick_period_s_);
    out_.dq[i] = active_.dq[i];
    return;
  }
  // The velocity fed forward is the foot's planned motion relative to the body's planned motion:
  // the body's measured rocking (a ground lift-off tilts it) is the PD's to follow, fed forward it
  // asked a ground swing for more than the motors' 100 rpm.
  const BodyReference body = in.schedule->body(t_next);
  const Eigen::Vector3d r_world = ref.ankle_world.p - T_world_base.translation();
  const Eigen::Vector3d v_base =
      R_base_world * (ref.ankle_world.v - body.v_world_base - body.w_world_base.cross(r_world));
  const Eigen::PartialPivLU<Eigen::Matrix3d> lu(robot_.leg(leg).jacobian(q));
  out_.q[i] = q;
  out_.dq[i] = std::abs(lu.determinant()) > 1e-9 ? Eigen::Vector3d(lu.solve(v_base))
                                                 : Eigen::Vector3d::Zero();
}

}  // namespace ferroclimb

#include "mpc_tracker.h"

namespace ferroclimb {

MpcTracker::MpcTracker(const RobotModel& robot, const MpcConfig& mpc_config,
                       double adhesion_safety_factor, double mpc_period_s, double tick_period_s,
                       int max_consecutive_failures, const Eigen::Vector3d& gravity_world)
    : robot_(robot),
      mpc_(robot, mpc_config),
      safety_factor_(adhesion_safety_factor),
      mpc_period_s_(mpc_period_s),
      tick_period_s_(tick_period_s),
      max_failures_(max_consecutive_failures),
      gravity_world_(gravity_world) {
  knots_.resize(mpc_.knotTimes_s().size());
}

void MpcTracker::reset() {
  mpc_.reset();
  out_ = MpcTrackerOutput{};
  last_solve_s_ = -1e9;
  consecutive_failures_ = 0;
}

void MpcTracker::fillKnots(const MpcTrackerInput& in) {
  const GaitSchedule& schedule = *in.schedule;
  const std::vector<double>& times = mpc_.knotTimes_s();
  const MagnetParams& mp = robot_.magnet();
  const double foot_length = robot_.legGeometry().foot_length_m;
  const double full_force_s = mp.pulses_for_full_force * mp.switch_on_s;
  for (size_t k = 0; k < times.size(); ++k) {
    const double tk = in.t_s + times[k];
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
      const bool stance_k = k == 0 ? in.stance[i] : schedule.inStance(leg, tk);
      FootReference ref = schedule.foot(leg, tk);
      if (stance_k && in.stance[i] && ref.stance) {
        ref.ankle_world.p = in.stance_ankle_world[i];
        ref.ankle_world.v.setZero();
      }
      MpcLegReference& lr = knot.legs[i];
      lr.stance = stance_k;
      lr.n_world = ref.n_world;
      lr.p_world_foot = ref.ankle_world.p - foot_length * ref.n_world;
      lr.v_world_foot = ref.ankle_world.v;
      lr.friction_coefficient = mp.friction_coefficient();
      // Adhesion the magnet will have then, by the commands sent and planned.
      double adhesion = 0.0;
      if (stance_k) {
        if (in.stance[i]) {
          adhesion = in.allowed_adhesion_N(leg, tk, ref.quality);
          // A release planned within the horizon.
          const GaitPhase& p = schedule.phases()[in.phase];
          if (p.type == PhaseType::kShift && schedule.plan().steps[p.step].leg == leg &&
              tk >= schedule.magnetOffTime_s(p.step) + mp.switch_off_s) {
            adhesion = 0.0;
          }
        } else {
          // Lands later in the horizon: full force two pulses after its touchdown.
          adhesion = ref.since_touchdown_s >= full_force_s
                         ? mp.normal_hold_N * ref.quality / safety_factor_
                         : 0.0;
        }
      }
      lr.adhesion_N = adhesion;
      lr.recent_touchdown = stance_k && ref.since_touchdown_s < full_force_s;
      const IkResult ik = robot_.leg(leg).inverse(T_base_world * ref.ankle_world.p);
      for (int j = 0; j < kJointsPerLeg; ++j) {
        knot.q_joints[jointIndex(leg, j)] =
            ik.status == IkStatus::kOk ? ik.q[j] : in.estimate->q_legs[i][j];
      }
    }
  }
}

const MpcTrackerOutput& MpcTracker::update(const MpcTrackerInput& in) {
  const double t = in.t_s;
  out_.solved_this_tick = false;
  out_.failed = false;
  if (t - last_solve_s_ >= mpc_period_s_ - 1e-9) {
    fillKnots(in);
    MpcState x0;
    x0.p_world_base = in.estimate->T_world_base.translation();
    x0.q_world_base = Eigen::Quaterniond(in.estimate->T_world_base.linear());
    x0.v_world_base = in.estimate->v_world_base;
    x0.w_base = in.estimate->w_base;
    for (int i = 0; i < kNumJoints; ++i) x0.q_joints[i] = in.measurement->joints[i].position_rad;
    const double elapsed = out_.have_solution ? t - last_solve_s_ : -1.0;
    const MpcSolution& sol = mpc_.solve(x0, knots_, elapsed);
    last_solve_s_ = t;
    out_.solved_this_tick = true;
    out_.solve_ms = sol.solve_time_ms;
    out_.iterations = sol.iterations;
    out_.failed = !isFresh(sol.status);
    consecutive_failures_ = out_.failed ? consecutive_failures_ + 1 : 0;
    if (consecutive_failures_ >= max_failures_ || sol.status == MpcStatus::kFailedNoPrevious) {
      out_.fatal = true;
      return out_;
    }
    for (Leg leg : kAllLegs) {
      const int i = index(leg);
      for (int j = 0; j < kJointsPerLeg; ++j) {
        q_at_solve_[i][j] = x0.q_joints[jointIndex(leg, j)];
        dq_solution_[i][j] = sol.dq_joints[jointIndex(leg, j)];
        out_.tau_ff[i][j] = in.stance[i] ? sol.tau_joints[jointIndex(leg, j)] : 0.0;
      }
      out_.f_world[i] = sol.f_world_foot[i];
    }
    solution_time_s_ = t;
    out_.have_solution = true;
  }
  // Between solves the set-point follows the solution's joint velocity.
  const double dt = t - solution_time_s_ + tick_period_s_;
  for (Leg leg : kAllLegs) {
    const int i = index(leg);
    out_.q[i] = q_at_solve_[i] + dq_solution_[i] * dt;
    out_.dq[i] = dq_solution_[i];
  }
  return out_;
}

}  // namespace ferroclimb

#include "ferroclimb/locomotion/gait_schedule.h"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <functional>
#include <stdexcept>

#include "ferroclimb/core/errors.h"
#include "ferroclimb/core/pad_landing.h"

namespace ferroclimb {
namespace {

Eigen::Vector3d ankleOf(const Foothold& foothold, double foot_length_m) {
  return foothold.p_world + foot_length_m * foothold.n_world.normalized();
}

double rotationAngle(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(Eigen::Quaterniond(a.linear()).conjugate() *
                           Eigen::Quaterniond(b.linear()))
      .angle();
}

// The highest joint speed of `leg` following `swing` (sampled) while the body moves as `body`
// gives it for the time since lift-off (static under the step's pose on walls and ceilings; on
// the ground it finishes its shift during the swing's first part). The joint speeds scale with
// 1 / duration, the path's timing keeping its shape.
double peakSwingJointSpeed(const SwingTrajectory& swing, const LegKinematics& leg,
                           const std::function<BodyReference(double)>& body) {
  constexpr int kSamples = 40;
  double peak = 0.0;
  for (int i = 1; i < kSamples; ++i) {
    const double t = swing.duration_s() * i / kSamples;
    const PointReference ref = swing.at(t);
    const BodyReference b = body(t);
    const Eigen::Isometry3d T_base_world = b.T_world_base.inverse();
    const IkResult ik = leg.inverse(T_base_world * ref.p);
    if (ik.status != IkStatus::kOk) continue;
    const Eigen::FullPivLU<Eigen::Matrix3d> lu(leg.jacobian(ik.q));
    if (!lu.isInvertible()) continue;
    const Eigen::Vector3d r = ref.p - b.T_world_base.translation();
    const Eigen::Vector3d v_rel = ref.v - b.v_world_base - b.w_world_base.cross(r);
    const Eigen::Vector3d dq = lu.solve(T_base_world.linear() * v_rel);
    peak = std::max(peak, dq.cwiseAbs().maxCoeff());
  }
  return peak;
}

}  // namespace

GaitConfig GaitConfig::forMagnet(const MagnetParams& magnet) {
  GaitConfig config;
  config.magnet_off_lead_s = magnet.switch_off_s;
  config.magnet_on_lead_s = 0.5 * magnet.switch_on_s;
  config.magnetise_hold_s = magnet.pulses_for_full_force * magnet.switch_on_s;
  return config;
}

GaitSchedule::GaitSchedule(const FootholdPlan& plan, const RobotModel& robot,
                           const GaitConfig& config, const Eigen::Vector3d& gravity_world,
                           double start_time_s)
    : plan_(plan),
      config_(config),
      foot_length_m_(robot.legGeometry().foot_length_m),
      up_world_(-gravity_world.normalized()) {
  const std::string inconsistent = plan_.consistencyError();
  if (!inconsistent.empty()) throw InputError("foothold plan: " + inconsistent);
  if (config_.swing_duration_s <= 0.0 || config_.swing_duration_ground_s <= 0.0 ||
      config_.four_feet_ground_s < 0.0 || config_.four_feet_climbing_s < 0.0 ||
      config_.max_body_speed_m_s <= 0.0 || config_.max_body_rate_rad_s <= 0.0) {
    throw InputError("gait: durations must be >= 0 and speeds > 0");
  }
  if (!(config_.ground_shift_into_swing >= 0.0 && config_.ground_shift_into_swing < 1.0)) {
    throw InputError("gait: ground_shift_into_swing must be in [0, 1)");
  }
  if (!(config_.touchdown_approach_m >= 0.0) || !(config_.touchdown_approach_ground_m >= 0.0) ||
      (config_.touchdown_approach_m + config_.touchdown_approach_ground_m > 0.0 &&
       !(config_.touchdown_approach_speed_m_s > 0.0))) {
    throw InputError("gait: touchdown approaches must be >= 0 and their speed > 0");
  }
  if (!(config_.pad_roll_rate_rad_s > 0.0)) {
    throw InputError("gait: pad_roll_rate_rad_s must be > 0");
  }
  if (!(config_.swing_max_joint_speed_fraction > 0.0) ||
      !(config_.swing_max_joint_speed_fraction_ground > 0.0)) {
    throw InputError("gait: swing_max_joint_speed_fraction(_ground) must be > 0");
  }
  max_joint_speed_rad_s_ =
      config_.swing_max_joint_speed_fraction * robot.actuator().max_speed_rad_s;
  max_joint_speed_ground_rad_s_ =
      config_.swing_max_joint_speed_fraction_ground * robot.actuator().max_speed_rad_s;
  appendPhases(robot, 0, start_time_s);
}

void GaitSchedule::appendPhases(const RobotModel& robot, size_t first_step, double t) {
  auto shiftDuration = [&](const Eigen::Isometry3d& a, const Eigen::Isometry3d& b,
                           double minimum_s) {
    const double d = (b.translation() - a.translation()).norm();
    return std::max({minimum_s, d / config_.max_body_speed_m_s,
                     rotationAngle(a, b) / config_.max_body_rate_rad_s});
  };
  for (size_t k = first_step; k < plan_.steps.size(); ++k) {
    const PlanStep& step = plan_.steps[k];
    const bool ground = groundStance(static_cast<int>(k));
    const double max_joint_speed_rad_s =
        ground ? max_joint_speed_ground_rad_s_ : max_joint_speed_rad_s_;
    const double approach_m = config_.touchdownApproach_m(ground);
    const double approach_s = config_.touchdownApproach_s(ground);
    const double four_feet = ground ? config_.four_feet_ground_s : config_.four_feet_climbing_s;
    const SwingTiming timing =
        ground ? SwingTiming::kTrapezoidArcLength : SwingTiming::kMinJerkParameter;
    const Eigen::Vector3d p_from = ankleOf(step.from, foot_length_m_);
    // The pad lands tilted on an edge and is rolled flat onto the foothold (pad_landing.h): the
    // swing's curve ends where that roll starts, and the roll ends the swing.
    const PadLanding landing =
        padLanding(robot.leg(step.leg), step.T_world_base, step.to.p_world, step.to.n_world,
                   robot.magnet().pad_radius_m, plan_.stances[k + 1].q[index(step.leg)]);
    const Eigen::Vector3d p_to =
        landing.ok ? landing.ankle_world : ankleOf(step.to, foot_length_m_);
    const double clearance = plan_.swingClearance_m(step);
    // The part of the swing the body motion may use (ground only), and the phase with four feet
    // down: at least the four-feet time, longer when the motion needs more than both together.
    const Eigen::Isometry3d& body_from = plan_.stances[k].T_world_base;
    const Eigen::Isometry3d& body_to = step.T_world_base;
    auto shiftOf = [&](double swing_s, double* shift_s, double* motion_s) {
      const double into_swing = ground ? config_.ground_shift_into_swing * swing_s : 0.0;
      *motion_s = shiftDuration(body_from, body_to, four_feet + into_swing);
      *shift_s = *motion_s - into_swing;
    };
    // The swing is stretched when the nominal duration asks the joints for more than the motors
    // give, following its path relative to the body as it moves (which, on the ground, changes
    // with the stretch: a few passes settle it).
    const double nominal_s = config_.swingDuration(ground);
    double swing_s = nominal_s, shift = 0.0, motion = 0.0;
    for (int pass = 0; pass < 6; ++pass) {
      shiftOf(swing_s, &shift, &motion);
      const double peak_rad_s = peakSwingJointSpeed(
          SwingTrajectory(p_from, step.from.n_world, p_to, step.to.n_world, clearance, swing_s,
                          timing, approach_m, approach_s),
          robot.leg(step.leg),
          [&](double t) { return bodyShift(body_from, body_to, motion, shift + t); });
      if (peak_rad_s <= max_joint_speed_rad_s * (1.0 + 1e-3)) break;
      swing_s *= peak_rad_s / max_joint_speed_rad_s;
    }
    shiftOf(swing_s, &shift, &motion);
    // The planner asks the body to wait for the magnet of the foot that landed last where the
    // shift would not hold with that foot pressed and unmagnetised.
    const double hold =
        k > 0 && plan_.steps[k - 1].magnetise_before_shift ? config_.magnetise_hold_s : 0.0;
    GaitPhase shift_phase{PhaseType::kShift, static_cast<int>(k), t, t + hold + shift, motion};
    shift_phase.hold_s = hold;
    phases_.push_back(shift_phase);
    t += hold + shift;
    SwingTrajectory swing(p_from, step.from.n_world, p_to, step.to.n_world, clearance, swing_s,
                          timing, approach_m, approach_s);
    if (landing.ok && !landing.axis_world.isZero()) {
      swing.setRoll(landing.pivot_world, landing.axis_world, landing.tilt_rad,
                    landing.tilt_rad / config_.pad_roll_rate_rad_s);
    }
    GaitPhase phase{PhaseType::kSwing, static_cast<int>(k), t, t + swing.duration_s(),
                    swing.duration_s()};
    phase.roll_s = swing.roll_s();
    phases_.push_back(phase);
    t += swing.duration_s();
    swings_.push_back(swing);
  }
  const Eigen::Isometry3d& last =
      plan_.steps.empty() ? plan_.stances.front().T_world_base : plan_.steps.back().T_world_base;
  const int last_stance = static_cast<int>(plan_.stances.size()) - 1;
  const double four_feet =
      groundStance(last_stance) ? config_.four_feet_ground_s : config_.four_feet_climbing_s;
  const double final_shift = shiftDuration(last, plan_.T_world_base_final, four_feet);
  const double final_hold = !plan_.steps.empty() && plan_.steps.back().magnetise_before_shift
                                ? config_.magnetise_hold_s
                                : 0.0;
  GaitPhase final_phase{PhaseType::kFinalShift, -1, t, t + final_hold + final_shift, final_shift};
  final_phase.hold_s = final_hold;
  phases_.push_back(final_phase);
}

bool GaitSchedule::groundStance(int step) const {
  const PlanStance& stance = plan_.stances[std::clamp<int>(step, 0, plan_.stances.size() - 1)];
  Eigen::Vector3d n = Eigen::Vector3d::Zero();
  for (const Foothold& f : stance.feet) n += f.n_world.normalized();
  if (n.norm() < 1e-9) return false;
  return n.normalized().dot(up_world_) >= std::cos(config_.ground_max_tilt_deg * M_PI / 180.0);
}

int GaitSchedule::phaseAt(double t_s) const {
  // Phases are ordered (contiguous but for the gap a splice while standing leaves): the first
  // whose end lies beyond t.
  auto it = std::upper_bound(phases_.begin(), phases_.end(), t_s,
                             [](double t, const GaitPhase& p) { return t < p.end_s; });
  if (it == phases_.end()) return static_cast<int>(phases_.size()) - 1;
  return static_cast<int>(it - phases_.begin());
}

const PlanStance& GaitSchedule::stanceAt(int phase) const {
  const GaitPhase& p = phases_[phase];
  if (p.type == PhaseType::kFinalShift) return plan_.stances.back();
  return plan_.stances[p.step];
}

BodyReference GaitSchedule::body(double t_s) const {
  const int i = phaseAt(t_s);
  const GaitPhase& p = phases_[i];
  switch (p.type) {
    case PhaseType::kShift:
      return bodyShift(plan_.stances[p.step].T_world_base, plan_.steps[p.step].T_world_base,
                       p.motion_s, t_s - p.start_s - p.hold_s);
    case PhaseType::kSwing: {
      // The shift before it, when its motion reaches into the swing; otherwise its end pose.
      const GaitPhase& shift = phases_[i - 1];
      return bodyShift(plan_.stances[p.step].T_world_base, plan_.steps[p.step].T_world_base,
                       shift.motion_s, t_s - shift.start_s - shift.hold_s);
    }
    case PhaseType::kFinalShift: {
      const Eigen::Isometry3d& from = plan_.steps.empty() ? plan_.stances.front().T_world_base
                                                          : plan_.steps.back().T_world_base;
      return bodyShift(from, plan_.T_world_base_final, p.motion_s, t_s - p.start_s - p.hold_s);
    }
  }
  return {};
}

FootReference GaitSchedule::foot(Leg leg, double t_s) const {
  const int i = phaseAt(t_s);
  const GaitPhase& p = phases_[i];
  FootReference ref;
  if (p.type == PhaseType::kSwing && plan_.steps[p.step].leg == leg) {
    const PlanStep& step = plan_.steps[p.step];
    ref.stance = false;
    ref.ankle_world = swings_[p.step].at(t_s - p.start_s, config_.touchdown_search_speed_m_s,
                                         config_.touchdown_search_depth_m);
    ref.n_world = step.to.n_world.normalized();
    ref.surface_id = step.to.surface_id;
    ref.quality = step.to.quality;
    return ref;
  }
  // In stance: the foothold of the stance this phase starts from, or, in a swing phase of another
  // leg, the same foothold (only the swinging leg changes).
  const PlanStance& stance = stanceAt(i);
  const Foothold& f = stance.feet[index(leg)];
  ref.ankle_world.p = ankleOf(f, foot_length_m_);
  ref.n_world = f.n_world.normalized();
  ref.surface_id = f.surface_id;
  ref.quality = f.quality;
  // Time since this leg's last touchdown: the end of its last swing before t.
  for (int j = i - 1; j >= 0; --j) {
    const GaitPhase& q = phases_[j];
    if (q.type == PhaseType::kSwing && plan_.steps[q.step].leg == leg) {
      ref.since_touchdown_s = t_s - q.end_s;
      break;
    }
  }
  return ref;
}

bool GaitSchedule::inStance(Leg leg, double t_s) const {
  const GaitPhase& p = phases_[phaseAt(t_s)];
  if (t_s < phases_.front().start_s || t_s >= endTime_s()) return true;
  return !(p.type == PhaseType::kSwing && plan_.steps[p.step].leg == leg);
}

void GaitSchedule::retimePhaseEnd(int phase, double end_s) {
  if (phase < 0 || phase >= static_cast<int>(phases_.size())) {
    throw std::out_of_range("GaitSchedule::retimePhaseEnd: no such phase");
  }
  GaitPhase& p = phases_[phase];
  const double new_end = std::max(end_s, p.start_s + 1e-3);
  const double delta = new_end - p.end_s;
  p.end_s = new_end;
  for (size_t j = phase + 1; j < phases_.size(); ++j) {
    phases_[j].start_s += delta;
    phases_[j].end_s += delta;
  }
}

std::string GaitSchedule::splice(const FootholdPlan& continuation, int at_stance,
                                 const RobotModel& robot, double now_s) {
  const int steps = static_cast<int>(plan_.steps.size());
  if (at_stance < 0 || at_stance > steps) return "no stance " + std::to_string(at_stance);
  const std::string inconsistent = continuation.consistencyError();
  if (!inconsistent.empty()) return "the continuation is inconsistent: " + inconsistent;
  const PlanStance& from = plan_.stances[at_stance];
  const PlanStance& start = continuation.stances.front();
  for (Leg leg : kAllLegs) {
    const Foothold& a = from.feet[index(leg)];
    const Foothold& b = start.feet[index(leg)];
    if ((a.p_world - b.p_world).norm() > kSplicePositionTolerance_m ||
        a.n_world.normalized().dot(b.n_world.normalized()) < std::cos(kSpliceAngleTolerance_rad)) {
      return std::string("the continuation's foot ") + toString(leg) + " is not where stance " +
             std::to_string(at_stance) + " has it";
    }
  }
  // The phase that starts from stance `at_stance`: the shift before its step, or the final shift.
  const int first_phase = 2 * at_stance;
  const GaitPhase& replaced = phases_[first_phase];
  double t0 = replaced.start_s;
  if (now_s > replaced.start_s) {
    // Only the final shift may be replaced once it has begun, and only when its motion is over:
    // the robot stands in the last stance, its body where the continuation starts it.
    if (replaced.type != PhaseType::kFinalShift ||
        now_s < replaced.start_s + replaced.hold_s + replaced.motion_s) {
      return "stance " + std::to_string(at_stance) + "'s phase has begun";
    }
    const BodyReference standing = body(now_s);
    const Eigen::Vector3d dp =
        standing.T_world_base.translation() - start.T_world_base.translation();
    if (dp.norm() > kSplicePositionTolerance_m ||
        rotationAngle(standing.T_world_base, start.T_world_base) > kSpliceAngleTolerance_rad) {
      return "the continuation's body does not start where the robot stands";
    }
    t0 = now_s;
  } else {
    const Eigen::Vector3d dp = from.T_world_base.translation() - start.T_world_base.translation();
    if (dp.norm() > kSplicePositionTolerance_m ||
        rotationAngle(from.T_world_base, start.T_world_base) > kSpliceAngleTolerance_rad) {
      return "the continuation's body does not start where stance " + std::to_string(at_stance) +
             " has it";
    }
  }
  // Steps already scheduled keep their lift when the continuation's plan has another.
  for (int k = 0; k < at_stance; ++k) {
    plan_.steps[k].swing_clearance_m = plan_.swingClearance_m(plan_.steps[k]);
  }
  plan_.stances.resize(at_stance);
  plan_.steps.resize(at_stance);
  plan_.stances.insert(plan_.stances.end(), continuation.stances.begin(),
                       continuation.stances.end());
  plan_.steps.insert(plan_.steps.end(), continuation.steps.begin(), continuation.steps.end());
  plan_.T_world_base_final = continuation.T_world_base_final;
  plan_.swing_clearance_m = continuation.swing_clearance_m;
  plan_.body_path_world = continuation.body_path_world;
  phases_.resize(first_phase);
  swings_.resize(at_stance);
  appendPhases(robot, static_cast<size_t>(at_stance), t0);
  return {};
}

double GaitSchedule::liftOff_s(int step) const { return phases_[swingPhase(step)].start_s; }
double GaitSchedule::touchdown_s(int step) const {
  const GaitPhase& p = phases_[swingPhase(step)];
  return p.end_s - p.roll_s;
}

}  // namespace ferroclimb

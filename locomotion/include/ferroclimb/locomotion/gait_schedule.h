#pragma once
// GaitSchedule: the crawl's contact schedule in time. It turns a FootholdPlan (what to do) into
// phases (when): before each step a body shift with all four feet down, lasting at least the
// configured four-feet time for the stance's orientation (published: 0.6 s on wall and ceiling so
// that three feet always hold full force, 0.2 s on the ground); then the swing of one leg. It gives
// the body and ankle references at any time (for the controller's tick and for the MPC horizon),
// the magnet command times offset before lift-off and touchdown to absorb the EPM's switching
// times, and it is retimed when a phase ends early or late (early/late touchdown, a lift-off held
// back by the safety check). On the ground the shift's body motion continues into the swing
// (GaitConfig::ground_shift_into_swing).

#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "ferroclimb/core/foothold_plan.h"
#include "ferroclimb/core/robot_model.h"
#include "ferroclimb/locomotion/trajectories.h"

namespace ferroclimb {

struct GaitConfig {
  /// Swing duration, by the orientation of the surface the foot leaves (on the ground the magnets
  /// do not carry the robot, so the legs may move faster).
  double swing_duration_s = 0.4;
  double swing_duration_ground_s = 0.27;
  /// Swing duration of plan step `step` given whether its stance is ground.
  double swingDuration(bool ground) const {
    return ground ? swing_duration_ground_s : swing_duration_s;
  }
  /// All-four-feet time before a step, by the orientation of the stance surface.
  double four_feet_ground_s = 0.2;
  double four_feet_climbing_s = 0.6;
  /// A stance counts as ground when its mean foot normal is within this angle of "up" (−gravity).
  double ground_max_tilt_deg = 30.0;
  /// On the ground the body shift before a step goes on into that step's swing for this fraction
  /// of the swing (the foot lifts while the body still moves, and the plan's swing pose is
  /// reached before the foot can touch down: less than CrawlControllerConfig's
  /// touchdown_min_progress). Spread over more time, the shift needs less acceleration, so less
  /// tangential force at the feet. Walls and ceilings keep the plan's shift-then-swing, with three
  /// feet on their magnets through every swing.
  double ground_shift_into_swing = 0.6;
  /// A swing lasts at least as long as keeps the leg's joints, following the trajectory under the
  /// step's body pose, at or below this fraction of the actuators' speed limit. The planner's
  /// corner steps (up to 0.45 m) asked up to 30 rad/s in 0.4 s against the motors' 10.5 rad/s:
  /// the foot lagged its path and landed off target. The built-in crawls peak at 7.9 (wall,
  /// ceiling) and 10.2 rad/s (ground). The path is followed relative to the body as it is planned
  /// to move (on the ground it still shifts during the swing's first part,
  /// ground_shift_into_swing), as the MPC's swing set-points feed it forward. Below 1: a motor at
  /// its speed limit has no torque left to follow the swing's deceleration (the simulator's motors
  /// saturate as real ones do), and with swings planned at the limit feet overshot their touchdown
  /// by up to 3.5 cm, their pads swinging on the ankle's springs. 0.8 together with the approach
  /// below: 22 of 22 test walks at the goal (bench walk variants that held or fell), against 20
  /// with the approach alone and 19 with 0.8 alone (docs/LOCOMOTION.md). For climbing swings;
  /// ground swings have their own.
  double swing_max_joint_speed_fraction = 0.8;
  /// The same for swings that leave the ground. At 0.8 the slower ground swings (the body's shift
  /// goes on into them, ground_shift_into_swing) put a tibia onto a ship rib in 3 of 4
  /// ship_hull_ribs variants that walk at 1.0 (17, 22, 37 of `bench walk`).
  double swing_max_joint_speed_fraction_ground = 1.0;
  /// The fraction for a swing from a ground stance or not.
  double swingMaxJointSpeedFraction(bool ground) const {
    return ground ? swing_max_joint_speed_fraction_ground : swing_max_joint_speed_fraction;
  }
  /// Every climbing swing ends with a slow approach: the last touchdown_approach_m of its path
  /// (along the new surface's normal) at a peak speed of touchdown_approach_speed_m_s (minimum
  /// jerk; 0.094 s for 1 cm at 0.2 m/s), after the curve before it has brought the foot to rest.
  /// The passive ankle's centring springs are soft (0.5 N·m/rad): where the curve ran into the
  /// touchdown, the foot's deceleration swung the pad on them by up to 30°, at up to 19 rad/s, as
  /// it touched, so pads met the surface 10-25° more tilted than planned and some turned over
  /// (ceiling_to_wall 4 of `bench walk`: a safe hold, foot_slip). The approach gives the swinging
  /// pad time to settle on its damped springs (time constant about 0.04 s). 0: none.
  double touchdown_approach_m = 0.01;
  double touchdown_approach_speed_m_s = 0.2;
  /// The approach of swings that leave the ground (0: none). A 1 cm approach at full speed put a
  /// tibia onto a rib in ship_hull_ribs variant 47, which walks without it (with both, the ground
  /// pads of ground_to_wall 20, 23 and 29 land as planned; without, they turn over and hold).
  double touchdown_approach_ground_m = 0.0;
  double touchdownApproach_m(bool ground) const {
    return ground ? touchdown_approach_ground_m : touchdown_approach_m;
  }
  /// How long that approach takes (minimum jerk at touchdown_approach_speed_m_s peak).
  double touchdownApproach_s(bool ground) const {
    const double h = touchdownApproach_m(ground);
    return h > 0.0 ? 1.875 * h / touchdown_approach_speed_m_s : 0.0;
  }
  /// Shifts last at least distance / max_body_speed and angle / max_body_rate (mean values).
  double max_body_speed_m_s = 0.4;
  double max_body_rate_rad_s = 0.6;
  /// After a step marked PlanStep::magnetise_before_shift the next shift begins with the body
  /// standing still this long, until the foot that has just landed holds on its magnet
  /// (MagnetParams: pulses_for_full_force × switch_on_s after its swing ends, when the MPC counts
  /// its adhesion). Without it that shift's acceleration falls on three feet while the fourth
  /// presses its unmagnetised pad; at a corner the MPC asked that pad for shear beyond its tipping
  /// cone and the pads peeled.
  double magnetise_hold_s = 0.36;
  /// The magnet of a landing foot is commanded on this long before the planned touchdown.
  double magnet_on_lead_s = 0.09;
  /// The magnet of a lifting foot is commanded off this long before the planned lift-off (the EPM's
  /// switch-off time).
  double magnet_off_lead_s = 0.35;
  /// Late touchdown: the ankle keeps descending along the normal at this speed for at most this
  /// depth before the touchdown counts as missed.
  double touchdown_search_speed_m_s = 0.08;
  double touchdown_search_depth_m = 0.03;
  /// A pad that touches down tilted is rolled flat at this rate (core/pad_landing.h).
  double pad_roll_rate_rad_s = 3.0;

  /// The magnet timings of `magnet` (switch-off time as the off lead).
  static GaitConfig forMagnet(const MagnetParams& magnet);
};

enum class PhaseType { kShift, kSwing, kFinalShift };

struct GaitPhase {
  PhaseType type = PhaseType::kShift;
  int step = -1;  ///< plan step (the shift before it, or its swing); -1 for the final shift
  double start_s = 0.0;
  double end_s = 0.0;
  /// Duration of the planned motion (body shift or swing) from start_s; a phase retimed to end
  /// later holds the motion's end until end_s, so a retimed phase never makes the reference jump.
  /// A ground shift's motion may outlast the phase and end inside the following swing.
  double motion_s = 0.0;
  /// A swing's last roll_s of motion_s roll its pad flat after the touchdown (trajectories.h).
  double roll_s = 0.0;
  /// A shift's body stands still for its first hold_s (the foot that has just landed magnetises);
  /// its motion runs from start_s + hold_s.
  double hold_s = 0.0;
};

/// Reference of one foot at a time: stance (its foothold) or swing (on its trajectory).
struct FootReference {
  bool stance = true;
  PointReference ankle_world;  ///< ankle centre (foot_length_m above the magnet face along n)
  Eigen::Vector3d n_world =
      Eigen::Vector3d::UnitZ();  ///< normal of the surface it stands on or aims at
  int surface_id = -1;
  double quality = 1.0;
  double since_touchdown_s = 1e9;  ///< time in stance so far (∞ for the start stance)
};

class GaitSchedule {
 public:
  GaitSchedule(const FootholdPlan& plan, const RobotModel& robot, const GaitConfig& config,
               const Eigen::Vector3d& gravity_world, double start_time_s);

  const FootholdPlan& plan() const { return plan_; }
  const GaitConfig& config() const { return config_; }
  const std::vector<GaitPhase>& phases() const { return phases_; }
  /// Index of the phase at `t_s` (the last one after the end, 0 before the start).
  int phaseAt(double t_s) const;
  double startTime_s() const { return phases_.front().start_s; }
  double endTime_s() const { return phases_.back().end_s; }
  bool finished(double t_s) const { return t_s >= endTime_s(); }

  BodyReference body(double t_s) const;
  FootReference foot(Leg leg, double t_s) const;
  /// Whether `leg` is planned to be in stance at `t_s`.
  bool inStance(Leg leg, double t_s) const;
  /// Whether the stance of plan step `step` (stances[step]) is ground rather than wall or ceiling.
  bool groundStance(int step) const;
  /// Whether plan step `step` goes from a ground stance to a ground stance (the ground gait's
  /// release during the previous swing and touchdown timing apply to it).
  bool groundStep(int step) const { return groundStance(step) && groundStance(step + 1); }

  /// Moves the end of phase `phase` to `end_s` (it must stay after the phase's start) and every
  /// later phase with it: a late or early touchdown, a held-back lift-off.
  void retimePhaseEnd(int phase, double end_s);

  /// Hands over to another plan at a step boundary: `continuation` starts at stance `at_stance`
  /// of this plan (the same four footholds and body pose, within kSplicePositionTolerance_m and
  /// kSpliceAngleTolerance_rad) and replaces everything from there. The phases before that stance
  /// keep their times; the continuation's start at the end of the swing that leads to the stance,
  /// or, when the robot already stands in the last stance with its final shift done, at `now_s`
  /// (the phases then leave a gap before it). Refused, with the reason, when the phase that starts
  /// from `at_stance` has begun (other than such a finished final shift); empty when done.
  std::string splice(const FootholdPlan& continuation, int at_stance, const RobotModel& robot,
                     double now_s);
  static constexpr double kSplicePositionTolerance_m = 0.01;
  static constexpr double kSpliceAngleTolerance_rad = 0.05;

  /// The swing of plan step `step` (its curve, the pad's roll after it).
  const SwingTrajectory& swing(int step) const { return swings_.at(step); }
  /// Planned lift-off and touchdown of plan step `step` (the touchdown before the pad's roll).
  double liftOff_s(int step) const;
  double touchdown_s(int step) const;
  double magnetOffTime_s(int step) const { return liftOff_s(step) - config_.magnet_off_lead_s; }
  double magnetOnTime_s(int step) const { return touchdown_s(step) - config_.magnet_on_lead_s; }

 private:
  int swingPhase(int step) const { return 2 * step + 1; }
  /// The phases of steps first_step.. and the final shift, from t (swings_ holds first_step).
  void appendPhases(const RobotModel& robot, size_t first_step, double t);
  const PlanStance& stanceAt(int phase) const;

  FootholdPlan plan_;
  GaitConfig config_;
  double foot_length_m_ = 0.06;
  double max_joint_speed_rad_s_ = 0.0;         ///< a climbing swing's joints at most this fast
  double max_joint_speed_ground_rad_s_ = 0.0;  ///< a ground swing's
  Eigen::Vector3d up_world_ = Eigen::Vector3d::UnitZ();
  std::vector<GaitPhase> phases_;
  std::vector<SwingTrajectory> swings_;  ///< per step
};

}  // namespace ferroclimb

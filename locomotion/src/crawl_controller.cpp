#include "ferroclimb/locomotion/crawl_controller.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "ferroclimb/core/errors.h"
#include "ferroclimb/core/pad_landing.h"
#include "ferroclimb/locomotion/support_check.h"
#include "mpc_tracker.h"

namespace ferroclimb {

const char* toString(HoldReason reason) {
  switch (reason) {
    case HoldReason::kNone:
      return "none";
    case HoldReason::kHardwareFault:
      return "hardware_fault";
    case HoldReason::kSolverFailure:
      return "solver_failure";
    case HoldReason::kMissedTouchdown:
      return "missed_touchdown";
    case HoldReason::kReleaseRefused:
      return "release_refused";
    case HoldReason::kUnreachable:
      return "unreachable";
    case HoldReason::kFootSlip:
      return "foot_slip";
  }
  return "unknown";
}

const char* toString(MpcLatency latency) {
  switch (latency) {
    case MpcLatency::kRealTime:
      return "real_time";
    case MpcLatency::kMeasuredCpu:
      return "measured";
    case MpcLatency::kFixed:
      return "fixed";
  }
  return "unknown";
}

namespace {

/// What the controller knows of one magnet from its own commands (the driver's status arrives
/// only every 0.5 s): when it was last switched and which way, and since when the foot touches
/// (a magnetisation pulse counts only if it completes with the face on the surface).
struct MagnetTrack {
  bool on = true;
  double switched_s = -1e9;  ///< when the last commanded switch starts (the start stance: long ago)
  double contact_since_s = -1e9;
  double fraction_at_off = 1.0;
};

}  // namespace

struct CrawlController::Impl {
  Impl(const RobotModel& r, const FootholdPlan& plan, const CrawlControllerConfig& c,
       const Eigen::Vector3d& g)
      : robot(r),
        config(c),
        gravity(g),
        schedule(plan, r, c.gait, g, 0.0),
        estimator(r, c.state_source, c.ekf ? *c.ekf : BaseEkfConfig::fromRobot(r), g) {
    if (!(config.tick_period_s > 0.0) || !(config.mpc_period_s > 0.0) ||
        !(config.adhesion_safety_factor >= 1.0) || config.payload_kg < 0.0) {
      throw InputError(
          "crawl controller: tick and MPC periods must be > 0, the adhesion safety factor >= 1 "
          "and the payload >= 0");
    }
    mass_kg = robot.totalMass_kg() + config.payload_kg;
    stance.fill(true);
    if (config.source == JointTargetSource::kMpc) {
      MpcConfig mc;
      mc.payload_kg = config.payload_kg;
      mc.payload_position_base = config.payload_position_base;
      mc.tick_period_s = config.mpc_period_s;
      mc.time_limit_s = config.mpc_time_limit_s;
      // The barrier starts where the planner's joint margin ends (one number for both).
      mc.barriers.joint_position_margin_rad = robot.legGeometry().joint_limit_margin_rad;
      // The press on a landed pad the planner's landing stances hold (one number for both).
      mc.min_touchdown_force_N = robot.magnet().touchdown_press_N;
      mpc = std::make_unique<MpcTracker>(robot, mc, config.adhesion_safety_factor,
                                         config.mpc_period_s, config.tick_period_s,
                                         config.max_consecutive_solver_failures, gravity,
                                         config.mpc_latency, config.mpc_fixed_latency_s);
    }
  }

  const RobotModel& robot;
  CrawlControllerConfig config;
  Eigen::Vector3d gravity;
  GaitSchedule schedule;
  StateEstimator estimator;
  ControllerTelemetry telemetry;
  double mass_kg = 0.0;

  int phase = 0;
  std::array<bool, kNumLegs> stance{};
  std::array<MagnetTrack, kNumLegs> magnets{};
  std::array<MagnetCommand, kNumLegs> pending_magnet{};
  int off_sent_step = -1;
  int on_sent_step = -1;
  double liftoff_wait_since_s = -1.0;
  /// The force the swinging foot seemed to exert early in its swing (its own weight and motion):
  /// the level its push onto the surface and its drag while rolling are measured against.
  Eigen::Vector3d force_baseline_world = Eigen::Vector3d::Zero();
  double contact_signal_s = 0.0;
  double unreachable_s = 0.0;
  int push_samples = 0;
  bool refused_this_step = false;

  std::array<Eigen::Vector3d, kNumLegs> q_target{}, dq_target{}, tau_ff{};
  std::array<Eigen::Vector3d, kNumLegs> q_hold{};
  /// Where each stance ankle is held (the planned ankle, or where a late foot touched).
  std::array<Eigen::Vector3d, kNumLegs> stance_ankle{};
  /// Where each stance foot's pad stands (its face centre when it landed): the support check's
  /// contact point (stance_ankle is pressed into the surface).
  std::array<Eigen::Vector3d, kNumLegs> stance_face{};
  /// The planned foothold each stance foot landed for (its surface's plane, from the plan's map).
  std::array<Foothold, kNumLegs> stance_foothold{};

  std::array<double, kNumLegs> touchdown_time{};
  /// Legs the estimator takes as fixed points: in stance and settled since touchdown.
  std::array<bool, kNumLegs> anchored{};

  /// What the estimator is told of each foot: fixed (anchored, its magnet on), its magnet's hold,
  /// and the plane of its planned foothold (from the map the plan was made on).
  std::array<EkfFoot, kNumLegs> estimatorFeet(double t) const {
    std::array<EkfFoot, kNumLegs> feet;
    for (Leg leg : kAllLegs) {
      const int i = index(leg);
      EkfFoot& f = feet[i];
      // A foot whose magnet was released is no longer held: it may tip or slide while it waits
      // for its lift-off.
      f.fixed = anchored[i] && magnets[i].on;
      const double fraction = f.fixed ? magnetFraction(leg, t) : 0.0;
      f.magnet_on = magnets[i].on && fraction >= 1.0;
      f.hold_N = magnets[i].on ? fraction * robot.magnet().normal_hold_N : 0.0;
      f.surface_known = f.fixed;
      f.p_world_face = stance_foothold[i].p_world;
      f.n_world = stance_foothold[i].n_world.normalized();
    }
    return feet;
  }

  /// A foot that just touched down (possibly on an edge, still flattening) becomes a fixed point of
  /// the leg odometry only after settle time; then it is anchored where the estimate puts it.
  void updateAnchors(double t) {
    for (Leg leg : kAllLegs) {
      const int i = index(leg);
      if (!stance[i]) {
        anchored[i] = false;
      } else if (!anchored[i] && t - touchdown_time[i] >= config.touchdown_settle_s) {
        estimator.touchdown(leg);
        anchored[i] = true;
        anchor_ankle_world[i] = estimator.ankle_world(leg);
        anchor_normal_world[i] = phaseStance().feet[i].n_world.normalized();
      }
    }
  }
  /// Where each anchored ankle was when it was anchored (slip detection).
  std::array<Eigen::Vector3d, kNumLegs> anchor_ankle_world{};
  std::array<Eigen::Vector3d, kNumLegs> anchor_normal_world{};
  bool anchors_unset = true;

  /// The largest drift of an anchored ankle from its anchor; a slip beyond the threshold is a
  /// fault: no magnet may be released on a support that is weaker than believed, so the robot
  /// holds, and a magnet being released is switched on again.
  void watchSlip(double t, const RobotMeasurement& m) {
    // Until the first release all four magnets hold: nothing to stop yet (and a robot still
    // settling into its start stance moves its ankles).
    if (off_sent_step < 0) return;
    if (anchors_unset) {  // the start stance: anchored where the body state puts it then
      for (Leg leg : kAllLegs) {
        anchor_ankle_world[index(leg)] = estimator.ankle_world(leg);
        anchor_normal_world[index(leg)] = phaseStance().feet[index(leg)].n_world.normalized();
      }
      anchors_unset = false;
    }
    // Along the surface only: a pad that landed tilted and flattens moves its ankle mostly along
    // the normal, a slipping foot moves along the surface.
    double worst = 0.0;
    // A pad may stay on its edge after landing tilted, or lift on one side under load, and rock
    // as the body moves; that moves its ankle about the pad's edge (at most 2 √(l² + r²) sin(φ/2)
    // for a rotation φ: 4.6 cm for a 40° landing flattening), as a slide would. The threshold lies
    // beyond that (at 2 cm, and at 2 cm for feet landed within 10°, rocking pads put 10 of the 12
    // stored corner walks into false holds). Telling rocking from sliding at smaller distances
    // needs the pad's orientation, which the robot does not measure.
    for (Leg leg : kAllLegs) {
      const int i = index(leg);
      // A foot whose magnet was released is no longer part of the support (the release was
      // checked without it): it may tip or slide as it waits for its lift-off.
      if (!stance[i] || !anchored[i] || !magnets[i].on) continue;
      const Eigen::Vector3d d = estimator.ankle_world(leg) - anchor_ankle_world[i];
      const Eigen::Vector3d& n = anchor_normal_world[i];
      worst = std::max(worst, (d - n.dot(d) * n).norm());
    }
    telemetry.stance_foot_drift_m = worst;
    if (worst <= config.slip_threshold_m || holding) return;
    enterHold(HoldReason::kFootSlip, m);
  }
  Eigen::Vector3d body_error_integral_p = Eigen::Vector3d::Zero();
  Eigen::Vector3d body_error_integral_r = Eigen::Vector3d::Zero();
  bool holding = false;

  std::unique_ptr<MpcTracker> mpc;
  bool have_solution = false;

  /// A foot that touched down tilted, rolling its pad flat about the edge it touched with; its
  /// swing phase stays open until the roll is done.
  struct PadRoll {
    bool active = false;
    Leg leg = Leg::kLF;
    double start_s = 0.0, duration_s = 0.0, angle_rad = 0.0, touched_at_s = 0.0;
    double drag_N = 0.0;     ///< the foot's push along the roll's motion, low-passed
    double extra_rad = 0.0;  ///< rolled beyond the predicted tilt
    Eigen::Vector3d last_ankle = Eigen::Vector3d::Zero();  ///< the ankle a tick ago
    bool stopped = false;    ///< the roll's motion is over (done, or stopped by the drag) ...
    double stopped_s = 0.0;  ///< ... since then: the pad settles
    Eigen::Vector3d pivot = Eigen::Vector3d::Zero();   ///< on the pad's lowest edge
    Eigen::Vector3d axis = Eigen::Vector3d::Unit(0);   ///< turns the pad's face normal onto n
    Eigen::Vector3d ankle0 = Eigen::Vector3d::Zero();  ///< where the ankle touched
    /// Where the ankle stood when the roll stopped: a pad pressed flat from an edge is pressed
    /// along the normal from there.
    Eigen::Vector3d ankle_stopped = Eigen::Vector3d::Zero();
    Eigen::Vector3d n = Eigen::Vector3d::Unit(2);  ///< the planned surface normal
    /// A point of the foothold's plane: the pad is flat where the ankle stands foot_length above
    /// it. (The plane through the pivot need not be: the pivot is where the tibia's axis says the
    /// pad's lowest edge is, and a pad that swung on its springs touched elsewhere.)
    Eigen::Vector3d surface = Eigen::Vector3d::Zero();
    bool on_edge = false;  ///< settling, and still standing on an edge
  } roll;

  /// How much higher the rolling foot's ankle stands above its foothold's plane than a flat pad
  /// puts it: r sin θ − L (1 − cos θ) for a pad tilted θ on its edge.
  double padHeight_m(const Eigen::Vector3d& ankle) const {
    return roll.n.dot(ankle - roll.surface) - footLength();
  }

  /// Starts a roll if the pad touched tilted: the springs held it along the tibia in the air, so
  /// its face normal is the tibia's axis reversed, and it touched with the edge lowest along the
  /// normal of its foothold `to`.
  bool startRoll(Leg leg, const Foothold& to, double touched_at_s, double t) {
    const Eigen::Vector3d n = to.n_world.normalized();
    const Eigen::Matrix3d R = telemetry.estimate.T_world_base.linear();
    const Eigen::Vector3d axis =
        -(R * robot.leg(leg).tibiaDirection_base(telemetry.estimate.q_legs[index(leg)]));
    const Eigen::Vector3d ankle = estimator.ankle_world(leg);
    const PadLanding r = padRoll(ankle, axis, n, robot.magnet().pad_radius_m, footLength());
    if (!(r.tilt_rad >= config.pad_roll_min_tilt_rad) || r.axis_world.isZero()) {
      // The tibia stands (nearly) square to the surface, but the ankle stands as high as a pad
      // on its edge puts it: the pad swung on its springs. It settles under the press (and the
      // magnet) before it stands, as a rolled pad does; pressed at once by the stance, such pads
      // stayed 12-19° tilted.
      PadRoll settle;
      settle.n = n;
      settle.surface = to.p_world;
      roll = settle;  // padHeight_m reads the plane from `roll`
      if (!(padHeight_m(ankle) > config.pad_edge_height_m)) return false;
      roll.active = true;
      roll.leg = leg;
      roll.start_s = roll.stopped_s = t;
      roll.stopped = true;  // nothing to roll: it settles (the pivot is not used)
      roll.ankle_stopped = ankle;
      roll.touched_at_s = touched_at_s;
      roll.ankle0 = roll.last_ankle = ankle;
      return true;
    }
    roll.active = true;
    roll.leg = leg;
    roll.start_s = t;
    roll.angle_rad = r.tilt_rad;
    // At the roll rate, and slower where the leg would need more than the motors' speed: the
    // minimum-jerk angle peaks at 1.875 × its mean rate, the ankle moving at rate × |ankle − pivot|
    // (the body stands still in a swing).
    const Eigen::Vector3d& q = telemetry.estimate.q_legs[index(leg)];
    const Eigen::FullPivLU<Eigen::Matrix3d> lu(robot.leg(leg).jacobian(q));
    const Eigen::Vector3d v_per_rate = R.transpose() * r.axis_world.cross(ankle - r.pivot_world);
    const double dq_per_rate =
        lu.isInvertible() ? Eigen::Vector3d(lu.solve(v_per_rate)).cwiseAbs().maxCoeff() : 0.0;
    const bool ground = schedule.groundStance(schedule.phases()[phase].step);
    const double max_rate = config.gait.swingMaxJointSpeedFraction(ground) *
                            robot.actuator().max_speed_rad_s / std::max(dq_per_rate, 1e-9);
    const double rate = std::min(config.gait.pad_roll_rate_rad_s, max_rate / 1.875);
    roll.duration_s = std::max(2.0 * config.tick_period_s, r.tilt_rad / rate);
    roll.touched_at_s = touched_at_s;
    roll.drag_N = 0.0;
    roll.extra_rad = 0.0;
    roll.stopped = false;
    roll.on_edge = false;
    roll.pivot = r.pivot_world;
    roll.surface = to.p_world;
    roll.axis = r.axis_world;
    roll.ankle0 = ankle;
    roll.last_ankle = ankle;
    roll.n = n;
    return true;
  }

  /// Where the swinging foot of the current phase is sent: along its curve, and from the curve's
  /// end (where it should touch) straight down the normal until it touches (the schedule's roll
  /// after the curve is for a pad that touched: the controller rolls it from where it did).
  bool searching(double t) const {
    const GaitPhase& p = schedule.phases()[phase];
    return p.type == PhaseType::kSwing && !roll.active && t >= curveEnd_s() &&
           !stance[index(schedule.plan().steps[p.step].leg)];
  }
  /// When the current swing's curve ends (its start does not move while it runs).
  double curveEnd_s() const {
    const GaitPhase& p = schedule.phases()[phase];
    return p.start_s + schedule.swing(p.step).touchdown_s();
  }
  void searchReference(double t, Eigen::Vector3d* p_ref, Eigen::Vector3d* v_ref) const {
    const GaitPhase& p = schedule.phases()[phase];
    const SwingTrajectory& swing = schedule.swing(p.step);
    const GaitConfig& g = schedule.config();
    const double since = t - curveEnd_s();
    const double depth =
        std::clamp(since * g.touchdown_search_speed_m_s, 0.0, g.touchdown_search_depth_m);
    *p_ref = swing.target() - depth * swing.targetNormal();
    *v_ref = depth < g.touchdown_search_depth_m
                 ? Eigen::Vector3d(-g.touchdown_search_speed_m_s * swing.targetNormal())
                 : Eigen::Vector3d::Zero();
  }

  /// The rolling ankle's reference at t: on the circle about the pivot (minimum-jerk in angle).
  void rollReference(double t, Eigen::Vector3d* p, Eigen::Vector3d* v) const {
    if (roll.stopped) {
      // Settling: the ankle goes where the press and the magnet take it (a pad within its flip
      // angle of flat flattens under a press, if its ankle may move with it).
      *p = estimator.ankle_world(roll.leg);
      v->setZero();
      // A pad still on an edge is pressed down to where a flat pad puts the ankle, and further by
      // the touchdown press, with the leg's full gains (writeCommand; the swing's, as stiff as the
      // stance's) instead of the roll's soft ones: the soft 15 N press did not flatten a pad left
      // 15° tilted on a wall against its springs; this one does. On ground the roll's gains stay
      // (pad_edge_press_soft_on_ground: there the full press lifted the body).
      // Along the normal only: the reference keeps where the ankle stood when the roll stopped
      // across it. (Following the ankle across as well, the joints' stiffness, not isotropic in
      // space, pushed the ankle sideways with every tick's press: a ground pad touched 12° tilted
      // was tipped over its edge to 43° in 0.2 s, and the body rose 4 cm until a knee hit.)
      if (roll.on_edge) {
        const Eigen::Vector3d& n = roll.n;
        *p = roll.ankle_stopped + n.dot(*p - roll.ankle_stopped) * n -
             (padHeight_m(*p) + config.touchdown_press_m) * n;
      }
      return;
    }
    const MinJerk m = minJerk((t - roll.start_s) / roll.duration_s);
    const Eigen::Vector3d r =
        Eigen::AngleAxisd(m.s * roll.angle_rad, roll.axis) * (roll.ankle0 - roll.pivot);
    *p = roll.pivot + r;
    *v = (m.ds_dtau / roll.duration_s * roll.angle_rad) * roll.axis.cross(r);
  }

  double footLength() const { return robot.legGeometry().foot_length_m; }

  /// A foothold of normal n on ground: within the gait's ground tilt of up.
  bool groundFoothold(const Eigen::Vector3d& n) const {
    return n.normalized().dot(-gravity.normalized()) >=
           std::cos(config.gait.ground_max_tilt_deg * M_PI / 180.0);
  }

  /// When the rolling pad is expected to stand, settled, and take load. Until then the swing
  /// phase stays open, so the body's next shift starts no earlier: the support the shift needs
  /// includes the landed foot (a shift begun on three feet loaded them beyond their pull limits on
  /// a ceiling, and the MPC's solutions diverged). (A roll that goes on past its planned time to
  /// lay the pad flat is expected done now.)
  double rollLoadedFrom_s(double t) const {
    return std::max(t, (roll.stopped ? roll.stopped_s : roll.start_s + roll.duration_s) +
                           config.pad_roll_settle_s);
  }

  /// Fraction of full holding force of a foot's magnet at time t, from the commands sent.
  double magnetFraction(Leg leg, double t) const {
    const MagnetParams& mp = robot.magnet();
    const MagnetTrack& m = magnets[index(leg)];
    if (!m.on) return t - m.switched_s < mp.switch_off_s ? m.fraction_at_off : 0.0;
    // Pulses k = 1..N complete at switched + k · switch_on; those that completed by t with the
    // foot down count: k from ⌈(contact − switched) / on⌉ to ⌊(t − switched) / on⌋ (closed form: a
    // configuration may ask for any number of pulses).
    const double n = mp.pulses_for_full_force;
    const double k_last = std::min(n, std::floor((t + 1e-9 - m.switched_s) / mp.switch_on_s));
    const double k_first =
        std::max(1.0, std::ceil((m.contact_since_s - 1e-9 - m.switched_s) / mp.switch_on_s));
    const double counted = std::max(0.0, k_last - k_first + 1.0);
    return counted / n;
  }

  bool magnetCycleDone(Leg leg, double t) const {
    const MagnetParams& mp = robot.magnet();
    const MagnetTrack& m = magnets[index(leg)];
    return m.on ? t >= m.switched_s + mp.pulses_for_full_force * mp.switch_on_s - 1e-9
                : t >= m.switched_s + mp.switch_off_s - 1e-9;
  }

  /// Allowed normal pull of a foot's magnet at time t: capacity × quality ÷ safety factor.
  double allowedAdhesion(Leg leg, double t, double quality) const {
    return magnetFraction(leg, t) * robot.magnet().normal_hold_N * quality /
           config.adhesion_safety_factor;
  }

  bool magnetFullyOff(Leg leg, double t) const {
    return !magnets[index(leg)].on && magnetCycleDone(leg, t);
  }

  void commandMagnet(Leg leg, bool on, double t) {
    MagnetTrack& m = magnets[index(leg)];
    if (m.on == on) return;
    // A switch in progress completes before the next one starts (the EPM's driver,
    // sim/epm_model.h): an off during the magnetisation cycle waits for the pulse under way, an on
    // during the demagnetisation for its end. (An off sent 0.09 s after an on, when a foot steps
    // twice in a row, demagnetised only after the first pulse: the foot lifted still
    // half-magnetised and tore the body down.)
    // A command sent in the tick a pulse completes may find the next one started (the driver
    // handles its pulse first; the pulses' ends fall on control ticks): within half a tick of a
    // pulse's end, the next pulse counts as under way. (Taken as released at the end of the
    // first, ground_to_wall variant 0's RF lifted with its magnet at full force.)
    const MagnetParams& mp = robot.magnet();
    double start_s = t;
    const double cycle_s = mp.pulses_for_full_force * mp.switch_on_s;
    if (m.on && t < m.switched_s + cycle_s) {
      const double pulses_done =
          std::floor((t - m.switched_s + 0.5 * config.tick_period_s) / mp.switch_on_s);
      start_s = m.switched_s + std::min(cycle_s, (pulses_done + 1.0) * mp.switch_on_s);
    } else if (!m.on && t < m.switched_s + mp.switch_off_s) {
      start_s = m.switched_s + mp.switch_off_s;
    }
    if (!on) m.fraction_at_off = magnetFraction(leg, t);
    m.on = on;
    m.switched_s = start_s;
    pending_magnet[index(leg)] = on ? MagnetCommand::kOn : MagnetCommand::kOff;
  }

  /// Can the stance feet other than `without` hold the robot at time t? `lifting_contact`: the
  /// released foot still touches (it may push, not pull).
  bool supportHolds(Leg without, double t, bool released_still_touches) const {
    const PlanStance& ps = phaseStance();
    std::array<SupportContact, kNumLegs> contacts;
    for (Leg leg : kAllLegs) {
      const int i = index(leg);
      if (!stance[i]) continue;
      if (leg == without && !released_still_touches) continue;
      SupportContact& c = contacts[i];
      c.active = true;
      c.n_world = ps.feet[i].n_world.normalized();
      c.p_world = stance_face[i];
      // The MPC's cones: a release this check allows must leave the MPC forces it may use.
      c.friction_coefficient = robot.stanceFrictionCoefficient();
      // The cone takes what the magnet holds; the pull limit keeps the safety factor.
      const double allowed = leg == without ? 0.0 : allowedAdhesion(leg, t, ps.feet[i].quality);
      c.adhesion_N = allowed * config.adhesion_safety_factor;
      c.pull_limit_N = allowed;
    }
    return checkSupport(contacts, mass_kg, centreOfMass_world(contacts), gravity,
                        config.support_cone_shrink)
        .feasible;
  }

  /// The centre of mass of the robot at its estimated pose and joint angles, each foot's axis
  /// along the mean normal of the `contacts` (the passive ankles hang so), with the payload: the
  /// planner's model (StaticStabilityChecker::massAndCom_world). With the nominal stance's centre
  /// instead, 2 cm from this on corner stances, releases the planner had checked with an
  /// adhesion margin of 0.11 were refused (wall_to_ground variants 18 and 19 of bench walk).
  Eigen::Vector3d centreOfMass_world(const std::array<SupportContact, kNumLegs>& contacts) const {
    const Eigen::Isometry3d& T = telemetry.estimate.T_world_base;
    Eigen::Vector3d n_world = Eigen::Vector3d::Zero();
    for (const SupportContact& c : contacts) {
      if (c.active) n_world += c.n_world;
    }
    const Eigen::Vector3d n_base =
        n_world.norm() > 1e-9 ? Eigen::Vector3d(T.linear().transpose() * n_world).normalized()
                              : Eigen::Vector3d::UnitZ();
    const RigidBodyProperties rb = robot.rigidBody(telemetry.estimate.q_legs, n_base);
    return T * ((rb.mass_kg * rb.com_base + config.payload_kg * config.payload_position_base) /
                (rb.mass_kg + config.payload_kg));
  }

  const PlanStance& phaseStance() const {
    const GaitPhase& p = schedule.phases()[phase];
    const FootholdPlan& plan = schedule.plan();
    if (p.type == PhaseType::kFinalShift) return plan.stances.back();
    return plan.stances[p.step];
  }

  /// The safe hold: the joints held at `q`, every standing foot's magnet on (one being released
  /// under a foot that still stands is switched on again; its pulses count from t).
  void holdAt(HoldReason reason, const std::array<Eigen::Vector3d, kNumLegs>& q, double t) {
    if (holding) return;
    for (Leg leg : kAllLegs) {
      if (stance[index(leg)] && !magnets[index(leg)].on) commandMagnet(leg, true, t);
    }
    holding = true;
    telemetry.mode = ControllerMode::kHolding;
    telemetry.hold_reason = reason;
    q_hold = q;
  }
  /// A fault: held where the joints are measured.
  void enterHold(HoldReason reason, const RobotMeasurement& m) {
    std::array<Eigen::Vector3d, kNumLegs> q;
    for (Leg leg : kAllLegs) {
      for (int j = 0; j < kJointsPerLeg; ++j) {
        q[index(leg)][j] = m.joints[jointIndex(leg, j)].position_rad;
      }
    }
    holdAt(reason, q, m.time_s);
  }

  /// The force the foot of `leg` exerts on what it touches, world frame, from the measured joint
  /// torques (τ = Jᵀ f); zero where the leg is singular.
  Eigen::Vector3d exertedForce_world(Leg leg, const RobotMeasurement& m) const {
    const Eigen::Vector3d& q = telemetry.estimate.q_legs[index(leg)];
    Eigen::Vector3d tau;
    for (int j = 0; j < kJointsPerLeg; ++j) tau[j] = m.joints[jointIndex(leg, j)].torque_Nm;
    const Eigen::FullPivLU<Eigen::Matrix3d> lu(robot.leg(leg).jacobian(q).transpose());
    if (!lu.isInvertible()) return Eigen::Vector3d::Zero();
    return telemetry.estimate.T_world_base.linear() * Eigen::Vector3d(lu.solve(tau));
  }

  /// The swinging foot of the current phase stands: held where it is now, pressed a little
  /// further along the normal, but never beyond the planned ankle position when it touched short
  /// of it (the surface may be higher than planned: an early touchdown). `tilted`: it has not
  /// rolled flat, so it touched with its lowest corner, tilted by the ankle's tilt θ (the springs
  /// hold the foot along the tibia in the air), and flat its ankle is r sin θ − l (1 − cos θ)
  /// closer to the surface (r: the pad's corner radius, l: the foot length).
  void land(Leg leg, const PlanStep& step, double touched_at_s, double t, bool tilted) {
    const Eigen::Vector3d n_to = step.to.n_world.normalized();
    const Eigen::Vector3d target = step.to.p_world + footLength() * n_to;
    const Eigen::Vector3d touched = estimator.ankle_world(leg);
    const double short_by = n_to.dot(touched - target);
    double flatten = 0.0;
    if (tilted) {
      const Eigen::Vector3d n_base = telemetry.estimate.T_world_base.linear().transpose() * n_to;
      const double tilt =
          robot.leg(leg).ankleTilt_rad(telemetry.estimate.q_legs[index(leg)], n_base);
      flatten = std::max(0.0, config.foot_pad_corner_radius_m * std::sin(tilt) -
                                  footLength() * (1.0 - std::cos(tilt)));
    }
    const double wanted = flatten + config.touchdown_press_m;
    const double press = short_by > 0.0 ? std::min(short_by, wanted) : wanted;
    stance[index(leg)] = true;
    stance_ankle[index(leg)] = touched - press * n_to;
    stance_face[index(leg)] = touched - footLength() * n_to;
    stance_foothold[index(leg)] = step.to;
    touchdown_time[index(leg)] = t;
    // On the ground (fast steps) the swing ends when the foot touched, so that the signal's
    // persistence is not added to every step; a foot that rolled flat ends it now (the body's
    // shift that follows must not start in the past).
    const int step_index = schedule.phases()[phase].step;
    schedule.retimePhaseEnd(phase, schedule.groundStep(step_index) && tilted ? touched_at_s : t);
    ++telemetry.steps_completed;
  }

  void advance(double t, const RobotMeasurement& m) {
    const FootholdPlan& plan = schedule.plan();
    const double tick = config.tick_period_s;
    for (int guard = 0; guard < 4; ++guard) {
      const GaitPhase& p = schedule.phases()[phase];
      if (p.type == PhaseType::kFinalShift) {
        if (t >= p.end_s) telemetry.mode = ControllerMode::kFinished;
        return;
      }
      const PlanStep& step = plan.steps[p.step];
      const Leg leg = step.leg;
      if (p.type == PhaseType::kSwing && roll.active) {
        // A pad that is flat already (or was tilted otherwise than its tibia says: it swings on
        // its springs) is not rolled but dragged: the foot then pushes along the roll's motion
        // with more than a rolling pad's springs resist, and the roll stops there. Then the
        // pressing, compliant leg lets the pad settle flat under the magnet for a moment.
        if (!roll.stopped) {
          Eigen::Vector3d p_ref, v_ref;
          rollReference(t, &p_ref, &v_ref);
          const Eigen::Vector3d along = roll.axis.cross(p_ref - roll.pivot).normalized();
          // (Low-passed over about 10 ticks; not in the touchdown's own impact.)
          const double drag_N = along.dot(exertedForce_world(leg, m) - force_baseline_world);
          roll.drag_N += 0.1 * (drag_N - roll.drag_N);
          // Past the predicted tilt (the pad hung off its tibia's axis), the roll goes on while
          // the ankle still stands higher above the surface (the plane through the pivot) than a
          // flat pad puts it: r sin θ − L (1 − cos θ) for a residual tilt θ, 1.5 mm at 3°.
          const Eigen::Vector3d ankle_now = estimator.ankle_world(leg);
          const double height = roll.n.dot(ankle_now - roll.pivot) - footLength();
          // The drag stops the roll of a pad that lies (nearly) flat; one whose ankle still stands
          // as high above its foothold's plane as a pad on its edge puts it is rolling, and is
          // stopped only beyond twice that drag. (Stopped by the drag alone, pads on a ceiling
          // stood 18-30° tilted, rolled over under load and peeled.)
          const bool dragged = t - roll.start_s >= config.pad_roll_blank_s &&
                               roll.drag_N > config.pad_roll_max_drag_N &&
                               (padHeight_m(ankle_now) <= config.pad_edge_height_m ||
                                roll.drag_N > 2.0 * config.pad_roll_max_drag_N);
          const bool done = t - roll.start_s >= roll.duration_s;
          if (done && !dragged && height > config.pad_roll_flat_height_m &&
              roll.extra_rad < config.pad_roll_max_extra_rad) {
            const double step = config.gait.pad_roll_rate_rad_s * 0.25 * tick;
            roll.angle_rad += step;
            roll.extra_rad += step;
          } else if (dragged || done) {
            roll.stopped = true;
            roll.stopped_s = t;
            roll.ankle_stopped = estimator.ankle_world(leg);
          }
        }
        // Settled once the ankle has (nearly) stopped following the pad, at the latest after
        // pad_roll_settle_s.
        const Eigen::Vector3d ankle = estimator.ankle_world(leg);
        const double ankle_speed = (ankle - roll.last_ankle).norm() / tick;
        roll.last_ankle = ankle;
        // A pad still standing on an edge (its ankle higher above its foothold's plane than a flat
        // pad puts it) is pressed flat, stiffly (rollReference), for up to pad_roll_flatten_s. Not
        // by the IK baseline: its stance legs hold the body by position alone, and the press lifted
        // the body off its reference until a leg lost its reach.
        const bool flat = padHeight_m(ankle) <= config.pad_edge_height_m;
        const bool on_edge = roll.stopped && !flat && config.source == JointTargetSource::kMpc;
        roll.on_edge = on_edge;
        const double since_stop = t - roll.stopped_s;
        const bool settled =
            roll.stopped &&
            ((since_stop >= config.pad_roll_min_settle_s && !on_edge &&
              ankle_speed < config.pad_roll_settled_speed_m_s) ||
             since_stop >= (on_edge ? config.pad_roll_flatten_s : config.pad_roll_settle_s));
        if (!settled) {
          schedule.retimePhaseEnd(phase, std::max(t + tick, rollLoadedFrom_s(t)));
          return;
        }
        roll.active = false;
        land(leg, step, roll.touched_at_s, t, false);
        ++phase;
        continue;
      }
      if (p.type == PhaseType::kShift) {
        if (t < p.start_s) return;
        // Release the magnet of the foot that lifts next, ahead of lift-off, only when the other
        // feet hold the robot (the released foot still touches and may push).
        if (off_sent_step < p.step && t >= schedule.magnetOffTime_s(p.step)) {
          if (supportHolds(leg, t, true)) {
            commandMagnet(leg, false, t);
            off_sent_step = p.step;
          } else if (!refused_this_step) {
            refused_this_step = true;
            ++telemetry.releases_refused;
          }
        }
        if (t + 1e-9 < p.end_s) return;
        const bool released = off_sent_step == p.step && magnetFullyOff(leg, t);
        if (released && supportHolds(leg, t, false)) {
          stance[index(leg)] = false;
          liftoff_wait_since_s = -1.0;
          refused_this_step = false;
          ++phase;
          continue;
        }
        if (liftoff_wait_since_s < 0.0) liftoff_wait_since_s = t;
        if (t - liftoff_wait_since_s > config.max_liftoff_wait_s) {
          enterHold(HoldReason::kReleaseRefused, m);
          return;
        }
        schedule.retimePhaseEnd(phase, t + tick);
        return;
      }
      // Swing. On the ground the magnet of the foot that lifts next may start switching off during
      // this swing, when its lead reaches back into it (the EPM's 0.35 s switch-off is longer than
      // the ground's four-feet time): gravity presses the robot onto the ground, and the support
      // check must still pass with the swinging foot in the air and the released one only pushing.
      // On walls and ceilings three feet keep their magnets on through every swing.
      const int next = p.step + 1;
      if (next < static_cast<int>(plan.steps.size()) && off_sent_step < next &&
          schedule.groundStep(p.step) && t >= schedule.magnetOffTime_s(next)) {
        const Leg next_leg = plan.steps[next].leg;
        if (next_leg != leg && supportHolds(next_leg, t, true)) {
          commandMagnet(next_leg, false, t);
          off_sent_step = next;
        }
      }
      // The ankle against its planned position, along the target normal, and the force the foot
      // exerts (from the measured torques).
      const Eigen::Vector3d n_to = step.to.n_world.normalized();
      const double distance =
          n_to.dot(estimator.ankle_world(leg) - (step.to.p_world + footLength() * n_to));
      const Eigen::Vector3d exerted = exertedForce_world(leg, m);
      if (on_sent_step < p.step && t >= schedule.magnetOnTime_s(p.step) &&
          distance <= config.magnet_on_distance_m) {
        commandMagnet(leg, true, t);
        on_sent_step = p.step;
      }
      // Progress along the swing's curve (the planned roll after it is the controller's own).
      const double progress = (t - p.start_s) / std::max(p.motion_s - p.roll_s, 1e-6);
      // The swing leg's own weight and motion show up in the torque-estimated push: compare with
      // its level late in the swing, before a touchdown may be signalled. (Early in the swing the
      // lift-off's acceleration dominates it: measured there, the level sat 9-20 N off the one in
      // the decelerating end of a ceiling swing, so touchdowns were noticed only at a 25-40 N push,
      // 0.05-0.1 s late, the swing's PD pressing the foot into the surface meanwhile.)
      if (progress >= config.touchdown_baseline_from_progress &&
          progress < config.touchdown_min_progress) {
        force_baseline_world = push_samples == 0
                                   ? exerted
                                   : Eigen::Vector3d(0.9 * force_baseline_world + 0.1 * exerted);
        ++push_samples;
      }
      // The push onto the surface beyond that level.
      const double push_N = -n_to.dot(exerted - force_baseline_world);
      // Blocked by the surface: the ankle stays behind its reference, which keeps descending
      // along the normal at the end of the swing and during the touchdown search.
      // The swing's reference at t: during the search the phase's end is retimed to t + tick each
      // tick, so t itself may already sit on the boundary of the next phase.
      const double t_in_swing = std::min(t, p.end_s - 1e-6);
      Eigen::Vector3d reference = schedule.foot(leg, t_in_swing).ankle_world.p;
      if (searching(t)) {
        Eigen::Vector3d v_unused;
        searchReference(t, &reference, &v_unused);
      }
      const double gap = n_to.dot(estimator.ankle_world(leg) - reference);
      const bool contact_signal =
          (progress >= config.touchdown_min_progress && push_N >= config.touchdown_force_N) ||
          (progress >= 1.0 && gap >= config.touchdown_gap_m);
      // The signal must persist: swing dynamics give short torque spikes.
      contact_signal_s = contact_signal ? contact_signal_s + config.tick_period_s : 0.0;
      if (contact_signal_s >= config.touchdown_persistence_s) {
        // The foot touched when the signal began, not when it had persisted long enough: the
        // magnet's record goes from then, and on the ground (fast steps) the schedule too, so
        // that the persistence is not added to every step.
        const double touched_at_s = t - contact_signal_s + config.tick_period_s;
        contact_signal_s = 0.0;
        push_samples = 0;
        if (on_sent_step < p.step) {
          commandMagnet(leg, true, t);
          on_sent_step = p.step;
        }
        // Pulses that completed before the touchdown may have fired in the air.
        magnets[index(leg)].contact_since_s = touched_at_s;
        if (startRoll(leg, step.to, touched_at_s, t)) {
          schedule.retimePhaseEnd(phase, std::max(t + tick, rollLoadedFrom_s(t)));
          return;
        }
        land(leg, step, touched_at_s, t, true);
        ++phase;
        continue;
      }

      if (t + tick >= p.end_s) {
        const GaitConfig& g = schedule.config();
        const double search_s = g.touchdown_search_depth_m / g.touchdown_search_speed_m_s;
        if (t - curveEnd_s() > search_s + 0.1) {
          enterHold(HoldReason::kMissedTouchdown, m);
          return;
        }
        schedule.retimePhaseEnd(phase, t + tick);
      }
      return;
    }
  }

  /// The ankle reference of every leg at time t: stance ankles where they touched down, swing
  /// ankles on their trajectory.
  FootReference ankleReference(Leg leg, double t, bool in_stance_now) const {
    FootReference ref = schedule.foot(leg, t);
    if (in_stance_now && ref.stance) {
      ref.ankle_world.p = stance_ankle[index(leg)];
      ref.ankle_world.v.setZero();
    }
    if (roll.active && roll.leg == leg) rollReference(t, &ref.ankle_world.p, &ref.ankle_world.v);
    if (!in_stance_now && !ref.stance && searching(t)) {
      searchReference(t, &ref.ankle_world.p, &ref.ankle_world.v);
    }
    return ref;
  }

  /// Stance legs move the body along its reference; swing legs place their foot in the world,
  /// from where the body really is (a body sagging on compliant joints must not make the foot land
  /// short of the surface).
  bool ikTargets(const BodyReference& body_reference, double t) {
    // The body's pose error from the estimate, fed back (proportional + integral) into the pose
    // the stance legs are solved for: joint compliance would otherwise let the body sag below its
    // reference on walls and ceilings, and a landing foot would fall short of the surface.
    const Eigen::Vector3d e_p =
        body_reference.T_world_base.translation() - telemetry.estimate.T_world_base.translation();
    const Eigen::AngleAxisd e_aa(body_reference.T_world_base.linear() *
                                 telemetry.estimate.T_world_base.linear().transpose());
    const Eigen::Vector3d e_r = e_aa.axis() * e_aa.angle();
    const double dt = config.tick_period_s;
    body_error_integral_p += config.ik_body_ki_per_s * dt * e_p;
    body_error_integral_r += config.ik_body_ki_per_s * dt * e_r;
    const double limit = config.ik_body_correction_limit_m;
    if (body_error_integral_p.norm() > limit)
      body_error_integral_p *= limit / body_error_integral_p.norm();
    if (body_error_integral_r.norm() > 5.0 * limit) {
      body_error_integral_r *= 5.0 * limit / body_error_integral_r.norm();
    }
    BodyReference reference = body_reference;
    Eigen::Vector3d dp = config.ik_body_kp * e_p + body_error_integral_p;
    if (dp.norm() > limit) dp *= limit / dp.norm();
    Eigen::Vector3d dr = config.ik_body_kp * e_r + body_error_integral_r;
    if (dr.norm() > 5.0 * limit) dr *= 5.0 * limit / dr.norm();
    reference.T_world_base.translation() += dp;
    if (dr.norm() > 1e-12) {
      reference.T_world_base.linear() =
          Eigen::AngleAxisd(dr.norm(), dr.normalized()).toRotationMatrix() *
          reference.T_world_base.linear();
    }
    BodyReference measured;
    measured.T_world_base = telemetry.estimate.T_world_base;
    measured.v_world_base = telemetry.estimate.v_world_base;
    measured.w_world_base = telemetry.estimate.T_world_base.linear() * telemetry.estimate.w_base;
    bool all_ok = true;
    for (Leg leg : kAllLegs) {
      const int i = index(leg);
      // A foot that just landed is placed from where the body is, like a swing foot, until it is
      // anchored; then its leg takes its share of the load over load_transfer_s by moving to the
      // pose the stance legs are solved for (the others are compressed by the body's weight).
      BodyReference body = stance[i] ? reference : measured;
      if (stance[i]) {
        const double since = t - touchdown_time[i] - config.touchdown_settle_s;
        const double beta =
            anchored[i] ? std::clamp(since / config.load_transfer_s, 0.0, 1.0) : 0.0;
        if (beta < 1.0) {
          body.T_world_base =
              interpolateBodyPose(measured.T_world_base, reference.T_world_base, beta);
          body.v_world_base.setZero();
          body.w_world_base.setZero();
        }
      }
      const Eigen::Isometry3d T_base_world = body.T_world_base.inverse();
      const Eigen::Matrix3d R_bw = T_base_world.linear();
      const FootReference ref = ankleReference(leg, t, stance[i]);
      const Eigen::Vector3d p_base = T_base_world * ref.ankle_world.p;
      const IkResult ik = robot.leg(leg).inverse(p_base);
      if (ik.status != IkStatus::kOk) {
        all_ok = false;
        continue;  // keep the last target of this leg
      }
      q_target[i] = ik.q;
      const Eigen::Vector3d r = ref.ankle_world.p - body.T_world_base.translation();
      const Eigen::Vector3d v_base =
          R_bw * (ref.ankle_world.v - body.v_world_base - body.w_world_base.cross(r));
      const Eigen::Matrix3d J = robot.leg(leg).jacobian(ik.q);
      const Eigen::FullPivLU<Eigen::Matrix3d> lu(J);
      dq_target[i] =
          lu.isInvertible() ? Eigen::Vector3d(lu.solve(v_base)) : Eigen::Vector3d::Zero();
      tau_ff[i].setZero();
    }
    return all_ok;
  }

  void mpcTargets(double t, const RobotMeasurement& m) {
    MpcTrackerInput in;
    in.t_s = t;
    in.measurement = &m;
    in.estimate = &telemetry.estimate;
    in.schedule = &schedule;
    in.phase = phase;
    in.stance = stance;
    in.allowed_adhesion_N = [this](Leg leg, double when, double quality) {
      return allowedAdhesion(leg, when, quality);
    };
    if (roll.active) {
      const int i = index(roll.leg);
      in.ankle_override[i] = true;
      // The MPC's horizon sees the foot without load until the roll and its settling are done.
      in.unloaded_until_s[i] = rollLoadedFrom_s(t);
      rollReference(t + config.tick_period_s, &in.ankle_override_p_world[i],
                    &in.ankle_override_v_world[i]);
    } else if (searching(t + config.tick_period_s)) {
      const GaitPhase& p = schedule.phases()[phase];
      const int i = index(schedule.plan().steps[p.step].leg);
      in.ankle_override[i] = true;
      searchReference(t + config.tick_period_s, &in.ankle_override_p_world[i],
                      &in.ankle_override_v_world[i]);
    }
    const MpcTrackerOutput& out = mpc->update(in);
    telemetry.mpc_solved_this_tick = out.solved_this_tick;
    telemetry.mpc_solve_ms = out.solve_ms;
    telemetry.mpc_compute_ms = out.compute_ms;
    telemetry.mpc_latency_ms = out.latency_ms;
    telemetry.mpc_iterations = out.iterations;
    telemetry.mpc_restarted = out.restarted;
    telemetry.mpc_result_this_tick = out.result_this_tick;
    telemetry.mpc_failed = out.failed;
    telemetry.mpc_late = out.late;
    if (out.fatal) {
      enterHold(HoldReason::kSolverFailure, m);
      return;
    }
    have_solution = out.have_solution;
    if (!have_solution) return;
    q_target = out.q;
    dq_target = out.dq;
    tau_ff = out.tau_ff;
    telemetry.f_world_planned = out.f_world;
  }

  void writeCommand(RobotCommand* cmd) {
    for (Leg leg : kAllLegs) {
      const int i = index(leg);
      const bool st = holding || stance[i];
      for (int j = 0; j < kJointsPerLeg; ++j) {
        JointCommand& jc = cmd->joints[jointIndex(leg, j)];
        jc.position_rad = holding ? q_hold[i][j] : q_target[i][j];
        jc.velocity_rad_s = holding ? 0.0 : dq_target[i][j];
        jc.torque_ff_Nm = tau_ff[i][j];
        jc.kp_Nm_per_rad = st ? config.kp_stance_Nm_per_rad : config.kp_swing_Nm_per_rad;
        jc.kd_Nm_s_per_rad = st ? config.kd_stance_Nm_s_per_rad : config.kd_swing_Nm_s_per_rad;
        if (!holding && roll.active && roll.leg == leg &&
            (!roll.on_edge || (config.pad_edge_press_soft_on_ground && groundFoothold(roll.n)))) {
          jc.kp_Nm_per_rad = config.kp_roll_Nm_per_rad;
          jc.kd_Nm_s_per_rad = config.kd_roll_Nm_s_per_rad;
        }
      }
      cmd->magnets[i] = pending_magnet[i];
      pending_magnet[i] = MagnetCommand::kKeep;
    }
  }
};

CrawlController::CrawlController(const RobotModel& robot, const FootholdPlan& plan,
                                 const CrawlControllerConfig& config,
                                 const Eigen::Vector3d& gravity_world)
    : impl_(std::make_unique<Impl>(robot, plan, config, gravity_world)) {}

CrawlController::~CrawlController() = default;

void CrawlController::start(const RobotMeasurement& m) {
  Impl& d = *impl_;
  // Re-time the schedule to start now.
  d.schedule = GaitSchedule(d.schedule.plan(), d.robot, d.config.gait, d.gravity, m.time_s);
  std::array<Eigen::Vector3d, kNumLegs> ankles;
  const PlanStance& s0 = d.schedule.plan().stances.front();
  for (Leg leg : kAllLegs) {
    const Foothold& f = s0.feet[index(leg)];
    ankles[index(leg)] = f.p_world + d.footLength() * f.n_world.normalized();
    d.q_target[index(leg)] = s0.q[index(leg)];
    d.magnets[index(leg)] = MagnetTrack{};
  }
  d.estimator.reset(m, ankles);
  d.stance_ankle = ankles;
  for (Leg leg : kAllLegs) {
    d.stance_face[index(leg)] = s0.feet[index(leg)].p_world;
    d.stance_foothold[index(leg)] = s0.feet[index(leg)];
  }
  d.anchored.fill(true);
  d.anchors_unset = true;
  d.touchdown_time.fill(-1e9);
  d.telemetry.estimate = d.estimator.update(m, d.estimatorFeet(m.time_s));
  d.phase = 0;
  d.roll = Impl::PadRoll{};
  d.holding = false;
  d.telemetry.mode = ControllerMode::kWalking;
  d.telemetry.hold_reason = HoldReason::kNone;
  if (d.mpc) d.mpc->reset();
  d.have_solution = false;
}

const ControllerTelemetry& CrawlController::update(const RobotMeasurement& m,
                                                   const HardwareStatus& status,
                                                   RobotCommand* command,
                                                   const BaseEstimate* base_state) {
  Impl& d = *impl_;
  const double t = m.time_s;
  ControllerTelemetry& tel = d.telemetry;
  tel.time_s = t;
  tel.hardware_fault = status.fault;
  tel.mpc_solved_this_tick = false;
  tel.mpc_restarted = false;
  tel.mpc_result_this_tick = false;
  tel.mpc_failed = false;
  tel.mpc_late = false;
  if (!status.ok()) d.enterHold(HoldReason::kHardwareFault, m);
  for (Leg leg : kAllLegs) {
    if (m.magnets[index(leg)].state == MagnetState::kFault) {
      d.enterHold(HoldReason::kHardwareFault, m);
    }
  }
  const std::array<EkfFoot, kNumLegs> feet = d.estimatorFeet(t);
  d.estimator.update(m, feet);
  tel.T_world_base_estimator = d.estimator.estimatorPose();
  {
    const BaseEkfStats& stats = d.estimator.filter().stats();
    tel.estimator_slips = tel.estimator_gate_refusals = tel.estimator_force_refusals = 0;
    for (int i = 0; i < kNumLegs; ++i) {
      tel.estimator_slips += stats.slips[i];
      tel.estimator_gate_refusals += stats.rejected_updates[i];
      tel.estimator_force_refusals += stats.force_refusals[i];
    }
    tel.estimator_update_us = d.estimator.lastUpdate_us();
    Eigen::Vector3d n = Eigen::Vector3d::Zero();
    for (const EkfFoot& f : feet) {
      if (f.fixed) n += f.n_world;
    }
    if (n.norm() > 1e-6) tel.support_normal_world = n.normalized();
  }
  if (base_state != nullptr) {
    d.estimator.setBaseState(base_state->T_world_base, base_state->v_world_base,
                             base_state->w_base);
  }
  tel.estimate = d.estimator.estimate();
  if (!d.holding && tel.mode == ControllerMode::kWalking) d.advance(t, m);
  d.updateAnchors(t);
  d.watchSlip(t, m);
  tel.phase = d.phase;
  tel.stance = d.stance;
  tel.reference = d.schedule.body(t);
  if (!d.holding) {
    if (d.config.source == JointTargetSource::kMpc) {
      d.mpcTargets(t, m);
      if (!d.holding && !d.have_solution) d.ikTargets(tel.reference, t);
    } else {
      // A leg whose reference is out of reach keeps its last target for a moment (a reference
      // grazing a joint limit); persistently out of reach is a fault.
      d.unreachable_s =
          d.ikTargets(tel.reference, t) ? 0.0 : d.unreachable_s + d.config.tick_period_s;
      if (d.unreachable_s > d.config.max_unreachable_s) d.enterHold(HoldReason::kUnreachable, m);
    }
  }
  // Each leg's own weight on its motors is compensated: for a foot in the air (so that the swing
  // tracks without sag and the touchdown signals see only the contact) and, with the IK baseline,
  // in stance too (its PID alone would let a leg sag off a ceiling before its magnet holds). The
  // MPC's stance torques already carry the legs' weight as part of the rigid body.
  const Eigen::Vector3d g_base = tel.estimate.T_world_base.linear().transpose() * d.gravity;
  for (Leg leg : kAllLegs) {
    const int i = index(leg);
    const bool mpc_stance =
        d.stance[i] && d.config.source == JointTargetSource::kMpc && d.have_solution;
    if (d.holding || mpc_stance) continue;
    const Eigen::Vector3d g_tau = d.robot.legGravityTorques(leg, tel.estimate.q_legs[i], g_base);
    d.tau_ff[i] =
        (d.stance[i] && d.config.source == JointTargetSource::kMpc ? d.tau_ff[i]
                                                                   : Eigen::Vector3d::Zero()) +
        g_tau;
  }
  // A rolling pad's leg is an impedance about the roll (softer than the swing, so that a pivot a
  // little off the predicted one costs small forces) that presses the pad onto the surface.
  if (!d.holding && d.roll.active) {
    const int i = index(d.roll.leg);
    const Eigen::Vector3d f_base =
        tel.estimate.T_world_base.linear().transpose() * (-d.config.pad_roll_press_N * d.roll.n);
    d.tau_ff[i] += d.robot.leg(d.roll.leg).jacobian(tel.estimate.q_legs[i]).transpose() * f_base;
  }
  d.writeCommand(command);
  return tel;
}

std::string CrawlController::replacePlan(const FootholdPlan& continuation, int at_stance) {
  Impl& d = *impl_;
  if (d.holding) return "the robot holds";
  if (continuation.stances.empty()) return "the continuation has no stance";
  if (at_stance < 0 || at_stance > static_cast<int>(d.schedule.plan().steps.size())) {
    return "the plan has no stance " + std::to_string(at_stance);
  }
  const bool finished = d.telemetry.mode == ControllerMode::kFinished;
  if (2 * at_stance < d.phase || (2 * at_stance == d.phase && !finished)) {
    return "stance " + std::to_string(at_stance) + " is behind the robot";
  }
  if (d.off_sent_step >= at_stance) {
    return "the magnet of stance " + std::to_string(at_stance) + "'s step is being released";
  }
  const std::string why = d.schedule.splice(continuation, at_stance, d.robot, d.telemetry.time_s);
  if (!why.empty()) return why;
  if (finished) d.telemetry.mode = ControllerMode::kWalking;
  return {};
}

void CrawlController::hold(HoldReason reason) {
  Impl& d = *impl_;
  d.holdAt(reason, d.telemetry.estimate.q_legs, d.telemetry.time_s);
}

const GaitSchedule& CrawlController::schedule() const { return impl_->schedule; }
const ControllerTelemetry& CrawlController::telemetry() const { return impl_->telemetry; }

}  // namespace ferroclimb

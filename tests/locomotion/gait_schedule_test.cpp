#include "ferroclimb/locomotion/gait_schedule.h"

#include <gtest/gtest.h>

#include "common/plan_pieces.h"
#include "crawl_test_support.h"
#include "ferroclimb/core/errors.h"

namespace ferroclimb {
namespace {

using test::headOf;
using test::tailOf;
using testing::crawlOnScene;
using testing::referenceRobot;
using testing::storedScene;

GaitSchedule scheduleFor(const std::string& scene_name, const GaitConfig& config) {
  const Scene scene = storedScene(scene_name);
  return GaitSchedule(crawlOnScene(scene, {}, "near"), referenceRobot(), config,
                      scene.gravity_world, 1.0);
}

TEST(GaitSchedule, FourFeetTimeFollowsTheOrientation) {
  GaitConfig config;
  config.four_feet_ground_s = 0.2;
  config.four_feet_climbing_s = 0.6;
  config.max_body_speed_m_s = 100.0;  // let the four-feet time decide
  for (const char* name : {"flat_ground", "wall", "ceiling"}) {
    const GaitSchedule schedule = scheduleFor(name, config);
    const double expected = std::string(name) == "flat_ground" ? 0.2 : 0.6;
    for (const GaitPhase& p : schedule.phases()) {
      if (p.type == PhaseType::kShift) EXPECT_NEAR(p.end_s - p.start_s, expected, 1e-9) << name;
      if (p.type == PhaseType::kSwing) {
        // The curve and its approach; the pad's roll after it takes its tilt at the roll rate.
        const bool ground = expected == 0.2;
        EXPECT_NEAR(p.end_s - p.start_s - p.roll_s,
                    config.swingDuration(ground) + config.touchdownApproach_s(ground), 1e-9)
            << name;
        EXPECT_LE(
            p.roll_s,
            referenceRobot().legGeometry().ankle_tilt_limit_rad / config.pad_roll_rate_rad_s + 1e-9)
            << name;
      }
    }
  }
}

TEST(GaitSchedule, OnTheGroundTheBodyKeepsMovingIntoTheSwingAndStopsBeforeTouchdown) {
  GaitConfig config;
  config.ground_shift_into_swing = 0.6;
  for (const char* name : {"flat_ground", "wall"}) {
    const GaitSchedule schedule = scheduleFor(name, config);
    const bool ground = std::string(name) == "flat_ground";
    int moving_swings = 0;
    for (const GaitPhase& p : schedule.phases()) {
      if (p.type != PhaseType::kSwing) continue;
      const Eigen::Isometry3d& swing_pose = schedule.plan().steps[p.step].T_world_base;
      const double d =
          (schedule.body(p.start_s).T_world_base.translation() - swing_pose.translation()).norm();
      if (d > 1e-4) ++moving_swings;
      if (!ground) EXPECT_LT(d, 1e-9) << name << " step " << p.step;
      // The plan's swing pose is reached at 60 % of the swing and held to touchdown.
      const double t_reached = p.start_s + 0.6 * (p.end_s - p.start_s);
      for (double t : {t_reached + 1e-6, 0.5 * (t_reached + p.end_s), p.end_s - 1e-6}) {
        EXPECT_TRUE(schedule.body(t).T_world_base.isApprox(swing_pose, 1e-9)) << name << " " << t;
        EXPECT_LT(schedule.body(t).v_world_base.norm(), 1e-9);
      }
    }
    if (ground) EXPECT_GT(moving_swings, 0);
  }
  config.ground_shift_into_swing = 1.0;
  EXPECT_THROW(scheduleFor("flat_ground", config), InputError);
}

TEST(GaitSchedule, OneLegSwingsAtATimeAndPhasesAreContiguous) {
  const GaitSchedule schedule = scheduleFor("wall", GaitConfig());
  const auto& phases = schedule.phases();
  EXPECT_DOUBLE_EQ(phases.front().start_s, 1.0);
  for (size_t i = 1; i < phases.size(); ++i)
    EXPECT_DOUBLE_EQ(phases[i].start_s, phases[i - 1].end_s);
  for (double t = schedule.startTime_s(); t < schedule.endTime_s(); t += 0.01) {
    int swinging = 0;
    for (Leg leg : kAllLegs) swinging += schedule.inStance(leg, t) ? 0 : 1;
    EXPECT_LE(swinging, 1) << t;
  }
}

TEST(GaitSchedule, ReferencesAreContinuousAcrossPhases) {
  const GaitSchedule schedule = scheduleFor("flat_ground", GaitConfig());
  const double dt = 1e-4;
  Eigen::Vector3d last_body = schedule.body(schedule.startTime_s()).T_world_base.translation();
  std::array<Eigen::Vector3d, kNumLegs> last_feet;
  for (Leg leg : kAllLegs)
    last_feet[index(leg)] = schedule.foot(leg, schedule.startTime_s()).ankle_world.p;
  for (double t = schedule.startTime_s() + dt; t < schedule.endTime_s(); t += dt) {
    const Eigen::Vector3d body = schedule.body(t).T_world_base.translation();
    EXPECT_LT((body - last_body).norm(), 1e-3) << t;
    last_body = body;
    for (Leg leg : kAllLegs) {
      const Eigen::Vector3d p = schedule.foot(leg, t).ankle_world.p;
      EXPECT_LT((p - last_feet[index(leg)]).norm(), 1e-3) << toString(leg) << " at " << t;
      last_feet[index(leg)] = p;
    }
  }
}

TEST(GaitSchedule, AfterAMarkedStepTheBodyWaitsForTheLandedMagnetBeforeItsShift) {
  const Scene scene = storedScene("wall");
  const GaitConfig config = GaitConfig::forMagnet(referenceRobot().magnet());
  EXPECT_NEAR(config.magnetise_hold_s, 2 * 0.18, 1e-12);
  FootholdPlan plan = crawlOnScene(scene, {}, "near");
  ASSERT_GE(plan.steps.size(), 3u);
  const GaitSchedule plain(plan, referenceRobot(), config, scene.gravity_world, 1.0);
  plan.steps[1].magnetise_before_shift = true;
  const GaitSchedule held(plan, referenceRobot(), config, scene.gravity_world, 1.0);
  const GaitPhase& a = plain.phases()[4];  // the shift before step 2
  const GaitPhase& b = held.phases()[4];
  ASSERT_EQ(a.type, PhaseType::kShift);
  ASSERT_EQ(a.step, 2);
  EXPECT_NEAR(a.hold_s, 0.0, 1e-12);
  EXPECT_NEAR(b.hold_s, config.magnetise_hold_s, 1e-12);
  EXPECT_NEAR(b.start_s, a.start_s, 1e-12);
  EXPECT_NEAR(b.end_s - b.start_s, a.end_s - a.start_s + config.magnetise_hold_s, 1e-12);
  // The body stands where step 1 left it through the hold, then moves as the plain shift does.
  const Eigen::Isometry3d& landed_pose = plan.steps[1].T_world_base;
  for (double s : {0.0, 0.5, 1.0}) {
    const BodyReference r = held.body(b.start_s + s * b.hold_s - 1e-9);
    EXPECT_TRUE(r.T_world_base.isApprox(landed_pose, 1e-9)) << s;
    EXPECT_LT(r.v_world_base.norm(), 1e-9) << s;
  }
  for (double s : {0.25, 0.5, 0.75}) {
    const double ta = a.start_s + s * a.motion_s;
    EXPECT_TRUE(held.body(ta + b.hold_s).T_world_base.isApprox(plain.body(ta).T_world_base, 1e-9));
  }
  // Nothing else waits: the other shifts are as long as without the mark.
  for (size_t p = 0; p < plain.phases().size(); ++p) {
    if (p == 4) continue;
    EXPECT_NEAR(held.phases()[p].end_s - held.phases()[p].start_s,
                plain.phases()[p].end_s - plain.phases()[p].start_s, 1e-9)
        << p;
  }
}

TEST(GaitSchedule, MagnetCommandsLeadLiftOffAndTouchdown) {
  GaitConfig config = GaitConfig::forMagnet(referenceRobot().magnet());
  const GaitSchedule schedule = scheduleFor("ceiling", config);
  for (size_t k = 0; k < schedule.plan().steps.size(); ++k) {
    const int step = static_cast<int>(k);
    EXPECT_NEAR(schedule.liftOff_s(step) - schedule.magnetOffTime_s(step), 0.35, 1e-12);
    EXPECT_NEAR(schedule.touchdown_s(step) - schedule.magnetOnTime_s(step), 0.09, 1e-12);
    EXPECT_NEAR(schedule.touchdown_s(step) - schedule.liftOff_s(step),
                config.swingDuration(false) + config.touchdownApproach_s(false), 1e-12);
  }
}

TEST(GaitSchedule, RetimingALateTouchdownDelaysEverythingAfterWithoutAJump) {
  GaitSchedule schedule = scheduleFor("wall", GaitConfig());
  const double end_before = schedule.endTime_s();
  const int swing = 1;  // the first swing
  ASSERT_EQ(schedule.phases()[swing].type, PhaseType::kSwing);
  // The swing's end (after the pad's roll) and its touchdown (before it).
  const double end = schedule.phases()[swing].end_s;
  const double touchdown = schedule.touchdown_s(0);
  EXPECT_NEAR(end - touchdown, schedule.phases()[swing].roll_s, 1e-12);
  const double td = end;
  const Eigen::Vector3d body_before = schedule.body(td + 0.3).T_world_base.translation();
  schedule.retimePhaseEnd(swing, td + 0.25);
  EXPECT_NEAR(schedule.endTime_s(), end_before + 0.25, 1e-9);
  EXPECT_NEAR(schedule.touchdown_s(0), touchdown + 0.25, 1e-9);
  // The next shift now starts 0.25 s later: at td + 0.3 the body is where it was at td + 0.05.
  EXPECT_TRUE(schedule.body(td + 0.3).T_world_base.translation().isApprox(
      scheduleFor("wall", GaitConfig()).body(td + 0.05).T_world_base.translation(), 1e-9));
  (void)body_before;
  // During the extra time the swing foot searches down the normal.
  const Leg leg = schedule.plan().steps[0].leg;
  const FootReference f = schedule.foot(leg, td + 0.1);
  EXPECT_FALSE(f.stance);
  EXPECT_LT(f.ankle_world.v.dot(f.n_world), 0.0);
}

TEST(GaitSchedule, ASpliceAheadKeepsThePhasesBeforeItAndMatchesTheWholePlansSchedule) {
  const Scene scene = storedScene("wall");
  const FootholdPlan plan = crawlOnScene(scene, {}, "near");
  ASSERT_GE(plan.steps.size(), 6u);
  const GaitConfig config;
  const GaitSchedule whole(plan, referenceRobot(), config, scene.gravity_world, 1.0);
  GaitSchedule spliced(headOf(plan, 4), referenceRobot(), config, scene.gravity_world, 1.0);
  // A late touchdown of the first swing: the splice keeps it.
  spliced.retimePhaseEnd(1, spliced.phases()[1].end_s + 0.2);
  GaitSchedule whole_late = whole;
  whole_late.retimePhaseEnd(1, whole_late.phases()[1].end_s + 0.2);
  const double now = spliced.phases()[5].start_s + 0.01;  // in the swing of step 2
  EXPECT_EQ(spliced.splice(tailOf(plan, 3), 3, referenceRobot(), now), "");
  ASSERT_EQ(spliced.phases().size(), whole_late.phases().size());
  for (size_t i = 0; i < spliced.phases().size(); ++i) {
    EXPECT_NEAR(spliced.phases()[i].start_s, whole_late.phases()[i].start_s, 1e-9) << i;
    EXPECT_NEAR(spliced.phases()[i].end_s, whole_late.phases()[i].end_s, 1e-9) << i;
  }
  for (double t = now; t < whole_late.endTime_s(); t += 0.05) {
    EXPECT_TRUE(spliced.body(t).T_world_base.isApprox(whole_late.body(t).T_world_base, 1e-9)) << t;
    for (Leg leg : kAllLegs) {
      EXPECT_EQ(spliced.inStance(leg, t), whole_late.inStance(leg, t)) << t;
      EXPECT_TRUE(
          spliced.foot(leg, t).ankle_world.p.isApprox(whole_late.foot(leg, t).ankle_world.p, 1e-9))
          << t;
    }
  }
}

TEST(GaitSchedule, ASpliceIsRefusedBehindTheRobotOrFromAnotherStance) {
  const Scene scene = storedScene("wall");
  const FootholdPlan plan = crawlOnScene(scene, {}, "near");
  GaitSchedule schedule(plan, referenceRobot(), GaitConfig(), scene.gravity_world, 1.0);
  const double in_step_3_shift = schedule.phases()[6].start_s + 0.01;
  EXPECT_NE(schedule.splice(tailOf(plan, 3), 3, referenceRobot(), in_step_3_shift), "");
  // Another stance's feet.
  EXPECT_NE(schedule.splice(tailOf(plan, 4), 3, referenceRobot(), 1.0), "");
  FootholdPlan moved = tailOf(plan, 3);
  moved.stances.front().T_world_base.translation().x() += 0.05;
  EXPECT_NE(schedule.splice(moved, 3, referenceRobot(), 1.0), "");
  EXPECT_NE(schedule.splice(tailOf(plan, 3), 99, referenceRobot(), 1.0), "");
  // Nothing changed.
  EXPECT_EQ(schedule.plan().steps.size(), plan.steps.size());
}

TEST(GaitSchedule, StandingAtTheEndTheContinuationStartsNow) {
  const Scene scene = storedScene("wall");
  const FootholdPlan plan = crawlOnScene(scene, {}, "near");
  GaitSchedule schedule(headOf(plan, 4), referenceRobot(), GaitConfig(), scene.gravity_world, 1.0);
  ASSERT_EQ(schedule.phases().size(), 7u);
  const double late = schedule.endTime_s() + 2.0;
  EXPECT_TRUE(schedule.finished(late));
  EXPECT_EQ(schedule.splice(tailOf(plan, 3), 3, referenceRobot(), late), "");
  EXPECT_EQ(schedule.plan().steps.size(), plan.steps.size());
  EXPECT_DOUBLE_EQ(schedule.phases()[6].start_s, late);
  EXPECT_FALSE(schedule.finished(late));
  // The body stands still until then, and moves on from where it stood.
  const Eigen::Isometry3d& stood = plan.stances[3].T_world_base;
  EXPECT_TRUE(schedule.body(late - 1.0).T_world_base.isApprox(stood, 1e-9));
  EXPECT_TRUE(schedule.body(late).T_world_base.isApprox(stood, 1e-9));
  EXPECT_GT(
      (schedule.body(schedule.endTime_s()).T_world_base.translation() - stood.translation()).norm(),
      0.1);
  for (Leg leg : kAllLegs) EXPECT_TRUE(schedule.inStance(leg, late - 1.0));
}

TEST(GaitSchedule, SwingsTooFastForTheMotorsAreStretchedToTheirSpeedLimit) {
  // The wall crawl's 0.26 m steps in 0.12 s would need about 3 × the motors' 100 rpm.
  GaitConfig config;
  config.swing_duration_s = 0.12;
  const GaitSchedule schedule = scheduleFor("wall", config);
  const RobotModel& robot = referenceRobot();
  const double limit = robot.actuator().max_speed_rad_s;
  int stretched = 0;
  for (const GaitPhase& p : schedule.phases()) {
    if (p.type != PhaseType::kSwing) continue;
    const PlanStep& step = schedule.plan().steps[p.step];
    EXPECT_GE(p.end_s - p.start_s, config.swing_duration_s - 1e-12);
    if (p.end_s - p.start_s > config.swing_duration_s + 1e-3) ++stretched;
    // Joint speeds along the swing under the step's body pose, by finite differences.
    const Eigen::Isometry3d T_base_world = step.T_world_base.inverse();
    const double dt = 1e-3;
    double peak = 0.0;
    for (double t = p.start_s + dt; t < p.end_s - dt; t += 0.01) {
      const IkResult a =
          robot.leg(step.leg).inverse(T_base_world * schedule.foot(step.leg, t).ankle_world.p);
      const IkResult b =
          robot.leg(step.leg).inverse(T_base_world * schedule.foot(step.leg, t + dt).ankle_world.p);
      if (a.status != IkStatus::kOk || b.status != IkStatus::kOk) continue;
      peak = std::max(peak, ((b.q - a.q) / dt).cwiseAbs().maxCoeff());
    }
    EXPECT_LT(peak, 1.02 * limit) << "step " << p.step;
    EXPECT_GT(peak, 0.5 * limit) << "step " << p.step << ": stretched no more than needed";
  }
  EXPECT_GT(stretched, 0);
}

TEST(GaitSchedule, RejectsAnInconsistentPlan) {
  FootholdPlan plan = crawlOnScene(storedScene("flat_ground"));
  plan.stances.pop_back();
  EXPECT_ANY_THROW(
      GaitSchedule(plan, referenceRobot(), GaitConfig(), Eigen::Vector3d(0, 0, -9.81), 0.0));
}

}  // namespace
}  // namespace ferroclimb

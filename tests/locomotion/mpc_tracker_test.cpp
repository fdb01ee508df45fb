// MpcTracker, the crawl controller's MPC path, in closed loop through the MPC's own model
// (Mpc::simulate): the gait schedule's crawls on the stored ground, wall and ceiling scenes, with
// the schedule's contact states standing in for the controller's. The reference the tracker builds
// must be one the MPC can follow, solve after solve, through every lift-off and touchdown.

#include "../locomotion/src/mpc_tracker.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "crawl_test_support.h"
#include "ferroclimb/core/errors.h"
#include "ferroclimb/locomotion/gait_schedule.h"

namespace ferroclimb {
namespace {

using ferroclimb::testing::crawlOnScene;
using ferroclimb::testing::referenceRobot;
using ferroclimb::testing::storedScene;

struct LoopResult {
  int solves = 0;
  int failures = 0;
  bool fatal = false;
  double max_base_error_m = 0.0;
  double max_stance_ankle_drift_m = 0.0;
  double max_pull_over_adhesion_N = 0.0;
  double distance_m = 0.0;
};

// Runs the tracker against the MPC's model for `duration_s`: each tick the model state advances by
// the tracker's planned contact forces and set-point joint velocities.
LoopResult runLoop(const std::string& scene_name, double duration_s,
                   MpcLatency latency = MpcLatency::kRealTime, double fixed_latency_s = 0.0) {
  const RobotModel& robot = referenceRobot();
  const Scene scene = storedScene(scene_name);
  const FootholdPlan plan = crawlOnScene(scene);
  const GaitSchedule schedule(plan, robot, GaitConfig::forMagnet(robot.magnet()),
                              scene.gravity_world, 0.0);
  MpcConfig config;
  config.time_limit_s = 10.0;  // unit tests do not depend on the machine's speed
  const double tick = 0.002, period = 0.01, safety = 2.0;
  MpcTracker tracker(robot, config, safety, period, tick, 5, scene.gravity_world, latency,
                     fixed_latency_s);
  Mpc model(robot, config);  // the plant: the MPC's own dynamics

  MpcState x;
  x.p_world_base = plan.stances.front().T_world_base.translation();
  x.q_world_base = Eigen::Quaterniond(plan.stances.front().T_world_base.linear());
  for (Leg leg : kAllLegs) {
    for (int j = 0; j < kJointsPerLeg; ++j) {
      x.q_joints[jointIndex(leg, j)] = plan.stances.front().q[index(leg)][j];
    }
  }
  const Eigen::Vector3d p_start = x.p_world_base;
  const double hold_N = robot.magnet().normal_hold_N / safety;
  RobotMeasurement m;
  BaseEstimate estimate;
  MpcKnot plant_knot;
  plant_knot.gravity_world = scene.gravity_world;
  LoopResult result;
  std::array<bool, kNumLegs> was_stance{};
  was_stance.fill(true);
  std::array<double, kNumLegs> touchdown_s{};
  touchdown_s.fill(-1e9);
  for (double t = 0.0; t < duration_s && !schedule.finished(t); t += tick) {
    MpcTrackerInput in;
    in.t_s = t;
    in.schedule = &schedule;
    in.phase = schedule.phaseAt(t);
    for (Leg leg : kAllLegs) {
      const int i = index(leg);
      in.stance[i] = schedule.inStance(leg, t);
      if (in.stance[i] && !was_stance[i]) touchdown_s[i] = t;
      was_stance[i] = in.stance[i];
    }
    // Magnets: full force two pulses after touchdown, none from the schedule's switch-off.
    const MagnetParams& mp = robot.magnet();
    in.allowed_adhesion_N = [&](Leg leg, double when, double quality) {
      const double since = when - touchdown_s[index(leg)];
      return since >= mp.pulses_for_full_force * mp.switch_on_s ? hold_N * quality : 0.0;
    };
    estimate.T_world_base = Eigen::Translation3d(x.p_world_base) * x.q_world_base;
    estimate.v_world_base = x.v_world_base;
    estimate.w_base = x.w_base;
    m.time_s = t;
    for (Leg leg : kAllLegs) {
      for (int j = 0; j < kJointsPerLeg; ++j) {
        m.joints[jointIndex(leg, j)].position_rad = x.q_joints[jointIndex(leg, j)];
        estimate.q_legs[index(leg)][j] = x.q_joints[jointIndex(leg, j)];
      }
    }
    in.measurement = &m;
    in.estimate = &estimate;
    const MpcTrackerOutput& out = tracker.update(in);
    if (out.solved_this_tick) ++result.solves;
    if (out.result_this_tick) result.failures += out.failed ? 1 : 0;
    if (out.fatal) {
      result.fatal = true;
      break;
    }
    // Before the first result is in (a latency) there are no set-points: the plant stands.
    if (!out.have_solution) continue;
    std::array<double, kNumJoints> dq{};
    for (Leg leg : kAllLegs) {
      const int i = index(leg);
      for (int j = 0; j < kJointsPerLeg; ++j) dq[jointIndex(leg, j)] = out.dq[i][j];
      plant_knot.legs[i].n_world = schedule.foot(leg, t).n_world;
      if (in.stance[i]) {
        const Eigen::Vector3d n = schedule.foot(leg, t).n_world.normalized();
        result.max_pull_over_adhesion_N =
            std::max(result.max_pull_over_adhesion_N,
                     -out.f_world[i].dot(n) - in.allowed_adhesion_N(leg, t, 1.0));
      }
    }
    // The plant's composite body is the one of the robot's current joints.
    plant_knot.q_joints = x.q_joints;
    plant_knot.q_world_base = x.q_world_base;
    x = model.simulate(x, out.f_world, dq, plant_knot, tick);
    const BodyReference body = schedule.body(t + tick);
    result.max_base_error_m = std::max(result.max_base_error_m,
                                       (x.p_world_base - body.T_world_base.translation()).norm());
    const Eigen::Isometry3d T = Eigen::Translation3d(x.p_world_base) * x.q_world_base;
    for (Leg leg : kAllLegs) {
      const int i = index(leg);
      if (!in.stance[i] || !schedule.inStance(leg, t + tick)) continue;
      const Eigen::Vector3d q(x.q_joints[jointIndex(leg, 0)], x.q_joints[jointIndex(leg, 1)],
                              x.q_joints[jointIndex(leg, 2)]);
      const Eigen::Vector3d ankle = T * robot.leg(leg).ankle_base(q);
      const FootReference f = schedule.foot(leg, t + tick);
      result.max_stance_ankle_drift_m =
          std::max(result.max_stance_ankle_drift_m, (ankle - f.ankle_world.p).norm());
    }
  }
  result.distance_m = (x.p_world_base - p_start).norm();
  return result;
}

// The joints measured as the estimate has them, and a tracker input standing on all four feet at
// t_s with the magnets holding 140 N.
RobotMeasurement measuredAs(const BaseEstimate& estimate) {
  RobotMeasurement m;
  for (Leg l : kAllLegs) {
    for (int j = 0; j < kJointsPerLeg; ++j) {
      m.joints[jointIndex(l, j)].position_rad = estimate.q_legs[index(l)][j];
    }
  }
  return m;
}

MpcTrackerInput standingInput(const RobotMeasurement& m, const BaseEstimate& estimate,
                              const GaitSchedule& schedule, double t_s) {
  MpcTrackerInput in;
  in.measurement = &m;
  in.estimate = &estimate;
  in.schedule = &schedule;
  in.allowed_adhesion_N = [](Leg, double, double) { return 140.0; };
  in.stance.fill(true);
  in.t_s = t_s;
  in.phase = schedule.phaseAt(t_s);
  return in;
}

class MpcTrackerCrawl : public ::testing::TestWithParam<std::string> {};

// The tracker follows the gait: no fatal failure, few failed solves, the body near its reference,
// stance ankles where they stand, no pull beyond the magnets' allowance, progress.
void expectFollowsTheGait(const LoopResult& r) {
  EXPECT_FALSE(r.fatal);
  EXPECT_GT(r.solves, 500);
  EXPECT_LE(r.failures, r.solves / 50) << r.failures << " of " << r.solves << " solves failed";
  EXPECT_LT(r.max_base_error_m, 0.03);
  EXPECT_LT(r.max_stance_ankle_drift_m, 0.01);
  EXPECT_LT(r.max_pull_over_adhesion_N, 5.0);
  EXPECT_GT(r.distance_m, 0.1);
}

// 6 s on the ground, 7 s climbing: about five steps (each climbing swing ends with its 0.094 s
// approach, GaitConfig::touchdown_approach_m).
double crawlDuration_s(const std::string& scene) { return scene == "flat_ground" ? 6.0 : 7.0; }

TEST_P(MpcTrackerCrawl, FollowsTheGaitThroughLiftOffsAndTouchdowns) {
  expectFollowsTheGait(runLoop(GetParam(), crawlDuration_s(GetParam())));
}

// The same with every solve's result applied 10 ms after its start, the previous solution running
// meanwhile (the simulation's default latency).
TEST_P(MpcTrackerCrawl, FollowsTheGaitWhenEachResultArrivesTenMillisecondsLate) {
  expectFollowsTheGait(runLoop(GetParam(), crawlDuration_s(GetParam()), MpcLatency::kFixed, 0.010));
}

// A foot that stands 2 cm off its planned foothold when it lifts: the swing set-point starts where
// the foot is (a jump to the planned start kicked the foot into the wall in the simulation), and
// lands on the planned foothold.
TEST(MpcTracker, SwingStartsWhereTheFootLiftedAndEndsOnTheFoothold) {
  const RobotModel& robot = referenceRobot();
  const Scene scene = storedScene("flat_ground");
  const FootholdPlan plan = crawlOnScene(scene);
  const GaitSchedule schedule(plan, robot, GaitConfig::forMagnet(robot.magnet()),
                              scene.gravity_world, 0.0);
  MpcConfig config;
  config.time_limit_s = 10.0;
  const double tick = 0.002;
  MpcTracker tracker(robot, config, 2.0, 0.01, tick, 5, scene.gravity_world);
  const Leg leg = plan.steps.front().leg;
  const int i = index(leg);
  const double lift_s = schedule.liftOff_s(0);

  BaseEstimate estimate;
  estimate.T_world_base = schedule.body(lift_s).T_world_base;
  const Eigen::Vector3d planned = schedule.foot(leg, lift_s).ankle_world.p;
  const Eigen::Vector3d off = planned + Eigen::Vector3d(0.02, 0.0, 0.0);
  const Eigen::Isometry3d T_base_world = estimate.T_world_base.inverse();
  for (Leg l : kAllLegs) {
    estimate.q_legs[index(l)] = plan.stances.front().q[index(l)];
    const Eigen::Vector3d target = l == leg ? off : schedule.foot(l, lift_s).ankle_world.p;
    ASSERT_TRUE(ankleIkFrom(robot.leg(l), T_base_world * target, &estimate.q_legs[index(l)]));
  }
  const RobotMeasurement m = measuredAs(estimate);
  MpcTrackerInput in = standingInput(m, estimate, schedule, lift_s - 0.02);
  tracker.update(in);
  in.stance[i] = false;
  in.t_s = lift_s;
  in.phase = schedule.phaseAt(lift_s + 1e-6);
  const MpcTrackerOutput& out = tracker.update(in);
  ASSERT_TRUE(out.have_solution);
  const Eigen::Vector3d start = estimate.T_world_base * robot.leg(leg).ankle_base(out.q[i]);
  EXPECT_LT((start - off).norm(), 0.003) << "the set-point starts where the foot stands";
  // Near the end of the swing the offset has faded: the foot aims at the planned foothold.
  const GaitPhase& swing = schedule.phases()[in.phase];
  in.t_s = swing.start_s + swing.motion_s - tick;
  const MpcTrackerOutput& late = tracker.update(in);
  const Eigen::Vector3d end = estimate.T_world_base * robot.leg(leg).ankle_base(late.q[i]);
  const Eigen::Vector3d target = schedule.foot(leg, swing.start_s + swing.motion_s).ankle_world.p;
  EXPECT_LT((end - target).norm(), 0.002);
}

// A stance leg measured stretched with its knee just past straight, on the other side from the
// plan's: the set-point bends the knee back to the plan's side (at least 0.1 rad) and keeps the
// ankle where it stands. (Following the measured joints, a stretched stance knee passed over to
// the other branch, where on a corner it met the ceiling: docs/LOCOMOTION.md.)
TEST(MpcTracker, HoldsAStretchedStanceKneeBentOnThePlannedSide) {
  const RobotModel& robot = referenceRobot();
  const Scene scene = storedScene("flat_ground");
  const FootholdPlan plan = crawlOnScene(scene);
  const GaitSchedule schedule(plan, robot, GaitConfig::forMagnet(robot.magnet()),
                              scene.gravity_world, 0.0);
  MpcConfig config;
  config.time_limit_s = 10.0;
  MpcTracker tracker(robot, config, 2.0, 0.01, 0.002, 5, scene.gravity_world);
  const Leg leg = Leg::kLF;
  const int i = index(leg);
  const Eigen::Vector3d& planned = plan.stances.front().q[i];
  ASSERT_GT(planned[2], 0.5) << "the plan stands on the knee-up branch";

  BaseEstimate estimate;
  estimate.T_world_base = plan.stances.front().T_world_base;
  estimate.q_legs = plan.stances.front().q;
  // The ankle as far below the hip as planned, the leg stretched, the knee 0.02 rad past straight.
  const LegKinematics& kin = robot.leg(leg);
  const double drop = kin.hipPitch_base(planned).z() - kin.ankle_base(planned).z();
  const double l = kin.geometry().femur_length_m + kin.geometry().tibia_length_m;
  estimate.q_legs[i] = Eigen::Vector3d(planned[0], std::asin(drop / l) + 0.01, -0.02);
  const RobotMeasurement m = measuredAs(estimate);
  const MpcTrackerOutput& out = tracker.update(standingInput(m, estimate, schedule, 0.0));
  ASSERT_TRUE(out.have_solution);
  EXPECT_GE(out.q[i][2], 0.1 - 1e-9) << "knee " << out.q[i][2];
  const Eigen::Vector3d stands = kin.ankle_base(estimate.q_legs[i]);
  EXPECT_LT((kin.ankle_base(out.q[i]) - stands).norm(), 0.002);
  // The other legs, bent as planned, follow the solution as before.
  for (Leg other : {Leg::kRF, Leg::kLH, Leg::kRH}) {
    EXPECT_LT((out.q[index(other)] - estimate.q_legs[index(other)]).norm(), 0.05);
  }
}

/// The robot standing in its first stance on flat_ground, the tracker updated tick by tick.
class StandingTracker {
 public:
  StandingTracker(MpcLatency latency, double fixed_latency_s)
      : scene_(storedScene("flat_ground")),
        plan_(crawlOnScene(scene_)),
        schedule_(plan_, referenceRobot(), GaitConfig::forMagnet(referenceRobot().magnet()),
                  scene_.gravity_world, 0.0),
        tracker_(referenceRobot(), config(), 2.0, kPeriod_s, kTick_s, 5, scene_.gravity_world,
                 latency, fixed_latency_s) {
    estimate_.T_world_base = plan_.stances.front().T_world_base;
    estimate_.q_legs = plan_.stances.front().q;
    for (Leg l : kAllLegs) {
      for (int j = 0; j < kJointsPerLeg; ++j) {
        m_.joints[jointIndex(l, j)].position_rad = estimate_.q_legs[index(l)][j];
      }
    }
  }
  static constexpr double kTick_s = 0.002, kPeriod_s = 0.01;

  const MpcTrackerOutput& update(int tick) {
    MpcTrackerInput in;
    in.t_s = tick * kTick_s;
    m_.time_s = in.t_s;
    in.measurement = &m_;
    in.estimate = &estimate_;
    in.schedule = &schedule_;
    in.phase = schedule_.phaseAt(in.t_s);
    in.stance.fill(true);
    in.allowed_adhesion_N = [](Leg, double, double) { return 140.0; };
    return tracker_.update(in);
  }

 private:
  static MpcConfig config() {
    MpcConfig c;
    c.time_limit_s = 0.012;  // the guard: applied to the latency, not to the solve's wall clock
    return c;
  }
  Scene scene_;
  FootholdPlan plan_;
  GaitSchedule schedule_;
  MpcTracker tracker_;
  RobotMeasurement m_;
  BaseEstimate estimate_;
};

// A solve started at a tick is applied at the first tick its latency later; the previous solution
// drives the set-points meanwhile, and the next solve starts after the period.
TEST(MpcTracker, AppliesEachSolveItsLatencyAfterItsStart) {
  StandingTracker tracker(MpcLatency::kFixed, 0.007);
  std::vector<int> started, due;
  for (int tick = 0; tick <= 25; ++tick) {
    const MpcTrackerOutput& out = tracker.update(tick);
    if (out.solved_this_tick) {
      started.push_back(tick);
      EXPECT_DOUBLE_EQ(out.latency_ms, 7.0);
      EXPECT_GT(out.compute_ms, 0.0);
    }
    if (out.result_this_tick) {
      due.push_back(tick);
      EXPECT_FALSE(out.failed) << tick;
    }
    EXPECT_EQ(out.have_solution, tick >= 4)
        << "no set-points before the first result, tick " << tick;
  }
  EXPECT_EQ(started, (std::vector<int>{0, 5, 10, 15, 20, 25}));
  EXPECT_EQ(due, (std::vector<int>{4, 9, 14, 19, 24}));  // 8 ms: the first tick >= 7 ms after
}

// A solve whose result would come later than the period starts the next one only when it is in:
// one core, solves do not overlap.
TEST(MpcTracker, StartsTheNextSolveOnlyOnceTheLastOneIsIn) {
  StandingTracker tracker(MpcLatency::kFixed, 0.011);
  std::vector<int> started, due;
  for (int tick = 0; tick <= 24; ++tick) {
    const MpcTrackerOutput& out = tracker.update(tick);
    if (out.solved_this_tick) started.push_back(tick);
    if (out.result_this_tick) due.push_back(tick);
  }
  EXPECT_EQ(started, (std::vector<int>{0, 6, 12, 18, 24}));
  EXPECT_EQ(due, (std::vector<int>{6, 12, 18, 24}));
}

// A result later than the 12 ms time guard is dropped when the guard runs out, counted as a failed
// solve, and the previous solution continues; five in a row put the robot in the safe hold.
TEST(MpcTracker, DropsAResultLaterThanTheTimeGuard) {
  StandingTracker tracker(MpcLatency::kFixed, 0.015);
  int results = 0;
  bool fatal = false;
  for (int tick = 0; tick <= 60 && !fatal; ++tick) {
    const MpcTrackerOutput& out = tracker.update(tick);
    if (out.result_this_tick) {
      ++results;
      EXPECT_TRUE(out.late) << tick;
      EXPECT_TRUE(out.failed) << tick;
      EXPECT_EQ(tick % 6, 0) << "dropped when the 12 ms guard runs out, tick " << tick;
    }
    EXPECT_FALSE(out.have_solution) << "no late result is applied, tick " << tick;
    fatal = out.fatal;
  }
  EXPECT_TRUE(fatal);
  EXPECT_EQ(results, 5);
}

TEST(MpcTracker, MeasuredLatencyIsTheSolvesCpuTime) {
  StandingTracker tracker(MpcLatency::kMeasuredCpu, 0.0);
  const MpcTrackerOutput& out = tracker.update(0);
  ASSERT_TRUE(out.solved_this_tick);
  EXPECT_GT(out.compute_ms, 0.0);
  EXPECT_DOUBLE_EQ(out.latency_ms, out.compute_ms);
}

TEST(MpcTracker, RealTimeAppliesEachSolveAtOnce) {
  StandingTracker tracker(MpcLatency::kRealTime, 0.0);
  const MpcTrackerOutput& out = tracker.update(0);
  EXPECT_TRUE(out.solved_this_tick);
  EXPECT_TRUE(out.result_this_tick);
  EXPECT_TRUE(out.have_solution);
  EXPECT_DOUBLE_EQ(out.latency_ms, 0.0);
}

TEST(MpcTracker, RejectsAFixedLatencyThatIsNotPositive) {
  EXPECT_THROW(StandingTracker(MpcLatency::kFixed, 0.0), InputError);
  EXPECT_THROW(StandingTracker(MpcLatency::kFixed, std::nan("")), InputError);
}

INSTANTIATE_TEST_SUITE_P(Scenes, MpcTrackerCrawl,
                         ::testing::Values("flat_ground", "wall", "ceiling"));

}  // namespace
}  // namespace ferroclimb

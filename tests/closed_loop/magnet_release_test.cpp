// A foot lifts only once its magnet has let go. The EPM finishes the magnetisation pulse under way
// before it starts switching off, so a foot that steps twice in a row (a corner plan often moves a
// foot twice: closer to the edge, then onto the new surface) is released later than the command:
// the controller waits for it. Measured in the MuJoCo simulation, where the magnet's state and
// force are the EpmModel's, not the controller's record.

#include <gtest/gtest.h>

#include <string>

#include "ferroclimb/closed_loop/sim_run.h"
#include "ferroclimb/core/robot_model.h"
#include "ferroclimb/datasets/scene.h"
#include "ferroclimb/locomotion/crawl_generator.h"
#include "variant_plan.h"

namespace ferroclimb {
namespace {

const RobotModel& robot() { return test::referenceRobot(); }

/// The built-in crawl of a stored scene with its step `k` split in two: the same foot first to
/// the middle of that step, then on to its foothold, under the same body pose.
FootholdPlan crawlWithADoubleStep(const Scene& scene, size_t k) {
  const SceneStance& start = scene.stances.front();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = start.R_world_base.normalized().toRotationMatrix();
  T.translation() = start.base_position_world;
  FootholdPlan plan =
      generateCrawl(robot(), T, *start.feet_world, scene.goals.front().base_position_world,
                    scene.gravity_world, CrawlConfig{});
  EXPECT_LT(k, plan.steps.size());
  const PlanStep step = plan.steps[k];
  PlanStep first = step, second = step;
  first.to.p_world = 0.5 * (step.from.p_world + step.to.p_world);
  second.from = first.to;
  PlanStance middle = plan.stances[k + 1];
  middle.feet[index(step.leg)] = first.to;
  plan.steps[k] = first;
  plan.steps.insert(plan.steps.begin() + k + 1, second);
  plan.stances.insert(plan.stances.begin() + k + 1, middle);
  EXPECT_EQ(plan.consistencyError(), "");
  return plan;
}

struct LiftOff {
  double t_s;
  Leg leg;
  double capacity_N;  ///< what the lifting foot's magnet holds as it lifts
};

std::vector<LiftOff> liftOffs(const SimRunResult& r) {
  std::vector<LiftOff> out;
  for (size_t i = 1; i < r.samples.size(); ++i) {
    for (Leg leg : kAllLegs) {
      const FootSample& before = r.samples[i - 1].feet[index(leg)];
      const FootSample& now = r.samples[i].feet[index(leg)];
      if (before.planned_stance && !now.planned_stance) {
        out.push_back({r.samples[i].t_s, leg, now.capacity_N});
      }
    }
  }
  return out;
}

TEST(MagnetRelease, AFootThatStepsTwiceInARowLiftsOnlyOnceItsMagnetIsOff) {
  // On the ground (a 0.2 s four-feet phase: the release is commanded within the landing's first
  // pulse) and on a wall (0.6 s: within its second).
  for (const std::string name : {"flat_ground", "wall"}) {
    SCOPED_TRACE(name);
    const Scene scene =
        loadScene(std::string(FERROCLIMB_SOURCE_DIR) + "/datasets/scenes/" + name + ".yaml");
    const size_t k = 4;
    SimRunOptions options;
    options.plan = crawlWithADoubleStep(scene, k);
    options.duration_s = 9.0;
    options.record_period_s = 0.002;  // every control tick
    options.progress = false;
    const Leg twice = options.plan->steps[k].leg;
    const SimRunResult r = runSimulation(scene, robot(), options);
    EXPECT_FALSE(r.fell) << r.failure;
    EXPECT_TRUE(r.failure.empty()) << r.failure;
    const std::vector<LiftOff> lifts = liftOffs(r);
    int lifts_of_twice = 0;
    for (const LiftOff& l : lifts) {
      EXPECT_EQ(l.capacity_N, 0.0) << toString(l.leg) << " lifted at t = " << l.t_s
                                   << " s with its magnet holding " << l.capacity_N << " N";
      lifts_of_twice += l.leg == twice;
    }
    // The double step's second lift-off was walked.
    EXPECT_GE(lifts_of_twice, 2) << "steps completed " << r.steps_completed;
  }
}

TEST(MagnetRelease, AReleaseSentAsAPulseEndsWaitsForTheNextPulse) {
  // ground_to_wall variant 0 of `bench walk`, on the simulator's true state: RF lands (step 3) and
  // steps again at once (step 4, onto the wall); its release is sent in the very tick its first
  // magnetisation pulse completes, where the driver has already started the second. Taken as
  // released at the end of the first, RF lifted with its magnet at full force, the body pitched
  // and a tibia hit the ground.
  const test::PlannedVariant pv = test::planVariant("ground_to_wall", 0);
  ASSERT_EQ(pv.planned.status, PlanStatus::kFound) << pv.planned.message;
  SimRunOptions options;
  options.plan = pv.planned.plan;
  options.state = SimStateSource::kTruth;
  options.duration_s = 40.0;
  options.record_period_s = 0.002;  // every control tick
  options.progress = false;
  const SimRunResult r = runSimulation(pv.variant.scene, robot(), options);
  EXPECT_FALSE(r.fell) << r.failure;
  EXPECT_TRUE(r.goal_reached) << r.failure << ", steps " << r.steps_completed;
  const std::vector<LiftOff> lifts = liftOffs(r);
  for (const LiftOff& l : lifts) {
    EXPECT_EQ(l.capacity_N, 0.0) << toString(l.leg) << " lifted at t = " << l.t_s
                                 << " s with its magnet holding " << l.capacity_N << " N";
  }
  EXPECT_GE(lifts.size(), pv.planned.plan.steps.size());
}

}  // namespace
}  // namespace ferroclimb

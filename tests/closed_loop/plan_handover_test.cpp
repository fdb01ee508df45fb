// The controller takes a new plan at a step boundary without stopping (CrawlController::
// replacePlan), as the autonomy loop's receding-horizon planner hands it one: walked in MuJoCo on
// the robot's estimate, a plan cut in two and handed over while the robot walks its first part
// reaches the end as the whole plan does, in the same time; handed over while the robot stands at
// the end of the first part, it walks on from there.

#include <gtest/gtest.h>

#include <string>

#include "common/plan_pieces.h"
#include "ferroclimb/core/robot_model.h"
#include "ferroclimb/datasets/scene.h"
#include "ferroclimb/locomotion/crawl_controller.h"
#include "ferroclimb/locomotion/crawl_generator.h"
#include "ferroclimb/sim/sim_world.h"

namespace ferroclimb {
namespace {

using test::headOf;
using test::tailOf;

const RobotModel& robot() {
  static const RobotModel r =
      RobotModel::load(std::string(FERROCLIMB_SOURCE_DIR) + "/config/magnecko.yaml");
  return r;
}

Scene wallScene() {
  return loadScene(std::string(FERROCLIMB_SOURCE_DIR) + "/datasets/scenes/wall.yaml");
}

FootholdPlan wallCrawl(const Scene& scene) {
  const SceneStance& start = scene.stances.front();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = start.R_world_base.toRotationMatrix();
  T.translation() = start.base_position_world;
  return generateCrawl(robot(), T, *start.feet_world, scene.findGoal("near")->base_position_world,
                       scene.gravity_world, CrawlConfig());
}

enum class HandOver { kNone, kAhead, kStanding };

struct Walk {
  bool fell = false;
  bool finished = false;
  HoldReason hold = HoldReason::kNone;
  int steps = 0;
  double end_s = 0.0;
  double handed_over_s = -1.0;
  std::string refused_behind;  ///< what a hand-over at a stance behind the robot answered
};

/// Walks `first` on the wall; `rest` is handed over at stance `at` (ahead: once the robot walks
/// the swing two phases before that stance; standing: 1 s after the robot has finished `first`).
Walk walk(const FootholdPlan& first, const FootholdPlan& rest, int at, HandOver mode) {
  const Scene scene = wallScene();
  SimWorld world(scene, robot());
  world.reset(scene.stances.front());
  CrawlControllerConfig cc;
  cc.gait = GaitConfig::forMagnet(robot().magnet());
  cc.mpc_latency = MpcLatency::kFixed;
  cc.mpc_fixed_latency_s = 0.010;
  CrawlController controller(robot(), first, cc, scene.gravity_world);
  HardwareInterface& hardware = world.hardware();
  RobotMeasurement m;
  RobotCommand command;
  hardware.read(&m);
  controller.start(m);
  Walk w;
  double finished_since = -1.0;
  while (world.time_s() < 40.0) {
    const HardwareStatus status = hardware.read(&m);
    const ControllerTelemetry& tel = controller.update(m, status, &command);
    hardware.write(command);
    world.step(cc.tick_period_s);
    w.steps = tel.steps_completed;
    if (world.fell()) {
      w.fell = true;
      break;
    }
    if (tel.mode == ControllerMode::kHolding) {
      w.hold = tel.hold_reason;
      break;
    }
    const bool pending = mode != HandOver::kNone && w.handed_over_s < 0.0;
    if (pending && mode == HandOver::kAhead && tel.phase == 2 * at - 3) {
      if (w.refused_behind.empty()) w.refused_behind = controller.replacePlan(tailOf(rest, 0), 0);
      const std::string why = controller.replacePlan(rest, at);
      EXPECT_EQ(why, "");
      w.handed_over_s = world.time_s();
      continue;
    }
    if (tel.mode == ControllerMode::kFinished) {
      if (!pending) {
        w.finished = true;
        break;
      }
      if (finished_since < 0.0) finished_since = world.time_s();
      if (world.time_s() - finished_since >= 1.0) {
        EXPECT_EQ(controller.replacePlan(rest, at), "");
        w.handed_over_s = world.time_s();
      }
    }
  }
  w.end_s = world.time_s();
  return w;
}

class PlanHandOver : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    scene_plan_ = new FootholdPlan(wallCrawl(wallScene()));
    whole_ = new Walk(walk(*scene_plan_, *scene_plan_, 0, HandOver::kNone));
  }
  static void TearDownTestSuite() {
    delete whole_;
    delete scene_plan_;
  }
  static FootholdPlan* scene_plan_;
  static Walk* whole_;
};
FootholdPlan* PlanHandOver::scene_plan_ = nullptr;
Walk* PlanHandOver::whole_ = nullptr;

TEST_F(PlanHandOver, TheWholePlanWalksToItsEnd) {
  ASSERT_GE(scene_plan_->steps.size(), 8u);
  EXPECT_TRUE(whole_->finished);
  EXPECT_FALSE(whole_->fell);
  EXPECT_EQ(whole_->steps, static_cast<int>(scene_plan_->steps.size()));
}

TEST_F(PlanHandOver, HandedOverAheadTheRobotWalksOnWithoutStopping) {
  const FootholdPlan& plan = *scene_plan_;
  const int at = 4;
  const Walk w = walk(headOf(plan, at + 1), tailOf(plan, at), at, HandOver::kAhead);
  EXPECT_GT(w.handed_over_s, 0.0);
  EXPECT_TRUE(w.finished) << toString(w.hold);
  EXPECT_FALSE(w.fell);
  EXPECT_EQ(w.steps, static_cast<int>(plan.steps.size()));
  // Not a stop: the same walk in about the same time (touchdowns vary by a few ticks).
  EXPECT_NEAR(w.end_s, whole_->end_s, 0.3);
  // A stance the robot has left cannot be handed over.
  EXPECT_NE(w.refused_behind, "");
}

TEST_F(PlanHandOver, HandedOverWhileStandingAtTheEndTheRobotWalksOnFromThere) {
  const FootholdPlan& plan = *scene_plan_;
  const int at = 4;
  const Walk w = walk(headOf(plan, at + 1), tailOf(plan, at), at, HandOver::kStanding);
  EXPECT_GT(w.handed_over_s, 0.0);
  EXPECT_TRUE(w.finished) << toString(w.hold);
  EXPECT_FALSE(w.fell);
  EXPECT_EQ(w.steps, static_cast<int>(plan.steps.size()));
  // It stood for its second and then walked the rest in the whole walk's time for it.
  EXPECT_GT(w.end_s, whole_->end_s + 0.5);
}

}  // namespace
}  // namespace ferroclimb

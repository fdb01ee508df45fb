#include "ferroclimb/locomotion/crawl_generator.h"

#include <gtest/gtest.h>

#include "crawl_test_support.h"
#include "ferroclimb/core/errors.h"

namespace ferroclimb {
namespace {

using testing::crawlOnScene;
using testing::referenceRobot;
using testing::storedScene;

void expectStraightCrawlToGoal(const std::string& scene_name, const CrawlConfig& config) {
  const Scene scene = storedScene(scene_name);
  const FootholdPlan plan = crawlOnScene(scene, config, "near");
  const double stride = scene_name == "flat_ground" ? config.ground_stride_m : config.stride_m;
  ASSERT_EQ(plan.consistencyError(), "") << scene_name;
  ASSERT_GT(plan.steps.size(), 8u);
  // The body ends at the goal, on the start plane.
  const SceneGoal& goal = *scene.findGoal("near");
  EXPECT_LT((plan.T_world_base_final.translation() - goal.base_position_world).norm(), 0.02)
      << scene_name;
  // Each foot moves at most one stride; in the steady state exactly one.
  int full_strides = 0;
  for (const PlanStep& step : plan.steps) {
    const double d = (step.to.p_world - step.from.p_world).norm();
    EXPECT_LE(d, stride + 1e-9);
    if (std::abs(d - stride) < 1e-6) ++full_strides;
    EXPECT_NEAR(step.to.n_world.dot(step.from.n_world), 1.0, 1e-12);
  }
  EXPECT_GT(full_strides, 0);
  // Every foot stays within half a stride (plus the ground sway) of its nominal place.
  const SceneStance& start = scene.stances.front();
  for (size_t k = 0; k < plan.stances.size(); ++k) {
    const PlanStance& s = plan.stances[k];
    for (Leg leg : kAllLegs) {
      const Eigen::Vector3d rel = s.feet[index(leg)].p_world - s.T_world_base.translation();
      const Eigen::Vector3d rel0 = (*start.feet_world)[index(leg)] - start.base_position_world;
      EXPECT_LE((rel - rel0).norm(), stride / 2 + 0.1) << scene_name << " stance " << k;
    }
  }
}

TEST(CrawlGenerator, WalksStraightToTheGoalOnGroundWallAndCeiling) {
  const CrawlConfig config;
  for (const char* name : {"flat_ground", "wall", "ceiling"})
    expectStraightCrawlToGoal(name, config);
}

TEST(CrawlGenerator, StepsInTheCrawlOrderRelativeToTheHeading) {
  const FootholdPlan plan = crawlOnScene(storedScene("flat_ground"));
  ASSERT_GE(plan.steps.size(), 8u);
  const Leg expected[] = {Leg::kLH, Leg::kLF, Leg::kRH, Leg::kRF};
  for (int k = 0; k < 8; ++k) EXPECT_EQ(plan.steps[k].leg, expected[k % 4]) << k;
}

TEST(CrawlGenerator, KeepsTheCentreOfMassInsideTheSupportTriangleOnTheGround) {
  CrawlConfig config;
  config.ground_support_margin_m = 0.03;
  const FootholdPlan plan = crawlOnScene(storedScene("flat_ground"), config);
  const Eigen::Vector3d com_base = referenceRobot().rigidBodyAtNominalStance().com_base;
  for (size_t k = 0; k < plan.steps.size(); ++k) {
    const PlanStep& step = plan.steps[k];
    EXPECT_GE(step.stability_margin, 0.03 - 1e-6) << k;
    // Check it independently: the CoM lies on the inner side of each edge of the triangle.
    std::vector<Eigen::Vector2d> tri;
    for (Leg leg : kAllLegs) {
      if (leg != step.leg) tri.push_back(plan.stances[k].feet[index(leg)].p_world.head<2>());
    }
    const Eigen::Vector2d c = (step.T_world_base * com_base).head<2>();
    const Eigen::Vector2d centroid = (tri[0] + tri[1] + tri[2]) / 3.0;
    for (int i = 0; i < 3; ++i) {
      const Eigen::Vector2d e = tri[(i + 1) % 3] - tri[i];
      Eigen::Vector2d inward(-e.y(), e.x());
      inward.normalize();
      if (inward.dot(centroid - tri[i]) < 0) inward = -inward;
      EXPECT_GE(inward.dot(c - tri[i]), 0.03 - 1e-6) << "step " << k << " edge " << i;
    }
  }
}

TEST(CrawlGenerator, MovesTheBodyStraightOnWallsWhereMagnetsHold) {
  const Scene scene = storedScene("wall");
  const FootholdPlan plan = crawlOnScene(scene);
  const Eigen::Vector3d p0 = scene.stances.front().base_position_world;
  for (const PlanStep& step : plan.steps) {
    const Eigen::Vector3d d = step.T_world_base.translation() - p0;
    EXPECT_NEAR(d.x(), 0.0, 1e-9);
    EXPECT_NEAR(d.y(), 0.0, 1e-9);
  }
}

TEST(CrawlGenerator, ReportsAStrideTheLegsCannotReach) {
  CrawlConfig config;
  config.stride_m = 0.9;
  config.ground_stride_m = 0.9;
  EXPECT_THROW(crawlOnScene(storedScene("flat_ground"), config), RunError);
}

TEST(CrawlGenerator, RejectsFeetOffTheBodyPlaneAndNaN) {
  const Scene scene = storedScene("flat_ground");
  const SceneStance& start = scene.stances.front();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = start.base_position_world;
  auto feet = *start.feet_world;
  feet[2].z() += 0.1;
  EXPECT_THROW(generateCrawl(referenceRobot(), T, feet, Eigen::Vector3d(2, 0, 0.12),
                             scene.gravity_world, {}),
               InputError);
  EXPECT_THROW(generateCrawl(referenceRobot(), T, *start.feet_world, Eigen::Vector3d(NAN, 0, 0),
                             scene.gravity_world, {}),
               InputError);
}

TEST(CrawlGenerator, AGoalUnderTheBodyNeedsNoSteps) {
  const Scene scene = storedScene("flat_ground");
  const SceneStance& start = scene.stances.front();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = start.base_position_world;
  const FootholdPlan plan = generateCrawl(referenceRobot(), T, *start.feet_world,
                                          start.base_position_world, scene.gravity_world, {});
  EXPECT_TRUE(plan.steps.empty());
  EXPECT_EQ(plan.stances.size(), 1u);
}

}  // namespace
}  // namespace ferroclimb

#pragma once
// Shared set-up of the locomotion tests: the reference robot and crawls from the stored scenes'
// start stances toward their first goal.

#include <string>

#include "ferroclimb/core/robot_model.h"
#include "ferroclimb/datasets/scene.h"
#include "ferroclimb/locomotion/crawl_generator.h"

namespace ferroclimb::testing {

inline const RobotModel& referenceRobot() {
  static const RobotModel robot =
      RobotModel::load(std::string(FERROCLIMB_SOURCE_DIR) + "/config/magnecko.yaml");
  return robot;
}

inline Scene storedScene(const std::string& name) {
  return loadScene(std::string(FERROCLIMB_SOURCE_DIR) + "/datasets/scenes/" + name + ".yaml");
}

inline FootholdPlan crawlOnScene(const Scene& scene, const CrawlConfig& config = {},
                                 const std::string& goal = "") {
  const SceneStance& start = scene.stances.front();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = start.R_world_base.toRotationMatrix();
  T.translation() = start.base_position_world;
  const SceneGoal& g = goal.empty() ? scene.goals.front() : *scene.findGoal(goal);
  return generateCrawl(referenceRobot(), T, *start.feet_world, g.base_position_world,
                       scene.gravity_world, config);
}

}  // namespace ferroclimb::testing

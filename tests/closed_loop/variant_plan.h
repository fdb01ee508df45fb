#pragma once
// Closed-loop tests that walk a `bench walk` variant: the reference robot, and a variant of a
// scene family planned as `bench walk` plans it (seed 1 of the variants, the planner's default
// configuration on the scene's true surfaces).

#include <string>

#include "ferroclimb/core/robot_model.h"
#include "ferroclimb/datasets/scene_mesh.h"
#include "ferroclimb/datasets/scene_variants.h"
#include "ferroclimb/foothold_planner/foothold_planner.h"

namespace ferroclimb::test {

inline const RobotModel& referenceRobot() {
  static const RobotModel model =
      RobotModel::load(std::string(FERROCLIMB_SOURCE_DIR) + "/config/magnecko.yaml");
  return model;
}

struct PlannedVariant {
  SceneVariant variant;
  PlanResult planned;
};

inline PlannedVariant planVariant(const std::string& family, int index) {
  const RobotModel& robot = referenceRobot();
  PlannedVariant out;
  out.variant = makeSceneVariant(family, 1, index, SceneVariantConfig::forRobot(robot));
  const SceneMesh mesh(out.variant.scene);
  const SurfaceMap map = SurfaceMap::fromScene(mesh, robot.adhesion());
  out.planned = FootholdPlanner(robot, map)
                    .plan(makePlanRequest(out.variant.scene, map, robot, "start", "goal"));
  return out;
}

}  // namespace ferroclimb::test

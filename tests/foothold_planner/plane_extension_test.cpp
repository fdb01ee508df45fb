// On a map whose unseen space counts as free (the autonomy loop's), seen planes continue into
// unseen space for the collision tests (FootholdPlannerConfig::collision_plane_extension_m):
// a knee under the unseen part of a low ceiling collides; under the same ceiling where the map
// has seen free space, or without the extension, it does not. FootholdPlanner::stanceProblem
// says why a given stance cannot be stood in.

#include <gtest/gtest.h>

#include "ferroclimb/foothold_planner/foothold_planner.h"

namespace ferroclimb {
namespace {

const RobotModel& robot() {
  static const RobotModel model = RobotModel::load(FERROCLIMB_SOURCE_DIR "/config/magnecko.yaml");
  return model;
}

/// The robot in its nominal stance on a floor at z = 0 (known from its feet), and a ceiling strip
/// seen at `ceiling_z` only from x = 0.6 m on (beyond the front knees, which stand about 0.28 m
/// ahead of the body and 0.26 m high).
SurfaceMap lowCeilingMap(double ceiling_z) {
  SurfaceMapConfig config;
  config.unknown_space = UnknownSpace::kFree;
  SurfaceMap map(config);
  EXPECT_GT(map.integrateSupport(
                {{0.31, 0.31, 0.0}, {0.31, -0.31, 0.0}, {-0.31, 0.31, 0.0}, {-0.31, -0.31, 0.0}},
                Eigen::Vector3d::UnitZ(), 1.0, 0.05, 0.0),
            0);
  EXPECT_GT(map.integrateSupport({{0.6, 0.4, ceiling_z},
                                  {0.6, -0.4, ceiling_z},
                                  {1.0, 0.4, ceiling_z},
                                  {1.0, -0.4, ceiling_z}},
                                 -Eigen::Vector3d::UnitZ(), 1.0, 0.0, 0.0),
            0);
  return map;
}

PlanStance nominalStance(const SurfaceMap& map) {
  PlanStance s;
  s.T_world_base.translation() = Eigen::Vector3d(0.0, 0.0, robot().nominalHeight_m());
  const auto nominal = robot().nominalFeet_base();
  for (Leg leg : kAllLegs) {
    Foothold& f = s.feet[index(leg)];
    f.p_world = s.T_world_base * nominal[index(leg)];
    f.p_world.z() = 0.0;
    f.n_world = Eigen::Vector3d::UnitZ();
    f.quality = 1.0;
    f.surface_id = map.surfaceAt(f.p_world) ? map.surfaceAt(f.p_world)->plane_id : -1;
  }
  return s;
}

TEST(PlaneExtension, AKneeUnderTheUnseenPartOfASeenCeilingCollides) {
  const SurfaceMap map = lowCeilingMap(0.27);
  const PlanStance stance = nominalStance(map);
  const Eigen::Vector3d g(0, 0, -9.81);
  FootholdPlannerConfig config;
  EXPECT_EQ(FootholdPlanner(robot(), map, config).stanceProblem(stance, g), "");
  config.collision_plane_extension_m = 0.4;
  const std::string extended = FootholdPlanner(robot(), map, config).stanceProblem(stance, g);
  EXPECT_NE(extended, "");
  EXPECT_NE(extended.find("collision"), std::string::npos) << extended;
}

TEST(PlaneExtension, ACeilingHighAboveTheLegsOrSpaceSeenFreeIsNoObstacle) {
  const Eigen::Vector3d g(0, 0, -9.81);
  FootholdPlannerConfig config;
  config.collision_plane_extension_m = 0.4;
  {
    const SurfaceMap map = lowCeilingMap(0.6);
    EXPECT_EQ(FootholdPlanner(robot(), map, config).stanceProblem(nominalStance(map), g), "");
  }
  {
    // The space where the ceiling would continue has been seen free.
    SurfaceMap map = lowCeilingMap(0.27);
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() = Eigen::Vector3d(0.1, 0.0, 0.27);
    map.markFree(T, Eigen::Vector3d(0.9, 1.0, 0.1));
    EXPECT_EQ(FootholdPlanner(robot(), map, config).stanceProblem(nominalStance(map), g), "");
  }
}

TEST(PlaneExtension, StanceProblemNamesAFootOutOfReach) {
  const SurfaceMap map = lowCeilingMap(0.6);
  PlanStance stance = nominalStance(map);
  stance.feet[index(Leg::kLF)].p_world += Eigen::Vector3d(0.4, 0.4, 0.0);
  EXPECT_NE(FootholdPlanner(robot(), map, {}).stanceProblem(stance, Eigen::Vector3d(0, 0, -9.81)),
            "");
}

}  // namespace
}  // namespace ferroclimb

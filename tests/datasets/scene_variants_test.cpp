// Scene variants: every variant of every family is a valid scene whose start stands on bare steel
// in the nominal stance and whose goal is a body pose over the structure; the same seed gives the
// same variant; non-steel strips are labelled by their width.

#include "ferroclimb/datasets/scene_variants.h"

#include <gtest/gtest.h>

#include <set>

#include "ferroclimb/core/errors.h"
#include "ferroclimb/datasets/scene_mesh.h"

namespace ferroclimb {
namespace {

constexpr int kVariantsPerFamily = 12;

TEST(SceneVariants, EveryFamilyIsAStoredScene) {
  for (const std::string& family : sceneVariantFamilies()) {
    const Scene stored = loadScene(FERROCLIMB_SOURCE_DIR "/datasets/scenes/" + family + ".yaml");
    EXPECT_EQ(stored.name, family);
  }
  EXPECT_EQ(sceneVariantFamilies().size(), 13u);
}

TEST(SceneVariants, StartsStandOnBareSteelInTheNominalStance) {
  const SceneVariantConfig config;
  for (const std::string& family : sceneVariantFamilies()) {
    for (int i = 0; i < kVariantsPerFamily; ++i) {
      const SceneVariant v = makeSceneVariant(family, 7, i, config);
      SCOPED_TRACE(family + " variant " + std::to_string(i) + "\n" + v.yaml);
      const SceneStance* start = v.scene.findStance("start");
      ASSERT_NE(start, nullptr);
      ASSERT_TRUE(start->feet_world.has_value());
      const SceneMesh mesh(v.scene);
      const Eigen::Matrix3d R = start->R_world_base.toRotationMatrix();
      const Eigen::Vector3d n_base = R.col(2);
      EXPECT_FALSE(mesh.inside(start->base_position_world));
      for (Leg leg : kAllLegs) {
        const Eigen::Vector3d& f = (*start->feet_world)[index(leg)];
        const SurfacePoint s = mesh.closestPoint(f);
        EXPECT_LT((s.point_world - f).norm(), 1e-6) << toString(leg);
        EXPECT_EQ(s.material, Material::kSteel) << toString(leg);
        EXPECT_FALSE(s.condition.has_value()) << toString(leg);
        // The foot's surface faces the body (within the tank side's curvature: 0.31 m around a
        // 3 m radius turns the normal by 6°).
        EXPECT_GT(s.normal_world.dot(n_base), std::cos(6.5 * M_PI / 180.0)) << toString(leg);
        // Where the nominal stance puts the foot, in the base frame (the tank's radial projection
        // moves a foot by a few millimetres).
        const Eigen::Vector3d f_base = R.transpose() * (f - start->base_position_world);
        const double sx = (leg == Leg::kLF || leg == Leg::kRF) ? 1.0 : -1.0;
        const double sy = (leg == Leg::kLF || leg == Leg::kLH) ? 1.0 : -1.0;
        const Eigen::Vector3d nominal(sx * config.stance_length_m / 2,
                                      sy * config.stance_width_m / 2, -config.base_height_m);
        EXPECT_LT((f_base - nominal).norm(), 0.02) << toString(leg) << ": " << f_base.transpose();
      }
    }
  }
}

TEST(SceneVariants, GoalsAreBodyPosesOverTheStructure) {
  const SceneVariantConfig config;
  for (const std::string& family : sceneVariantFamilies()) {
    for (int i = 0; i < kVariantsPerFamily; ++i) {
      const SceneVariant v = makeSceneVariant(family, 11, i, config);
      SCOPED_TRACE(family + " variant " + std::to_string(i));
      const SceneGoal* goal = v.scene.findGoal("goal");
      ASSERT_NE(goal, nullptr);
      const SceneMesh mesh(v.scene);
      const Eigen::Vector3d under =
          goal->base_position_world - config.base_height_m * goal->base_normal_world;
      const SurfacePoint s = mesh.closestPoint(under);
      EXPECT_LT((s.point_world - under).norm(), 1e-6);
      EXPECT_GT(s.normal_world.dot(goal->base_normal_world), std::cos(1e-3));
      EXPECT_NE(s.material, Material::kConcrete);
      EXPECT_GT((goal->base_position_world - v.scene.stances.front().base_position_world).norm(),
                0.3);
    }
  }
}

TEST(SceneVariants, TheSameSeedGivesTheSameVariant) {
  for (const std::string& family : sceneVariantFamilies()) {
    const SceneVariant a = makeSceneVariant(family, 3, 5);
    const SceneVariant b = makeSceneVariant(family, 3, 5);
    EXPECT_EQ(a.yaml, b.yaml) << family;
    EXPECT_EQ(a.feasible, b.feasible) << family;
    EXPECT_NE(a.yaml, makeSceneVariant(family, 4, 5).yaml) << family << ": another seed";
    EXPECT_NE(a.yaml, makeSceneVariant(family, 3, 6).yaml) << family << ": another index";
  }
}

TEST(SceneVariants, VariantsDifferInDimensionsStartAndGoal) {
  for (const std::string& family : sceneVariantFamilies()) {
    std::set<double> start_z, goal_x, solid_extent;
    for (int i = 0; i < kVariantsPerFamily; ++i) {
      const SceneVariant v = makeSceneVariant(family, 1, i);
      start_z.insert(v.scene.stances.front().base_position_world.norm());
      goal_x.insert(v.scene.goals.front().base_position_world.norm());
      solid_extent.insert(v.scene.solids.front().size_m.norm() + v.scene.solids.front().radius_m);
    }
    EXPECT_GT(start_z.size(), kVariantsPerFamily / 2u) << family;
    EXPECT_GT(goal_x.size(), kVariantsPerFamily / 2u) << family;
    EXPECT_GT(solid_extent.size(), kVariantsPerFamily / 2u) << family;
  }
}

TEST(SceneVariants, NonSteelStripsAreFeasibleOnlyWhenNarrowerThanAStep) {
  const SceneVariantConfig config;
  int feasible = 0, infeasible = 0;
  for (int i = 0; i < 20; ++i) {
    const SceneVariant v = makeSceneVariant("non_steel_gap", 2, i, config);
    const Solid* strip = nullptr;
    for (const Solid& s : v.scene.solids)
      if (s.name == "strip") strip = &s;
    ASSERT_NE(strip, nullptr);
    EXPECT_NE(strip->material, Material::kSteel);
    const double width = strip->size_m.z();
    if (v.feasible) {
      ++feasible;
      EXPECT_LE(width, config.max_feasible_gap_m + 1e-9);
    } else {
      ++infeasible;
      EXPECT_GT(width, config.max_step_m);
    }
    // The strip lies between the start and the goal.
    const double zs = strip->T_world_solid.translation().z();
    EXPECT_LT(v.scene.stances.front().base_position_world.z(), zs);
    EXPECT_GT(v.scene.goals.front().base_position_world.z(), zs);
  }
  EXPECT_EQ(feasible, 10);
  EXPECT_EQ(infeasible, 10);
}

TEST(SceneVariants, OnlyCornerFamiliesCountConcaveTransitions) {
  const std::set<std::string> corners = {"ground_to_wall", "wall_to_ceiling", "ceiling_to_wall",
                                         "wall_to_ground"};
  for (const std::string& family : sceneVariantFamilies()) {
    const SceneVariant v = makeSceneVariant(family, 1, 0);
    const int expected = family == "floor_wall_ceiling" ? 2 : corners.count(family) ? 1 : 0;
    EXPECT_EQ(v.concave_transitions, expected) << family;
    if (family != "non_steel_gap") {
      EXPECT_TRUE(v.feasible) << family;
    }
  }
}

TEST(SceneVariants, TheLongestStepComesFromTheLegAndItsTiltLimit) {
  const RobotModel robot = RobotModel::load(FERROCLIMB_SOURCE_DIR "/config/magnecko.yaml");
  const SceneVariantConfig c = SceneVariantConfig::forRobot(robot);
  // 2 × (0.07 + 0.20 + 0.20 · sin 45°).
  EXPECT_NEAR(c.max_step_m, 2 * (0.07 + 0.2 + 0.2 * std::sqrt(0.5)), 1e-9);
  EXPECT_NEAR(c.stance_length_m, 0.62, 1e-9);
  EXPECT_NEAR(c.stance_width_m, 0.62, 1e-9);
  EXPECT_NEAR(c.base_height_m, 0.12, 1e-9);
}

TEST(SceneVariants, AnUnknownFamilyIsBadInputNamingTheKnownOnes) {
  try {
    makeSceneVariant("moon_base", 1, 0);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("moon_base"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("wall_to_ceiling"), std::string::npos);
  }
  EXPECT_THROW(makeSceneVariant("wall", 1, -1), InputError);
}

}  // namespace
}  // namespace ferroclimb

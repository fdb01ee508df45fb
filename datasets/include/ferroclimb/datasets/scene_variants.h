#pragma once
// Scene variants: seeded, randomised versions of a stored scene's family (its dimensions, start
// stance and goal), each labelled feasible or infeasible by construction, for benchmarking
// planners on more than the one stored layout. A variant is written in the scene format and read
// back with parseScene(), so it passes every check of the scene loader; its start stance is the
// nominal stance placed on a steel face (as the stored scenes define theirs).
//
// Families are the stored scenes by name: flat_ground, wall, ceiling, ground_to_wall,
// wall_to_ceiling, ceiling_to_wall, wall_to_ground, non_steel_gap, i_beam, ship_hull_ribs,
// rusty_patches, tank, floor_wall_ceiling. What each one varies is listed in scene_variants.cpp.

#include <cstdint>
#include <string>
#include <vector>

#include "ferroclimb/core/robot_model.h"
#include "ferroclimb/datasets/scene.h"

namespace ferroclimb {

/// What a variant generator needs to know about the robot.
struct SceneVariantConfig {
  double base_height_m = 0.12;    ///< base (hip plane) above the surface at the nominal stance
  double stance_length_m = 0.62;  ///< front–hind foot distance of the nominal stance
  double stance_width_m = 0.62;   ///< left–right foot distance of the nominal stance
  /// Farthest one foot can move in one swing with the body still: twice the ankle's reach in the
  /// surface plane from the hip yaw axis with the ankle tilt at its limit (coxa + femur + tibia ·
  /// sin(tilt limit)). A non-adhesive strip wider than this cannot be crossed: no variant with one
  /// is feasible, whatever the planner.
  double max_step_m = 0.823;
  /// Non-adhesive strips of feasible variants are at most this wide (a short crawl step).
  double max_feasible_gap_m = 0.16;

  /// The values for a robot model.
  static SceneVariantConfig forRobot(const RobotModel& robot);
};

/// One generated variant.
struct SceneVariant {
  Scene scene;         ///< loaded from `yaml`; stance "start", goal "goal"
  std::string yaml;    ///< the scene file text (to save and replay with `ferroclimb plan`)
  std::string family;  ///< the stored scene it varies
  int index = 0;
  std::uint64_t seed = 0;
  /// Whether a plan exists by construction; `reason` says why (or why not).
  bool feasible = true;
  std::string reason;
  /// Concave 90° transitions between the start and the goal.
  int concave_transitions = 0;
};

/// The families variants can be generated for, in a fixed order.
const std::vector<std::string>& sceneVariantFamilies();
bool isSceneVariantFamily(const std::string& family);

/// Variant `index` of `family` for `seed`: the same arguments give the same variant. Throws
/// InputError for an unknown family (naming the known ones).
SceneVariant makeSceneVariant(const std::string& family, std::uint64_t seed, int index,
                              const SceneVariantConfig& config = {});

}  // namespace ferroclimb

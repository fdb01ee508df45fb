#pragma once
// A scene: the steel structure the robot climbs (boxes and cylinders with materials and condition
// patches), with named start stances and goals. Loaded strictly from the scene format of
// docs/FORMATS.md.

#include <Eigen/Geometry>
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "ferroclimb/core/legs.h"
#include "ferroclimb/core/surface.h"

namespace ferroclimb {

/// A region of reduced adhesion on a solid's surface: every surface point within radius_m of
/// center_world.
struct ConditionPatch {
  Eigen::Vector3d center_world = Eigen::Vector3d::Zero();
  double radius_m = 0.0;
  Condition condition = Condition::kRust;
};

enum class SolidShape { kBox, kCylinder };

/// One solid of the structure. A box has full extents size_m along its local axes; a cylinder has
/// its axis along its local z, centred on the origin of its frame.
struct Solid {
  std::string name;
  SolidShape shape = SolidShape::kBox;
  Eigen::Isometry3d T_world_solid = Eigen::Isometry3d::Identity();
  Eigen::Vector3d size_m = Eigen::Vector3d::Zero();  ///< box only
  double radius_m = 0.0;                             ///< cylinder only
  double length_m = 0.0;                             ///< cylinder only
  Material material = Material::kSteel;
  std::vector<ConditionPatch> patches;
};

/// A named robot stance: base pose and, optionally, the four feet in the world frame.
struct SceneStance {
  std::string name;
  Eigen::Vector3d base_position_world = Eigen::Vector3d::Zero();
  Eigen::Quaterniond R_world_base = Eigen::Quaterniond::Identity();
  /// Indexed by leg (LF, RF, LH, RH). Absent: the nominal stance projected onto the surface.
  std::optional<std::array<Eigen::Vector3d, kNumLegs>> feet_world;
};

/// A named goal: a base position and the body's z axis there (pointing away from the surface it
/// stands on).
struct SceneGoal {
  std::string name;
  Eigen::Vector3d base_position_world = Eigen::Vector3d::Zero();
  Eigen::Vector3d base_normal_world = Eigen::Vector3d::UnitZ();
  double tolerance_m = 0.1;
};

struct Scene {
  int format = 1;
  std::string name;
  std::string description;
  std::string source_file;  ///< the file it was loaded from, for messages
  Eigen::Vector3d gravity_world = Eigen::Vector3d(0, 0, -9.81);
  std::vector<Solid> solids;
  std::vector<SceneStance> stances;  ///< in file order
  std::vector<SceneGoal> goals;      ///< in file order; the first is the default goal

  const SceneStance* findStance(const std::string& name) const;
  const SceneGoal* findGoal(const std::string& name) const;
};

/// Loads and validates a scene file. Throws InputError naming the file and the key on any problem:
/// unknown key, wrong type, missing or non-positive size, negative radius, unknown material or
/// condition, duplicate name, no stance.
Scene loadScene(const std::string& path);
/// The same from text; `source` names it in messages.
Scene parseScene(const std::string& yaml_text, const std::string& source);

/// The scene files of a folder, sorted: every `*.yaml` except the `*.expected.yaml` companions that
/// hold a scene's expected planning outcomes.
std::vector<std::string> listSceneFiles(const std::string& folder);

}  // namespace ferroclimb

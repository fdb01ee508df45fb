#include "ferroclimb/datasets/scene.h"

#include <algorithm>
#include <filesystem>

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <set>
#include <sstream>

#include "ferroclimb/core/errors.h"
#include "ferroclimb/core/yaml_reader.h"

namespace ferroclimb {
namespace {

constexpr double kPi = 3.14159265358979323846;

std::string joinNames(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& name : names) out += (out.empty() ? "" : ", ") + name;
  return out;
}

// yaml-cpp keeps a repeated key and answers lookups with its first value, so a copy-pasted key
// would silently shadow the intended one; reject it instead.
void rejectDuplicateKeys(const YamlObject& object) {
  std::set<std::string> seen;
  for (const auto& key : object.keys()) {
    if (!seen.insert(key).second) object.fail(key, "appears twice");
  }
}

// R = Rz(yaw)·Ry(pitch)·Rx(roll), the REP 103 fixed-axis roll-pitch-yaw.
Eigen::Matrix3d rotationFromRpyDeg(const Eigen::Vector3d& rpy_deg) {
  const Eigen::Vector3d rpy = rpy_deg * kPi / 180.0;
  return (Eigen::AngleAxisd(rpy.z(), Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(rpy.y(), Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(rpy.x(), Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

// Distance from a point to the surface of a solid, analytic; used to catch a patch placed off its
// solid, which would silently cover nothing.
double distanceToSolidSurface(const Solid& solid, const Eigen::Vector3d& p_world) {
  const Eigen::Vector3d p_solid = solid.T_world_solid.inverse() * p_world;
  if (solid.shape == SolidShape::kBox) {
    const Eigen::Vector3d half = solid.size_m / 2.0;
    const Eigen::Vector3d excess = p_solid.cwiseAbs() - half;
    if ((excess.array() <= 0.0).all()) return -excess.maxCoeff();
    return excess.cwiseMax(0.0).norm();
  }
  const double rho = std::hypot(p_solid.x(), p_solid.y());
  const double radial = rho - solid.radius_m;
  const double axial = std::abs(p_solid.z()) - solid.length_m / 2.0;
  if (radial <= 0.0 && axial <= 0.0) return std::min(-radial, -axial);
  return std::hypot(std::max(radial, 0.0), std::max(axial, 0.0));
}

Eigen::Vector3d getPositiveVector3(const YamlObject& object, const std::string& key) {
  const Eigen::Vector3d v = object.getVector3(key);
  for (int i = 0; i < 3; ++i) {
    if (!(v[i] > 0.0)) {
      std::ostringstream what;
      what << "element " << i << " must be > 0, got " << v[i];
      object.fail(key, what.str());
    }
  }
  return v;
}

ConditionPatch parsePatch(const YamlObject& object, const Solid& solid) {
  rejectDuplicateKeys(object);
  ConditionPatch patch;
  patch.center_world = object.getVector3("center");
  patch.radius_m = object.getPositive("radius");
  const std::string condition = object.getString("condition");
  const auto parsed = conditionFromString(condition);
  if (!parsed) {
    object.fail("condition", "unknown condition '" + condition + "' (expected one of " +
                                 joinNames(conditionNames()) + ")");
  }
  patch.condition = *parsed;
  object.finish();
  if (distanceToSolidSurface(solid, patch.center_world) > patch.radius_m) {
    object.fail("center", "lies farther than its radius from the surface of solid '" + solid.name +
                              "', so the patch covers nothing");
  }
  return patch;
}

Solid parseSolid(const YamlObject& object) {
  rejectDuplicateKeys(object);
  Solid solid;
  solid.name = object.getString("name");
  if (solid.name.empty()) object.fail("name", "must not be empty");
  const std::string shape = object.getChoice("shape", {"box", "cylinder"});
  const Eigen::Vector3d center_world = object.getVector3("center");
  const Eigen::Vector3d rpy_deg = object.getVector3("rpy_deg", Eigen::Vector3d::Zero());
  solid.T_world_solid = Eigen::Isometry3d::Identity();
  solid.T_world_solid.linear() = rotationFromRpyDeg(rpy_deg);
  solid.T_world_solid.translation() = center_world;
  if (shape == "box") {
    solid.shape = SolidShape::kBox;
    if (object.has("radius")) object.fail("radius", "a box has no radius (use size)");
    if (object.has("length")) object.fail("length", "a box has no length (use size)");
    solid.size_m = getPositiveVector3(object, "size");
  } else {
    solid.shape = SolidShape::kCylinder;
    if (object.has("size")) object.fail("size", "a cylinder has no size (use radius and length)");
    solid.radius_m = object.getPositive("radius");
    solid.length_m = object.getPositive("length");
  }
  const std::string material = object.getString("material");
  const auto parsed = materialFromString(material);
  if (!parsed) {
    object.fail("material", "unknown material '" + material + "' (expected one of " +
                                joinNames(materialNames()) + ")");
  }
  solid.material = *parsed;
  if (object.has("patches")) {
    for (const auto& patch : object.getObjectList("patches")) {
      solid.patches.push_back(parsePatch(patch, solid));
    }
  } else {
    object.getString("patches", "");  // marks an explicit `patches:` with no value as read
  }
  object.finish();
  return solid;
}

SceneStance parseStance(const std::string& name, const YamlObject& object) {
  rejectDuplicateKeys(object);
  SceneStance stance;
  stance.name = name;
  stance.base_position_world = object.getVector3("base_position");
  stance.R_world_base = Eigen::Quaterniond(rotationFromRpyDeg(object.getVector3("base_rpy_deg")));
  if (object.has("feet")) {
    const YamlObject feet = object.getObject("feet");
    rejectDuplicateKeys(feet);
    std::array<Eigen::Vector3d, kNumLegs> feet_world;
    for (Leg leg : kAllLegs) feet_world[index(leg)] = feet.getVector3(toString(leg));
    feet.finish();  // any other key (a misspelt leg) is an error
    stance.feet_world = feet_world;
  } else {
    object.getString("feet", "");
  }
  object.finish();
  return stance;
}

SceneGoal parseGoal(const std::string& name, const YamlObject& object) {
  rejectDuplicateKeys(object);
  SceneGoal goal;
  goal.name = name;
  goal.base_position_world = object.getVector3("base_position");
  const Eigen::Vector3d normal = object.getVector3("base_normal");
  if (!(normal.norm() > 1e-9)) object.fail("base_normal", "must not be the zero vector");
  goal.base_normal_world = normal.normalized();
  goal.tolerance_m = object.getPositive("tolerance_m", 0.10);
  object.finish();
  return goal;
}

Scene parseRoot(const YamlObject& root) {
  rejectDuplicateKeys(root);
  Scene scene;
  scene.source_file = root.source();
  scene.format = root.getInt("format");
  if (scene.format != 1) {
    root.fail("format", "unsupported format version " + std::to_string(scene.format) +
                            " (this program reads format 1)");
  }
  scene.name = root.getString("name");
  if (scene.name.empty()) root.fail("name", "must not be empty");
  scene.description = root.getString("description");
  if (scene.description.empty()) root.fail("description", "must not be empty");
  if (scene.description.find('\n') != std::string::npos) {
    root.fail("description", "must be one line");
  }
  scene.gravity_world = root.getVector3("gravity", Eigen::Vector3d(0, 0, -9.81));

  const auto solids = root.getObjectList("solids");
  if (solids.empty()) root.fail("solids", "must list at least one solid");
  std::set<std::string> solid_names;
  for (const auto& object : solids) {
    scene.solids.push_back(parseSolid(object));
    if (!solid_names.insert(scene.solids.back().name).second) {
      object.fail("name", "duplicate solid name '" + scene.solids.back().name + "'");
    }
  }

  // Duplicate stance or goal names are repeated mapping keys, caught by rejectDuplicateKeys on the
  // parent map; the set below is the same check, independent of how the YAML library reports
  // repeated keys.
  std::set<std::string> stance_names;
  for (const auto& [name, object] : root.getObjectMap("stances")) {
    if (!stance_names.insert(name).second) root.fail("stances." + name, "duplicate stance name");
    scene.stances.push_back(parseStance(name, object));
  }
  if (scene.stances.empty()) root.fail("stances", "must name at least one stance");

  if (root.has("goals")) {
    std::set<std::string> goal_names;
    for (const auto& [name, object] : root.getObjectMap("goals")) {
      if (!goal_names.insert(name).second) root.fail("goals." + name, "duplicate goal name");
      scene.goals.push_back(parseGoal(name, object));
    }
  } else {
    root.getString("goals", "");
  }
  root.finish();
  return scene;
}

}  // namespace

const SceneStance* Scene::findStance(const std::string& stance_name) const {
  for (const auto& stance : stances) {
    if (stance.name == stance_name) return &stance;
  }
  return nullptr;
}

const SceneGoal* Scene::findGoal(const std::string& goal_name) const {
  for (const auto& goal : goals) {
    if (goal.name == goal_name) return &goal;
  }
  return nullptr;
}

// The strict reader turns every expected problem into an InputError naming the key; a YAML library
// error can still escape from odd input (a mapping or list used as a key), and it must reach the
// user as bad input, not a crash.
Scene loadScene(const std::string& path) {
  try {
    return parseRoot(YamlObject::loadFile(path));
  } catch (const YAML::Exception& e) {
    throw InputError(path + ": malformed scene: " + e.what());
  }
}

Scene parseScene(const std::string& yaml_text, const std::string& source) {
  try {
    return parseRoot(YamlObject::parse(yaml_text, source));
  } catch (const YAML::Exception& e) {
    throw InputError(source + ": malformed scene: " + e.what());
  }
}

std::vector<std::string> listSceneFiles(const std::string& folder) {
  namespace fs = std::filesystem;
  std::vector<std::string> out;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(folder, ec)) {
    const std::string name = entry.path().filename().string();
    const std::string expected = ".expected.yaml";
    if (entry.path().extension() != ".yaml") continue;
    if (name.size() >= expected.size() &&
        name.compare(name.size() - expected.size(), expected.size(), expected) == 0) {
      continue;
    }
    out.push_back(entry.path().string());
  }
  if (ec) throw InputError(folder + ": cannot list scene files (" + ec.message() + ")");
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace ferroclimb

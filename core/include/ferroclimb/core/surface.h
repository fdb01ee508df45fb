#pragma once
// Surface materials and conditions, shared by scenes (what is there) and the robot model (how well
// a magnet holds on it).

#include <optional>
#include <string>
#include <vector>

namespace ferroclimb {

enum class Material { kSteel, kPaintedSteel, kStainless, kAluminium, kConcrete, kWood };
enum class Condition { kRust, kPaint, kDirt, kCrack, kWeldSeam };

/// Names as written in files: steel, painted_steel, stainless, aluminium, concrete, wood.
const std::vector<std::string>& materialNames();
/// Names as written in files: rust, paint, dirt, crack, weld_seam.
const std::vector<std::string>& conditionNames();
std::string toString(Material material);
std::string toString(Condition condition);
/// Returns nullopt for an unknown name.
std::optional<Material> materialFromString(const std::string& name);
std::optional<Condition> conditionFromString(const std::string& name);

}  // namespace ferroclimb

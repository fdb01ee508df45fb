#include "ferroclimb/core/surface.h"

namespace ferroclimb {

const std::vector<std::string>& materialNames() {
  static const std::vector<std::string> names = {"steel",     "painted_steel", "stainless",
                                                 "aluminium", "concrete",      "wood"};
  return names;
}

const std::vector<std::string>& conditionNames() {
  static const std::vector<std::string> names = {"rust", "paint", "dirt", "crack", "weld_seam"};
  return names;
}

std::string toString(Material material) {
  return materialNames().at(static_cast<size_t>(material));
}
std::string toString(Condition condition) {
  return conditionNames().at(static_cast<size_t>(condition));
}

std::optional<Material> materialFromString(const std::string& name) {
  const auto& names = materialNames();
  for (size_t i = 0; i < names.size(); ++i) {
    if (names[i] == name) return static_cast<Material>(i);
  }
  return std::nullopt;
}

std::optional<Condition> conditionFromString(const std::string& name) {
  const auto& names = conditionNames();
  for (size_t i = 0; i < names.size(); ++i) {
    if (names[i] == name) return static_cast<Condition>(i);
  }
  return std::nullopt;
}

}  // namespace ferroclimb

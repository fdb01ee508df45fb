#pragma once
// Leg names and indices: LF, RF, LH, RH (left/right, front/hind), indexed 0-3 in that order.

#include <array>
#include <optional>
#include <string>

namespace ferroclimb {

enum class Leg { kLF = 0, kRF = 1, kLH = 2, kRH = 3 };
constexpr int kNumLegs = 4;
constexpr int kJointsPerLeg = 3;
constexpr int kNumJoints = kNumLegs * kJointsPerLeg;
constexpr std::array<Leg, kNumLegs> kAllLegs = {Leg::kLF, Leg::kRF, Leg::kLH, Leg::kRH};

inline int index(Leg leg) { return static_cast<int>(leg); }
inline std::string toString(Leg leg) {
  static const char* names[] = {"LF", "RF", "LH", "RH"};
  return names[index(leg)];
}
inline std::optional<Leg> legFromString(const std::string& name) {
  for (Leg leg : kAllLegs) {
    if (toString(leg) == name) return leg;
  }
  return std::nullopt;
}

}  // namespace ferroclimb

#pragma once
// JSON forms of the value types the tools print (ARCHITECTURE.md keeps their keys stable).

#include <nlohmann/json.hpp>

#include "ferroclimb/perception/frame_perceiver.h"

namespace ferroclimb::apps {

inline nlohmann::json toJson(const Eigen::Vector3d& v) {
  return nlohmann::json::array({v.x(), v.y(), v.z()});
}

/// {"planes":[...], "corners":[...], "timing_ms":{...}, "upcoming_surface":{...},
/// "corner_ahead":{...}}
nlohmann::json toJson(const FramePerception& perception);

}  // namespace ferroclimb::apps

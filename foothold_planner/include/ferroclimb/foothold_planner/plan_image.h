#pragma once
// Debug picture of a planning result: an orthographic view from the free side of the surfaces the
// plan uses (looking against their mean normal, travel direction up), with the map's surface
// voxels shaded by facing and coloured by adhesion, the body path, the support triangle of every
// swing, footholds numbered by step and coloured by leg, rejected candidate footholds coloured by
// the reason they failed, and a legend. (The unfolded net of the surfaces is still to come.)

#include <string>

#include "ferroclimb/foothold_planner/foothold_planner.h"

namespace ferroclimb {

/// Writes the picture as PNG, atomically. Throws RunError if the file cannot be written.
void writePlanImage(const std::string& path, const SurfaceMap& map, const PlanRequest& request,
                    const PlanResult& result, int width_px = 1400, int height_px = 1000);

}  // namespace ferroclimb

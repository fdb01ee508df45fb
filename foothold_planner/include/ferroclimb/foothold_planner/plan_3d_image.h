#pragma once
// 3D perspective picture of a planning result: the scene's triangle mesh (when the plan was made on
// the scene's true surfaces) or the map's surface voxels (a perceived map: what the planner saw),
// shaded by facing and coloured by material or by normal, seen obliquely from the free side of the
// surfaces the plan uses; over it the plan: body path, body boxes at the stances, support
// triangles, footholds coloured by leg, the goal, and a legend. The plan is drawn over the
// surfaces (not hidden by them).

#include <Eigen/Core>
#include <string>

#include "ferroclimb/datasets/scene_mesh.h"
#include "ferroclimb/foothold_planner/foothold_planner.h"

namespace ferroclimb {

/// Writes the picture as PNG, atomically. `mesh` null: the map's surface voxels are drawn.
/// `body_size_m`: the body box drawn at the stances. Throws RunError if the file cannot be written.
void writePlan3dImage(const std::string& path, const SurfaceMap& map, const PlanRequest& request,
                      const PlanResult& result, const SceneMesh* mesh,
                      const Eigen::Vector3d& body_size_m, int width_px = 1400,
                      int height_px = 1000);

}  // namespace ferroclimb

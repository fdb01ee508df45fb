#pragma once
// The map's planar patches in a form the body path's validity checks can query quickly: the
// closest point of each patch to a point, for the body normal field and the legs' workspaces.

#include <Eigen/Core>
#include <vector>

#include "ferroclimb/mapping/surface_map.h"

namespace ferroclimb::planner_detail {

struct IndexedPatch {
  int plane_id = -1;
  Eigen::Vector3d n_world = Eigen::Vector3d::UnitZ();
  double d = 0.0;
  Eigen::Vector3d origin_world = Eigen::Vector3d::Zero();
  Eigen::Vector3d u_world = Eigen::Vector3d::UnitX(), v_world = Eigen::Vector3d::UnitY();
  std::vector<Eigen::Vector2d> boundary;  ///< in (u, v)
  Eigen::AlignedBox3d bounds_world;
  double quality = 0.0;
  /// The outline's smaller extent: √(12 λ_min) of its area's second moments (a rectangle's
  /// width).
  double minor_extent_m = 0.0;
};

struct PatchPoint {
  const IndexedPatch* patch = nullptr;
  Eigen::Vector3d p_world = Eigen::Vector3d::Zero();
  double distance_m = 0.0;
};

class SurfacePatchIndex {
 public:
  explicit SurfacePatchIndex(const std::vector<SurfacePatch>& patches);

  /// Closest points of the patches whose free side faces `p_world` and that lie within
  /// `radius_m`, one per patch.
  void closestPoints(const Eigen::Vector3d& p_world, double radius_m,
                     std::vector<PatchPoint>& out) const;
  /// True if `p_world` projects inside the patch's boundary.
  static bool contains(const IndexedPatch& patch, const Eigen::Vector3d& p_world);
  const std::vector<IndexedPatch>& patches() const { return patches_; }

 private:
  std::vector<IndexedPatch> patches_;
};

}  // namespace ferroclimb::planner_detail

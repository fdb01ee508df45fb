#pragma once
// The scene as a triangle mesh with a CGAL AABB tree over it: ray casting (the simulated camera),
// closest point, and the surface normal, material and condition at a point (the planner's checker).
// CGAL stays behind the implementation.

#include <Eigen/Core>
#include <memory>
#include <optional>
#include <vector>

#include "ferroclimb/core/surface.h"
#include "ferroclimb/datasets/scene.h"

namespace ferroclimb {

/// The faces of a solid, as numbered in hits and labels. Box: 0 = +x, 1 = -x, 2 = +y, 3 = -y, 4 =
/// +z, 5 = -z (local axes). Cylinder: 0 = side, 1 = +z cap, 2 = -z cap.
int faceCount(SolidShape shape);

/// What lies at a point of the structure's surface.
struct SurfacePoint {
  Eigen::Vector3d point_world = Eigen::Vector3d::Zero();
  /// Exact normal of the solid's face (for a cylinder's side the radial direction, not the
  /// facet's), out of the steel.
  Eigen::Vector3d normal_world = Eigen::Vector3d::UnitZ();
  int solid = -1;  ///< index into Scene::solids
  int face = -1;   ///< face of that solid, see faceCount()
  Material material = Material::kSteel;
  std::optional<Condition> condition;  ///< the condition patch covering the point, if any
};

struct RayHit {
  double distance_m = 0.0;  ///< along the unit ray direction
  SurfacePoint surface;
};

/// One face of the scene as a surface primitive: a plane (box faces, cylinder caps) or a cylinder
/// side. Used as ground truth for perception. Plane: n·p + d = 0 with n out of the steel.
struct SceneFace {
  int solid = -1;
  int face = -1;
  bool planar = true;
  Eigen::Vector3d normal_world = Eigen::Vector3d::UnitZ();     ///< planar faces
  double d = 0.0;                                              ///< planar faces
  Eigen::Vector3d axis_point_world = Eigen::Vector3d::Zero();  ///< cylinder sides
  Eigen::Vector3d axis_world = Eigen::Vector3d::UnitZ();       ///< cylinder sides
  double radius_m = 0.0;                                       ///< cylinder sides
  double area_m2 = 0.0;
};

class SceneMesh {
 public:
  /// Tessellates every solid (cylinders with `cylinder_segments` facets around) and builds the AABB
  /// tree.
  explicit SceneMesh(const Scene& scene, int cylinder_segments = 96);
  ~SceneMesh();
  SceneMesh(SceneMesh&&) noexcept;
  SceneMesh& operator=(SceneMesh&&) noexcept;

  const Scene& scene() const;

  /// First intersection of the ray origin + t·direction, 0 < t <= max_range_m. `direction` need not
  /// be unit.
  std::optional<RayHit> castRay(const Eigen::Vector3d& origin_world,
                                const Eigen::Vector3d& direction_world, double max_range_m) const;
  /// The closest point of the structure's surface to `p_world`.
  SurfacePoint closestPoint(const Eigen::Vector3d& p_world) const;
  /// Distance from `p_world` to the surface (unsigned).
  double distance(const Eigen::Vector3d& p_world) const;
  /// True if the point is inside any solid.
  bool inside(const Eigen::Vector3d& p_world) const;
  /// True if the segment a-b crosses the structure's surface.
  bool segmentIntersects(const Eigen::Vector3d& a_world, const Eigen::Vector3d& b_world) const;

  /// Every face of the scene, in (solid, face) order. A face's global id is its index here.
  const std::vector<SceneFace>& faces() const;
  /// Global id of (solid, face), i.e. its index in faces().
  int faceId(int solid, int face) const;

  /// The mesh itself, for drawing and export: vertices and triangles (indices into vertices).
  const std::vector<Eigen::Vector3d>& vertices() const;
  const std::vector<Eigen::Vector3i>& triangles() const;
  /// Global face id of each triangle.
  const std::vector<int>& triangleFaceIds() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ferroclimb

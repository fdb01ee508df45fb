// SurfaceMap::extractPatches on curved steel: a cylinder side comes out as planar facets within
// the flatness tolerance that cover it, each facing along the radius; planes stay one patch.

#include <gtest/gtest.h>

#include <cmath>

#include "ferroclimb/mapping/surface_map.h"
#include "mapping/mapping_test_support.h"

namespace ferroclimb {
namespace {

TEST(SurfacePatches, SplitACylinderSideIntoFlatFacetsAlongTheRadius) {
  const double radius = 4.0, height = 2.0;  // a steel tank, axis z, standing on z = 0
  const SceneMesh mesh(parseScene(R"(format: 1
name: tank
description: a steel cylinder of radius 4 m, 2 m tall
gravity: [0.0, 0.0, -9.81]
solids:
  - name: tank
    shape: cylinder
    center: [0.0, 0.0, 1.0]
    radius: 4.0
    length: 2.0
    material: steel
stances:
  start:
    base_position: [-4.12, 0.0, 1.0]
    base_rpy_deg: [0.0, -90.0, 0.0]
goals:
  up:
    base_position: [-4.12, 0.0, 1.5]
    base_normal: [-1.0, 0.0, 0.0]
)",
                                  "tank"));
  const SurfaceMap map = SurfaceMap::fromScene(mesh, test::robot().adhesion());
  const PatchExtractionOptions options;
  const double tol = options.flatness_tolerance_m;
  int facets = 0, planes = 0;
  double side_area = 0.0;
  const auto patches = map.extractPatches(options);
  for (const SurfacePatch& p : patches) {
    const Eigen::Vector3d c = p.centroid_world;
    const bool on_side =
        std::abs(std::hypot(c.x(), c.y()) - radius) < 0.05 && c.z() > 0.01 && c.z() < height - 0.01;
    if (!p.facet) {
      ++planes;
      EXPECT_FALSE(on_side) << "a patch of the side that is not a facet";
      continue;
    }
    ++facets;
    ASSERT_TRUE(on_side) << "facet at (" << c.transpose() << ")";
    EXPECT_EQ(map.planes().at(p.plane_id).planar, false);
    EXPECT_LE(p.rms_m, tol);
    // Facing out along the radius at its centroid, and flat: its outline stays within the
    // tolerance (plus the voxel discs' margin) of the cylinder.
    const Eigen::Vector3d radial = Eigen::Vector3d(c.x(), c.y(), 0.0).normalized();
    EXPECT_GT(p.n_world.dot(radial), std::cos(2.0 * M_PI / 180.0));
    for (const Eigen::Vector3d& b : p.boundary_world)
      EXPECT_NEAR(std::hypot(b.x(), b.y()), radius, tol + map.resolution());
    side_area += p.area_m2;
  }
  // Within ±tol of its plane a facet is at most 4·√(R·tol) wide (its arc bows by 2·tol); the
  // region growing takes no more than about twice as many.
  const double circumference = 2.0 * M_PI * radius;
  EXPECT_GE(facets, static_cast<int>(circumference / (4.0 * std::sqrt(radius * tol))));
  EXPECT_LE(facets, static_cast<int>(circumference / std::sqrt(2.0 * radius * tol)) + 1);
  EXPECT_NEAR(side_area, circumference * height, 0.1 * circumference * height);
  EXPECT_EQ(planes, 2);  // the top and the bottom
}

TEST(SurfacePatches, LeavePlanarFacesWhole) {
  const SceneMesh mesh(loadScene(test::sceneFile("ship_hull_ribs")));
  const SurfaceMap map = SurfaceMap::fromScene(mesh, test::robot().adhesion());
  const auto patches = map.extractPatches();
  ASSERT_FALSE(patches.empty());
  for (const SurfacePatch& p : patches) {
    EXPECT_FALSE(p.facet) << "plane " << p.plane_id;
    EXPECT_LT(p.rms_m, 1e-3);
  }
}

}  // namespace
}  // namespace ferroclimb

// What the map knows without a frame: the robot's own volume set free (SurfaceMap::markFree) and
// the surface its feet stand on inserted from contact (SurfaceMap::integrateSupport).

#include <gtest/gtest.h>

#include <random>

#include "ferroclimb/mapping/surface_map.h"

namespace ferroclimb {
namespace {

Eigen::Isometry3d tiltedBox() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = (Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(-0.7, Eigen::Vector3d::UnitY()))
                   .toRotationMatrix();
  T.translation() = Eigen::Vector3d(-0.14, -0.2, 0.8);
  return T;
}

TEST(MarkFree, EverySegmentAndBoxInsideTheVolumeIsFreeAndNothingOutsideIsSeen) {
  SurfaceMap map;
  const Eigen::Isometry3d T = tiltedBox();
  const Eigen::Vector3d size(0.3, 0.06, 0.06);
  EXPECT_FALSE(map.boxFree(T, size));  // unknown counts as occupied
  EXPECT_GT(map.markFree(T, size), 0);
  EXPECT_TRUE(map.boxFree(T, size));
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  for (int i = 0; i < 2000; ++i) {
    const Eigen::Vector3d a =
        T * Eigen::Vector3d(u(rng) * size.x(), u(rng) * size.y(), u(rng) * size.z());
    const Eigen::Vector3d b =
        T * Eigen::Vector3d(u(rng) * size.x(), u(rng) * size.y(), u(rng) * size.z());
    ASSERT_TRUE(map.segmentFree(a, b)) << a.transpose() << " -> " << b.transpose();
  }
  // Beyond the box (by more than a voxel) nothing was set.
  EXPECT_EQ(map.occupancy(T * Eigen::Vector3d(0.0, 0.1, 0.0)), SurfaceMap::Occupancy::kUnknown);
  EXPECT_EQ(map.occupancy(T * Eigen::Vector3d(0.2, 0.0, 0.0)), SurfaceMap::Occupancy::kUnknown);
}

TEST(MarkFree, ALegAlongAVoxelEdgeIsFree) {
  // A leg axis that runs along voxel edges and crosses two boundaries at once.
  SurfaceMap map;
  const Eigen::Vector3d a(-0.14, -0.2, 0.82), b(-0.14, -0.2, 0.70);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = 0.5 * (a + b);
  map.markFree(T, Eigen::Vector3d(0.05, 0.05, 0.17));
  EXPECT_TRUE(map.segmentFree(a, b));
  EXPECT_TRUE(map.segmentFree(Eigen::Vector3d(-0.1404, -0.1950, 0.8050),
                              Eigen::Vector3d(-0.1473, -0.2002, 0.7998)));
  EXPECT_TRUE(
      map.segmentFree(Eigen::Vector3d(-0.13, -0.19, 0.81), Eigen::Vector3d(-0.15, -0.21, 0.79)));
}

std::vector<Eigen::Vector3d> squareFeet(double z) {
  return {{0.3, 0.3, z}, {0.3, -0.3, z}, {-0.3, 0.3, z}, {-0.3, -0.3, z}};
}

TEST(IntegrateSupport, InsertsThePlaneInsideTheFeetAtTheGivenQualityAndFreesAboveIt) {
  SurfaceMap map;
  const int inserted =
      map.integrateSupport(squareFeet(0.0), Eigen::Vector3d::UnitZ(), 0.6, 0.05, 0.12);
  // The 0.7 m square at 2 cm: about 35 × 35 voxels.
  EXPECT_GT(inserted, 30 * 30);
  EXPECT_LT(inserted, 40 * 40);
  const std::optional<SurfaceVoxel> centre = map.surfaceAt(Eigen::Vector3d(0.0, 0.0, 0.0));
  ASSERT_TRUE(centre);
  EXPECT_NEAR(centre->quality, 0.6, 1e-6);
  EXPECT_GT(centre->n_world.z(), 0.999);
  EXPECT_GE(centre->plane_id, 0);
  EXPECT_FALSE(map.surfaceAt(Eigen::Vector3d(0.5, 0.0, 0.0)));  // outside the grown hull
  EXPECT_EQ(map.occupancy(Eigen::Vector3d(0.0, 0.0, 0.08)), SurfaceMap::Occupancy::kFree);
  EXPECT_EQ(map.occupancy(Eigen::Vector3d(0.0, 0.0, -0.05)), SurfaceMap::Occupancy::kUnknown);
  // A second support on the same plane joins its map plane.
  std::vector<Eigen::Vector3d> moved = squareFeet(0.005);
  for (Eigen::Vector3d& f : moved) f.x() += 0.8;
  EXPECT_GT(map.integrateSupport(moved, Eigen::Vector3d::UnitZ(), 0.6, 0.05, 0.12), 0);
  EXPECT_EQ(map.surfaceAt(Eigen::Vector3d(0.8, 0.0, 0.0))->plane_id, centre->plane_id);
}

TEST(IntegrateSupport, FeetOnTwoSurfacesInsertNothing) {
  SurfaceMap map;
  std::vector<Eigen::Vector3d> feet = squareFeet(0.0);
  feet[0].z() = 0.2;  // one foot on a wall
  EXPECT_EQ(map.integrateSupport(feet, Eigen::Vector3d::UnitZ(), 0.6, 0.05, 0.12), 0);
  EXPECT_EQ(map.statistics().surface_voxels, 0u);
}

}  // namespace
}  // namespace ferroclimb

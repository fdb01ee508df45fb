// SurfaceMap::integrate on posed frames of stored scenes: surfaces where the scene's surfaces are,
// normals, plane ids and qualities right, free space carved where the camera saw through it.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

#include "ferroclimb/core/errors.h"
#include "ferroclimb/mapping/surface_map.h"
#include "ferroclimb/perception/plane_segmenter.h"
#include "mapping/mapping_test_support.h"

namespace ferroclimb {
namespace {

using test::lookAt;
using test::renderFrame;
using test::truthSegmentation;

double angleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * 180.0 / M_PI;
}

double quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[std::min(v.size() - 1, size_t(q * (v.size() - 1) + 0.5))];
}

/// Eight views of the wall-to-ceiling corner from below it, moving sideways and up.
std::vector<Eigen::Isometry3d> cornerViews(int n = 8) {
  std::vector<Eigen::Isometry3d> poses;
  for (int i = 0; i < n; ++i) {
    const double s = n > 1 ? double(i) / (n - 1) : 0.0;
    poses.push_back(lookAt(Eigen::Vector3d(-0.9 + 0.2 * s, -0.3 + 0.6 * s, 1.5 + 0.3 * s),
                           Eigen::Vector3d(0.0, 0.2 - 0.4 * s, 2.35)));
  }
  return poses;
}

class WallToCeiling : public ::testing::Test {
 protected:
  WallToCeiling() : mesh_(loadScene(test::sceneFile("wall_to_ceiling"))) {
    wall_face_ = mesh_.faceId(0, 1);     // wall's -x face, x = 0
    ceiling_face_ = mesh_.faceId(1, 5);  // ceiling's -z face, z = 2.5
  }
  /// Quality 0.9 for the wall's face, 0.4 for the ceiling's, 0.2 for anything else.
  std::vector<double> qualities(const std::vector<int>& face_of_plane) const {
    std::vector<double> q;
    for (int face : face_of_plane)
      q.push_back(face == wall_face_ ? 0.9 : face == ceiling_face_ ? 0.4 : 0.2);
    return q;
  }
  SceneMesh mesh_;
  int wall_face_ = -1, ceiling_face_ = -1;
  CameraInfo cam_ = test::testCamera();
};

TEST_F(WallToCeiling, SurfaceVoxelsLieOnTheTrueSurfacesWithTheirNormals) {
  SurfaceMap map;
  int frame = 0;
  for (const auto& T : cornerViews()) {
    const auto f = renderFrame(mesh_, T, cam_, 0.0036, ++frame);
    std::vector<int> faces;
    const auto seg = truthSegmentation(f, mesh_, &faces);
    const IntegrationStats s = map.integrate(f.cloud, T, seg, qualities(faces), cam_);
    EXPECT_TRUE(s.carved);
    EXPECT_GT(s.surface_updates, 500);
  }
  const auto voxels = map.allSurfaceVoxels();
  ASSERT_GT(voxels.size(), 3000u);
  std::vector<double> dist, err;
  int wall = 0, ceiling = 0;
  for (const SurfaceVoxel& v : voxels) {
    dist.push_back(mesh_.distance(v.surface_point_world));
    ASSERT_TRUE(v.hasNormal());
    err.push_back(angleDeg(v.n_world, mesh_.closestPoint(v.surface_point_world).normal_world));
    if (v.n_world.x() < -0.99) ++wall;
    if (v.n_world.z() < -0.99) ++ceiling;
  }
  // Points snapped to their (exact) planes: surface points on the surface, normals exact except
  // at the corner line, where a voxel holds both faces.
  EXPECT_LT(quantile(dist, 0.99), 0.25 * map.resolution());
  EXPECT_LT(quantile(err, 0.5), 0.1);
  EXPECT_LT(quantile(err, 0.95), 2.0);
  EXPECT_GT(wall, 1000);
  EXPECT_GT(ceiling, 1000);
  // Every voxel centre within one voxel of a surface (nothing in free space).
  for (const SurfaceVoxel& v : voxels) ASSERT_LT(mesh_.distance(v.center_world), map.resolution());
}

TEST_F(WallToCeiling, PlaneIdsAndQualitiesAreStableAcrossFrames) {
  SurfaceMap map;
  const Eigen::Vector3d wall_point(0.0, 0.0, 2.0), ceiling_point(-0.4, 0.0, 2.5);
  int wall_id = -1, ceiling_id = -1, frame = 0;
  for (const auto& T : cornerViews()) {
    const auto f = renderFrame(mesh_, T, cam_, 0.0036, ++frame);
    std::vector<int> faces;
    // Frame plane indices change order from frame to frame; map ids must not.
    const auto seg = truthSegmentation(f, mesh_, &faces, frame % 2 == 0);
    map.integrate(f.cloud, T, seg, qualities(faces), cam_);
    const auto w = map.nearestSurface(wall_point, 0.03);
    const auto c = map.nearestSurface(ceiling_point, 0.03);
    ASSERT_TRUE(w && c) << "frame " << frame;
    if (frame == 1) {
      wall_id = w->plane_id;
      ceiling_id = c->plane_id;
      ASSERT_GE(wall_id, 0);
      ASSERT_GE(ceiling_id, 0);
      ASSERT_NE(wall_id, ceiling_id);
    }
    EXPECT_EQ(w->plane_id, wall_id) << "frame " << frame;
    EXPECT_EQ(c->plane_id, ceiling_id) << "frame " << frame;
    EXPECT_NEAR(w->quality, 0.9, 1e-5);
    EXPECT_NEAR(c->quality, 0.4, 1e-5);
    EXPECT_EQ(w->observations, static_cast<uint32_t>(frame));
  }
  // Each face's voxels carry its one id, and the map has one live plane per face seen.
  int on_wall = 0, wall_ok = 0;
  for (const SurfaceVoxel& v : map.allSurfaceVoxels()) {
    const SurfacePoint sp = mesh_.closestPoint(v.surface_point_world);
    if (mesh_.faceId(sp.solid, sp.face) != wall_face_ || v.surface_point_world.z() > 2.45) continue;
    ++on_wall;
    if (v.plane_id == wall_id && std::abs(v.quality - 0.9) < 1e-5) ++wall_ok;
  }
  ASSERT_GT(on_wall, 1000);
  EXPECT_EQ(wall_ok, on_wall);
  std::set<int> live;
  for (const MapPlane& p : map.planes())
    if (p.merged_into < 0) live.insert(p.id);
  EXPECT_EQ(live.size(), 2u);
  const MapPlane& wall = map.planes()[wall_id];
  EXPECT_LT(angleDeg(wall.n_world, Eigen::Vector3d(-1, 0, 0)), 0.1);
  EXPECT_NEAR(wall.d, 0.0, 0.002);  // x = 0
  EXPECT_EQ(wall.frames, 8);
}

TEST_F(WallToCeiling, TwoSightingsOfOneWallAreMergedWhenAFrameJoinsThem) {
  SurfaceMap map;
  // Left and right ends of the wall, far apart, then the whole wall.
  const auto left = lookAt({-0.5, -1.1, 1.0}, {0.0, -1.1, 1.0});
  const auto right = lookAt({-0.5, 1.1, 1.0}, {0.0, 1.1, 1.0});
  const auto whole = lookAt({-1.6, 0.0, 1.0}, {0.0, 0.0, 1.0});
  int ids[2];
  int k = 0;
  for (const auto& T : {left, right}) {
    const auto f = renderFrame(mesh_, T, cam_);
    std::vector<int> faces;
    map.integrate(f.cloud, T, truthSegmentation(f, mesh_, &faces), qualities(faces), cam_);
    const auto v = map.nearestSurface(T.translation() + Eigen::Vector3d(0.5, 0, 0), 0.03);
    ASSERT_TRUE(v);
    ids[k++] = v->plane_id;
  }
  ASSERT_NE(ids[0], ids[1]) << "disjoint sightings are separate planes until joined";
  const auto f = renderFrame(mesh_, whole, cam_);
  std::vector<int> faces;
  const auto s =
      map.integrate(f.cloud, whole, truthSegmentation(f, mesh_, &faces), qualities(faces), cam_);
  EXPECT_EQ(s.merged_planes, 1);
  const int kept = std::min(ids[0], ids[1]), dropped = std::max(ids[0], ids[1]);
  EXPECT_EQ(map.planes()[dropped].merged_into, kept);
  EXPECT_EQ(map.resolvePlaneId(dropped), kept);
  for (const auto& T : {left, right})
    EXPECT_EQ(map.nearestSurface(T.translation() + Eigen::Vector3d(0.5, 0, 0), 0.03)->plane_id,
              kept);
  for (const SurfaceVoxel& v : map.allSurfaceVoxels())
    if (v.n_world.x() < -0.99) ASSERT_EQ(v.plane_id, kept);
}

TEST_F(WallToCeiling, FreeSpaceIsCarvedWhereTheCameraSawThrough) {
  SurfaceMap map;  // unknown space counts as occupied by default
  const auto views = cornerViews();
  for (const auto& T : views) {
    const auto f = renderFrame(mesh_, T, cam_, 0.0036);
    std::vector<int> faces;
    map.integrate(f.cloud, T, truthSegmentation(f, mesh_, &faces), qualities(faces), cam_);
  }
  // A few centimetres around the camera stay unknown: cells there reach outside the view.
  const Eigen::Vector3d eye = views[3] * Eigen::Vector3d(0.0, 0.0, 0.15);
  // In front of the wall, seen through: free, also under the strict policy.
  EXPECT_EQ(map.occupancy({-0.3, 0.0, 2.0}), SurfaceMap::Occupancy::kFree);
  EXPECT_TRUE(map.segmentFree(eye, {-0.12, 0.0, 2.0}));
  EXPECT_TRUE(map.segmentFree(eye, {-0.3, 0.1, 2.38}));
  // Through the wall or into the ceiling: blocked, whatever the policy for unknown space.
  EXPECT_FALSE(map.segmentFree(eye, {0.3, 0.0, 2.0}, UnknownSpace::kFree));
  EXPECT_FALSE(map.segmentFree(eye, {-0.3, 0.0, 2.7}, UnknownSpace::kFree));
  // Behind the wall: never seen.
  EXPECT_EQ(map.occupancy({0.2, 0.0, 2.0}), SurfaceMap::Occupancy::kUnknown);
  EXPECT_FALSE(map.segmentFree({0.2, 0.0, 1.8}, {0.2, 0.0, 2.0}));
  EXPECT_TRUE(map.segmentFree({0.2, 0.0, 1.8}, {0.2, 0.0, 2.0}, UnknownSpace::kFree));
  // A robot-body box in the room is free; pushed into the wall it is not.
  Eigen::Isometry3d body = Eigen::Isometry3d::Identity();
  body.translation() = Eigen::Vector3d(-0.25, 0.0, 2.0);
  EXPECT_TRUE(map.boxFree(body, {0.1, 0.3, 0.3}));
  body.translation().x() = -0.02;
  EXPECT_FALSE(map.boxFree(body, {0.1, 0.3, 0.3}, UnknownSpace::kFree));
  // Tilted boxes: along the wall, clear of it, free; rotated into it, not.
  body.translation().x() = -0.16;
  body.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  EXPECT_TRUE(map.boxFree(body, {0.05, 0.15, 0.3}));
  body.linear() = Eigen::AngleAxisd(1.2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  EXPECT_FALSE(map.boxFree(body, {0.05, 0.4, 0.3}, UnknownSpace::kFree));
}

TEST_F(WallToCeiling, AnObstacleThatLeavesIsCarvedAway) {
  // The scene with a box in front of the wall, then without it, from the same viewpoint.
  Scene cluttered = mesh_.scene();
  Solid box;
  box.name = "crate";
  box.shape = SolidShape::kBox;
  box.T_world_solid.translation() = Eigen::Vector3d(-0.3, 0.0, 1.8);
  box.size_m = Eigen::Vector3d(0.1, 0.2, 0.2);
  box.material = Material::kWood;
  cluttered.solids.push_back(box);
  const SceneMesh with_box(cluttered);
  const auto T = lookAt({-1.2, 0.0, 1.8}, {0.0, 0.0, 1.9});
  SurfaceMap map;
  const Eigen::Vector3d box_front(-0.35 - 0.005, 0.0, 1.8);
  {
    const auto f = renderFrame(with_box, T, cam_);
    std::vector<int> faces;
    map.integrate(f.cloud, T, truthSegmentation(f, with_box, &faces), qualities(faces), cam_);
    ASSERT_TRUE(map.surfaceAt(box_front)) << "the crate's front face is mapped";
    EXPECT_EQ(map.occupancy({-0.2, 0.0, 1.8}), SurfaceMap::Occupancy::kUnknown)
        << "the space behind the crate is not seen";
  }
  for (int i = 0; i < 4; ++i) {
    const auto f = renderFrame(mesh_, T, cam_, 0.0, 10 + i);
    std::vector<int> faces;
    map.integrate(f.cloud, T, truthSegmentation(f, mesh_, &faces), qualities(faces), cam_);
  }
  EXPECT_FALSE(map.surfaceAt(box_front));
  EXPECT_EQ(map.occupancy(box_front), SurfaceMap::Occupancy::kFree);
  EXPECT_EQ(map.occupancy({-0.2, 0.0, 1.8}), SurfaceMap::Occupancy::kFree);
  EXPECT_TRUE(map.segmentFree(T * Eigen::Vector3d(0, 0, 0.15), {-0.1, 0.0, 1.85}));
  EXPECT_TRUE(map.nearestSurface({0.0, 0.0, 1.8}, 0.03)) << "the wall behind it appears";
}

TEST_F(WallToCeiling, IntrinsicsAreFittedWhenNotGiven) {
  SurfaceMap given, fitted;
  for (const auto& T : cornerViews(3)) {
    const auto f = renderFrame(mesh_, T, cam_);
    std::vector<int> faces;
    const auto seg = truthSegmentation(f, mesh_, &faces);
    given.integrate(f.cloud, T, seg, qualities(faces), cam_);
    const auto s = fitted.integrate(f.cloud, T, seg, qualities(faces));
    EXPECT_TRUE(s.carved);
  }
  const MapStatistics a = given.statistics(), b = fitted.statistics();
  EXPECT_NEAR(double(a.surface_voxels), double(b.surface_voxels), 0.005 * a.surface_voxels);
  EXPECT_NEAR(double(a.free_leaves), double(b.free_leaves), 0.01 * a.free_leaves);
  EXPECT_EQ(fitted.occupancy({-0.3, 0.0, 2.0}), SurfaceMap::Occupancy::kFree);
}

TEST_F(WallToCeiling, VoxelsWithoutAPlaneGetALocalNormal) {
  SurfaceMap map;
  for (const auto& T : cornerViews(4)) {
    const auto f = renderFrame(mesh_, T, cam_, 0.0);
    map.integrate(f.cloud, T, PlaneSegmentation{}, {}, cam_);
  }
  std::vector<double> err;
  for (const SurfaceVoxel& v : map.allSurfaceVoxels()) {
    EXPECT_EQ(v.plane_id, -1);
    EXPECT_EQ(v.quality, 0.0);  // perception rates planes only
    if (!v.hasNormal()) continue;
    err.push_back(angleDeg(v.n_world, mesh_.closestPoint(v.surface_point_world).normal_world));
  }
  ASSERT_GT(err.size(), 2000u);
  EXPECT_LT(quantile(err, 0.5), 2.0);
  EXPECT_LT(quantile(err, 0.9), 10.0);
}

TEST_F(WallToCeiling, WorksOnThePlaneSegmentersOutput) {
  PlaneSegmenter segmenter;
  SurfaceMap map;
  int wall_id = -2;
  for (const auto& T : cornerViews()) {
    const auto f = renderFrame(mesh_, T, cam_, 0.0036, 3);
    const PlaneSegmentation seg = segmenter.segment(f.cloud);
    ASSERT_GE(seg.planes.size(), 2u);
    map.integrate(f.cloud, T, seg, std::vector<double>(seg.planes.size(), 0.8), cam_);
    const auto w = map.nearestSurface({0.0, 0.0, 2.0}, 0.03);
    ASSERT_TRUE(w);
    if (wall_id == -2) wall_id = w->plane_id;
    EXPECT_EQ(w->plane_id, wall_id);
  }
  std::vector<double> err;
  for (const SurfaceVoxel& v : map.allSurfaceVoxels())
    if (v.plane_id >= 0)
      err.push_back(angleDeg(v.n_world, mesh_.closestPoint(v.surface_point_world).normal_world));
  ASSERT_GT(err.size(), 2000u);
  EXPECT_LT(quantile(err, 0.5), 1.0);
  EXPECT_LT(quantile(err, 0.95), 3.0);
}

TEST_F(WallToCeiling, AdaptivePixelStrideKeepsEveryVoxelOfANearSurface) {
  // A full-size frame 0.4-0.9 m from the wall: far more pixels than voxels.
  const CameraInfo cam = test::testCamera(848, 480);
  const auto T = lookAt({-0.4, 0.0, 1.7}, {0.0, 0.1, 2.2});
  const auto f = renderFrame(mesh_, T, cam, 0.0036);
  std::vector<int> faces;
  const auto seg = truthSegmentation(f, mesh_, &faces);
  SurfaceMapConfig every_pixel;
  every_pixel.pixel_stride = 1;
  SurfaceMap full(every_pixel), adaptive;
  const auto s_full = full.integrate(f.cloud, T, seg, qualities(faces), cam);
  const auto s_adaptive = adaptive.integrate(f.cloud, T, seg, qualities(faces), cam);
  EXPECT_EQ(s_full.valid_points, s_adaptive.valid_points);
  EXPECT_LT(s_adaptive.inserted_points, s_full.inserted_points / 3);
  const auto a = full.allSurfaceVoxels();
  ASSERT_GT(a.size(), 2000u);
  int kept = 0;
  for (const SurfaceVoxel& v : a) kept += adaptive.surfaceAt(v.center_world).has_value();
  EXPECT_GE(kept, 0.99 * a.size());
  EXPECT_LE(adaptive.statistics().surface_voxels, a.size());
  // A sample stands for stride² pixels, so a voxel at the edge of the minimum point count may
  // come out either way; nothing else differs.
  int extra = 0, same = 0;
  const auto b = adaptive.allSurfaceVoxels();
  for (const SurfaceVoxel& v : b) {
    const auto w = full.surfaceAt(v.center_world);
    if (!w) {
      ++extra;
      continue;
    }
    same += w->plane_id == v.plane_id && (w->n_world - v.n_world).norm() < 1e-6;
  }
  EXPECT_LE(extra, 0.01 * b.size());
  EXPECT_EQ(same, int(b.size()) - extra);
  // Free space is carved from every pixel either way.
  EXPECT_EQ(full.statistics().free_leaves, adaptive.statistics().free_leaves);
}

TEST_F(WallToCeiling, PixelsFarFromTheirPlaneAreNotSnappedOntoIt) {
  // The wall's plane given 8 cm off (a segmenter's bad fit), the ceiling's with its normal
  // flipped away from the sensor: neither may move surfaces or turn normals into the steel.
  const auto T = cornerViews()[2];
  const auto f = renderFrame(mesh_, T, cam_);
  std::vector<int> faces;
  PlaneSegmentation seg = truthSegmentation(f, mesh_, &faces);
  for (size_t i = 0; i < faces.size(); ++i) {
    if (faces[i] == wall_face_) seg.planes[i].d += 0.08;
    if (faces[i] == ceiling_face_) {
      seg.planes[i].normal = -seg.planes[i].normal;
      seg.planes[i].d = -seg.planes[i].d;
    }
  }
  SurfaceMap map;
  map.integrate(f.cloud, T, seg, qualities(faces), cam_);
  int wall = 0, ceiling = 0;
  for (const SurfaceVoxel& v : map.allSurfaceVoxels()) {
    ASSERT_LT(mesh_.distance(v.center_world), map.resolution());
    const SurfacePoint sp = mesh_.closestPoint(v.surface_point_world);
    const int face = mesh_.faceId(sp.solid, sp.face);
    if (face == wall_face_ && v.surface_point_world.z() < 2.4) {
      ++wall;
      EXPECT_EQ(v.plane_id, -1) << "its pixels are not on the plane they were given";
    }
    if (face == ceiling_face_ && v.plane_id >= 0) {
      ++ceiling;
      EXPECT_LT(v.n_world.z(), -0.99) << "the normal faces the camera below the ceiling";
    }
  }
  EXPECT_GT(wall, 500);
  EXPECT_GT(ceiling, 500);
}

TEST(SurfaceMapIntegration, EmptyAndAllNanFramesAreHandled) {
  SurfaceMap map;
  const Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  const IntegrationStats empty = map.integrate(Cloud(), T, PlaneSegmentation{}, {});
  EXPECT_EQ(empty.points, 0);
  EXPECT_EQ(empty.surface_updates, 0);
  Cloud nan_cloud(64, 48);
  for (auto& p : nan_cloud.points) p.x = p.y = p.z = std::numeric_limits<float>::quiet_NaN();
  const IntegrationStats nan = map.integrate(nan_cloud, T, PlaneSegmentation{}, {});
  EXPECT_EQ(nan.valid_points, 0);
  EXPECT_EQ(nan.surface_updates, 0);
  EXPECT_EQ(nan.free_cells, 0);
  const CameraInfo cam = test::testCamera(64, 48);
  EXPECT_EQ(map.integrate(nan_cloud, T, PlaneSegmentation{}, {}, cam).free_cells, 0);
  EXPECT_EQ(map.statistics().surface_voxels, 0u);
  EXPECT_EQ(map.occupancy({0, 0, 1}), SurfaceMap::Occupancy::kUnknown);
  EXPECT_FALSE(map.nearestSurface({0, 0, 1}, 1.0));
  EXPECT_TRUE(map.surfaceVoxels(Eigen::AlignedBox3d(Eigen::Vector3d::Constant(-1),
                                                    Eigen::Vector3d::Constant(1)))
                  .empty());
  EXPECT_EQ(map.statistics().frames, 3);
}

TEST(SurfaceMapIntegration, InputsThatDoNotMatchAreRejected) {
  SurfaceMap map;
  Cloud cloud(8, 8);
  for (auto& p : cloud.points) p = pcl::PointXYZ(0.f, 0.f, 1.f);
  PlaneSegmentation seg;
  seg.labels.assign(10, -1);  // not one per pixel
  EXPECT_THROW(map.integrate(cloud, Eigen::Isometry3d::Identity(), seg, {}), std::invalid_argument);
  seg.labels.assign(64, 3);  // plane 3 of none
  EXPECT_THROW(map.integrate(cloud, Eigen::Isometry3d::Identity(), seg, {}), std::invalid_argument);
  seg.labels.assign(64, -1);
  EXPECT_THROW(map.integrate(cloud, Eigen::Isometry3d::Identity(), seg, {1.5}),
               std::invalid_argument);
  Eigen::Isometry3d bad = Eigen::Isometry3d::Identity();
  bad.translation().x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(map.integrate(cloud, bad, seg, {}), std::invalid_argument);
  SurfaceMapConfig config;
  config.resolution_m = 0.0;
  EXPECT_THROW(SurfaceMap{config}, InputError);
}

}  // namespace
}  // namespace ferroclimb

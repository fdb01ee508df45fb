// SceneMesh against analytic geometry: ray hits (distance, exact normal, face, material), misses,
// closest points, inside and segment tests, the faces() table and condition patches.

#include "ferroclimb/datasets/scene_mesh.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "ferroclimb/datasets/scene.h"

namespace ferroclimb {
namespace {

constexpr double kDegToRad = M_PI / 180.0;

// A rotated box, a rotated cylinder and a wooden box apart from each other, so each can be probed
// alone.
const char* const kProbeScene = R"(format: 1
name: probe
description: one box, one cylinder, one wooden block
solids:
  - name: block
    shape: box
    center: [0.0, 0.0, 0.0]
    size: [2.0, 1.0, 0.5]
    rpy_deg: [10, -20, 30]
    material: stainless
    patches:
      - {center: [0.0, 0.0, 0.25], radius: 0.2, condition: rust}
  - name: pipe
    shape: cylinder
    center: [10.0, 0.0, 0.0]
    radius: 0.5
    length: 3.0
    rpy_deg: [35, 50, -15]
    material: steel
  - name: crate
    shape: box
    center: [0.0, 10.0, 0.0]
    size: [1.0, 1.0, 1.0]
    material: wood
stances:
  start: {base_position: [0.0, 0.0, 2.0], base_rpy_deg: [0, 0, 0]}
)";

// The probe scene with the block's rust patch moved exactly onto its rotated +z face, off the
// face's diagonal.
Scene probeScene() {
  Scene scene = parseScene(kProbeScene, "probe.yaml");
  scene.solids[0].patches[0].center_world =
      scene.solids[0].T_world_solid * Eigen::Vector3d(0.3, 0.1, 0.25);
  return scene;
}

class SceneMeshTest : public ::testing::Test {
 protected:
  SceneMeshTest() : scene_(probeScene()), mesh_(scene_, 96) {}

  const Solid& block() const { return scene_.solids[0]; }
  const Solid& pipe() const { return scene_.solids[1]; }
  // Centre of box face `face` and its outward normal, from the solid's definition.
  std::pair<Eigen::Vector3d, Eigen::Vector3d> boxFace(const Solid& box, int face) const {
    Eigen::Vector3d n_solid = Eigen::Vector3d::Zero();
    n_solid[face / 2] = face % 2 == 0 ? 1.0 : -1.0;
    const Eigen::Vector3d c_solid = n_solid.cwiseProduct(box.size_m / 2.0);
    return {box.T_world_solid * c_solid, box.T_world_solid.linear() * n_solid};
  }
  Eigen::Vector3d pipeAxis() const { return pipe().T_world_solid.linear().col(2); }
  Eigen::Vector3d pipeCentre() const { return pipe().T_world_solid.translation(); }

  Scene scene_;
  SceneMesh mesh_;
};

double angleBetween_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b)) / kDegToRad;
}

TEST_F(SceneMeshTest, RaysHitEachBoxFaceAtTheAnalyticDistanceWithItsNormalAndFace) {
  for (int face = 0; face < 6; ++face) {
    SCOPED_TRACE("face " + std::to_string(face));
    const auto [c_world, n_world] = boxFace(block(), face);
    // Aim off-centre and obliquely so the hit is not on a triangle's diagonal by construction.
    const Eigen::Vector3d target = c_world + 0.07 * n_world.unitOrthogonal();
    const Eigen::Vector3d direction =
        (-n_world + 0.3 * n_world.unitOrthogonal().cross(n_world)).normalized();
    const Eigen::Vector3d origin = target - 1.5 * direction;
    const auto hit = mesh_.castRay(origin, direction * 4.0, 10.0);  // direction need not be unit
    ASSERT_TRUE(hit.has_value());
    EXPECT_NEAR(hit->distance_m, 1.5, 1e-9);
    EXPECT_LT((hit->surface.point_world - target).norm(), 1e-9);
    EXPECT_LT(angleBetween_deg(hit->surface.normal_world, n_world), 1e-6);
    EXPECT_EQ(hit->surface.solid, 0);
    EXPECT_EQ(hit->surface.face, face);
    EXPECT_EQ(hit->surface.material, Material::kStainless);
  }
}

TEST_F(SceneMeshTest, RaysMissWhereNothingIs) {
  const auto [c_world, n_world] = boxFace(block(), 4);
  EXPECT_FALSE(mesh_.castRay(c_world + n_world, n_world, 100.0)) << "pointing away";
  EXPECT_FALSE(mesh_.castRay(c_world + n_world, -n_world, 0.99)) << "face beyond the range";
  EXPECT_TRUE(mesh_.castRay(c_world + n_world, -n_world, 1.01)) << "face just within the range";
  // Parallel to the face, 1 mm above it: passes over the block.
  const Eigen::Vector3d along = n_world.unitOrthogonal();
  EXPECT_FALSE(mesh_.castRay(c_world + 1e-3 * n_world - 5.0 * along, along, 8.0));
  // Beside the whole structure.
  EXPECT_FALSE(mesh_.castRay(Eigen::Vector3d(-5, -5, 5), Eigen::Vector3d(0, 0, 1), 100.0));
  EXPECT_FALSE(mesh_.castRay(Eigen::Vector3d(5, 5, 5), Eigen::Vector3d::Zero(), 100.0))
      << "a zero direction is no ray";
}

TEST_F(SceneMeshTest, RayFromInsideHitsTheFaceItLeavesThroughWithTheOutwardNormal) {
  const Eigen::Matrix3d R_world_block = block().T_world_solid.linear();
  const auto hit = mesh_.castRay(block().T_world_solid.translation(), R_world_block.col(0), 10.0);
  ASSERT_TRUE(hit.has_value());
  EXPECT_NEAR(hit->distance_m, 1.0, 1e-9);
  EXPECT_EQ(hit->surface.face, 0);
  EXPECT_LT(angleBetween_deg(hit->surface.normal_world, R_world_block.col(0)), 1e-6)
      << "normals point out of the steel even when seen from inside";
}

TEST_F(SceneMeshTest, RayFromASurfaceDoesNotHitThatSurfaceAgain) {
  const auto [c_world, n_world] = boxFace(block(), 2);
  EXPECT_FALSE(mesh_.castRay(c_world, n_world, 5.0));
  const auto through = mesh_.castRay(c_world, -n_world, 5.0);
  ASSERT_TRUE(through.has_value());
  EXPECT_EQ(through->surface.face, 3);
  EXPECT_NEAR(through->distance_m, 1.0, 1e-9);
}

TEST_F(SceneMeshTest, CylinderSideHitsAreOnTheTrueCylinderWithARadialNormal) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  const Eigen::Vector3d axis = pipeAxis();
  int hits = 0;
  for (int i = 0; i < 2000; ++i) {
    // From a random point 2 m off the axis towards a random point near the axis: hits the side (or
    // a cap).
    Eigen::Vector3d radial = Eigen::Vector3d(unit(rng), unit(rng), unit(rng));
    radial -= axis * axis.dot(radial);
    if (radial.norm() < 1e-3) continue;
    radial.normalize();
    const Eigen::Vector3d origin = pipeCentre() + axis * 1.2 * unit(rng) + 2.0 * radial;
    const Eigen::Vector3d target = pipeCentre() + axis * 1.2 * unit(rng) +
                                   0.2 * Eigen::Vector3d(unit(rng), unit(rng), unit(rng));
    const auto hit = mesh_.castRay(origin, target - origin, 10.0);
    ASSERT_TRUE(hit.has_value());
    EXPECT_EQ(hit->surface.solid, 1);
    if (hit->surface.face != 0) continue;
    ++hits;
    const Eigen::Vector3d p_rel = hit->surface.point_world - pipeCentre();
    const Eigen::Vector3d p_radial = p_rel - axis * axis.dot(p_rel);
    EXPECT_NEAR(p_radial.norm(), 0.5, 1e-9) << "on the true cylinder, not on a facet";
    EXPECT_LT(angleBetween_deg(hit->surface.normal_world, p_radial.normalized()), 0.1);
    EXPECT_NEAR((hit->surface.point_world - origin).norm(), hit->distance_m, 1e-9);
  }
  EXPECT_GT(hits, 1500);
}

TEST_F(SceneMeshTest, CylinderPerpendicularAndAxialRaysHitAtAnalyticDistances) {
  const Eigen::Vector3d axis = pipeAxis();
  const Eigen::Vector3d radial = axis.unitOrthogonal();
  const auto side = mesh_.castRay(pipeCentre() + 3.0 * radial, -radial, 10.0);
  ASSERT_TRUE(side.has_value());
  EXPECT_NEAR(side->distance_m, 2.5, 1e-9);
  EXPECT_EQ(side->surface.face, 0);
  const auto cap = mesh_.castRay(pipeCentre() + 0.2 * radial + 4.0 * axis, -axis, 10.0);
  ASSERT_TRUE(cap.has_value());
  EXPECT_NEAR(cap->distance_m, 2.5, 1e-9);
  EXPECT_EQ(cap->surface.face, 1);
  EXPECT_LT(angleBetween_deg(cap->surface.normal_world, axis), 1e-6);
  const auto bottom = mesh_.castRay(pipeCentre() - 4.0 * axis, axis, 10.0);
  ASSERT_TRUE(bottom.has_value());
  EXPECT_EQ(bottom->surface.face, 2);
  EXPECT_LT(angleBetween_deg(bottom->surface.normal_world, -axis), 1e-6);
  EXPECT_EQ(bottom->surface.material, Material::kSteel);
}

TEST_F(SceneMeshTest, EveryRayHitLiesOnTheSurface) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  int hits = 0;
  for (int i = 0; i < 5000; ++i) {
    const Eigen::Vector3d origin(unit(rng) * 12.0, unit(rng) * 12.0, unit(rng) * 3.0);
    const Eigen::Vector3d direction(unit(rng), unit(rng), unit(rng));
    const auto hit = mesh_.castRay(origin, direction, 30.0);
    if (!hit) continue;
    ++hits;
    EXPECT_LT(mesh_.distance(hit->surface.point_world), 1e-6);
    EXPECT_EQ(mesh_.closestPoint(hit->surface.point_world).solid, hit->surface.solid);
    EXPECT_FALSE(mesh_.segmentIntersects(
        origin, origin + direction.normalized() * (hit->distance_m * 0.999)))
        << "nothing lies in front of the first hit ";
  }
  EXPECT_GT(hits, 50);
}

TEST_F(SceneMeshTest, ClosestPointAndDistanceMatchTheAnalyticBox) {
  const Eigen::Isometry3d& T_world_block = block().T_world_solid;
  const auto check = [&](const Eigen::Vector3d& p_block, const Eigen::Vector3d& expected_block,
                         int face) {
    const Eigen::Vector3d p_world = T_world_block * p_block;
    const SurfacePoint closest = mesh_.closestPoint(p_world);
    EXPECT_LT((closest.point_world - T_world_block * expected_block).norm(), 1e-9)
        << p_block.transpose();
    EXPECT_NEAR(mesh_.distance(p_world), (p_block - expected_block).norm(), 1e-9)
        << p_block.transpose();
    EXPECT_EQ(closest.solid, 0);
    EXPECT_EQ(closest.face, face) << p_block.transpose();
  };
  check({1.3, 0.1, 0.05}, {1.0, 0.1, 0.05}, 0);     // off the +x face
  check({0.2, -0.9, 0.0}, {0.2, -0.5, 0.0}, 3);     // off the -y face
  check({1.3, 0.75, 0.0}, {1.0, 0.5, 0.0}, 0);      // off an edge: distance hypot(0.3, 0.25)
  check({-1.2, 0.7, -0.6}, {-1.0, 0.5, -0.25}, 5);  // off a corner, farthest along -z
  check({0.3, 0.1, 0.2}, {0.3, 0.1, 0.25}, 4);      // inside, nearest the +z face
  check({-0.9, 0.0, 0.0}, {-1.0, 0.0, 0.0}, 1);     // inside, nearest the -x face
  const SurfacePoint on_face = mesh_.closestPoint(T_world_block * Eigen::Vector3d(1.3, 0.1, 0.05));
  EXPECT_LT(angleBetween_deg(on_face.normal_world, T_world_block.linear().col(0)), 1e-6);
  EXPECT_EQ(on_face.material, Material::kStainless);
}

TEST_F(SceneMeshTest, ClosestPointAndDistanceMatchTheAnalyticCylinder) {
  const Eigen::Vector3d axis = pipeAxis();
  const Eigen::Vector3d radial = axis.unitOrthogonal();
  const Eigen::Vector3d c = pipeCentre();
  // Outside beside the side, beyond a cap, beyond the rim, and inside.
  EXPECT_NEAR(mesh_.distance(c + 0.4 * axis + 1.5 * radial), 1.0, 1e-9);
  EXPECT_EQ(mesh_.closestPoint(c + 0.4 * axis + 1.5 * radial).face, 0);
  EXPECT_NEAR(mesh_.distance(c + 2.0 * axis + 0.3 * radial), 0.5, 1e-9);
  EXPECT_EQ(mesh_.closestPoint(c + 2.0 * axis + 0.3 * radial).face, 1);
  EXPECT_NEAR(mesh_.distance(c - 1.9 * axis + 0.8 * radial), std::hypot(0.4, 0.3), 1e-9);
  EXPECT_NEAR(mesh_.distance(c + 0.2 * axis + 0.45 * radial), 0.05, 1e-9);
  const SurfacePoint inside = mesh_.closestPoint(c + 0.2 * axis + 0.45 * radial);
  EXPECT_EQ(inside.face, 0);
  EXPECT_LT((inside.point_world - (c + 0.2 * axis + 0.5 * radial)).norm(), 1e-9);
  EXPECT_LT(angleBetween_deg(inside.normal_world, radial), 1e-6);
  EXPECT_EQ(mesh_.closestPoint(c - 1.4 * axis).face, 2);
}

TEST_F(SceneMeshTest, InsideIsTrueOnlyWithinASolid) {
  const Eigen::Isometry3d& T_world_block = block().T_world_solid;
  EXPECT_TRUE(mesh_.inside(T_world_block * Eigen::Vector3d(0.99, 0.49, 0.24)));
  EXPECT_FALSE(mesh_.inside(T_world_block * Eigen::Vector3d(1.01, 0.0, 0.0)));
  EXPECT_FALSE(mesh_.inside(T_world_block * Eigen::Vector3d(0.0, 0.0, 0.26)));
  const Eigen::Vector3d axis = pipeAxis();
  const Eigen::Vector3d radial = axis.unitOrthogonal();
  EXPECT_TRUE(mesh_.inside(pipeCentre() + 1.49 * axis + 0.49 * radial));
  EXPECT_FALSE(mesh_.inside(pipeCentre() + 1.51 * axis));
  EXPECT_FALSE(mesh_.inside(pipeCentre() + 0.51 * radial));
  // Inside the pipe's bounding box but outside its round side.
  EXPECT_FALSE(mesh_.inside(pipeCentre() + 0.45 * (radial + axis.cross(radial))));
  EXPECT_TRUE(mesh_.inside(Eigen::Vector3d(0.0, 10.0, 0.0)));
  EXPECT_FALSE(mesh_.inside(Eigen::Vector3d(0.0, 5.0, 0.0)));
}

TEST_F(SceneMeshTest, SegmentIntersectsOnlyWhenItCrossesTheSurface) {
  const auto [c_world, n_world] = boxFace(block(), 4);
  EXPECT_TRUE(mesh_.segmentIntersects(c_world + 0.1 * n_world, c_world - 0.1 * n_world));
  EXPECT_FALSE(mesh_.segmentIntersects(c_world + 0.3 * n_world, c_world + 0.01 * n_world))
      << "stops short";
  const Eigen::Vector3d centre = block().T_world_solid.translation();
  EXPECT_FALSE(mesh_.segmentIntersects(centre, centre + 0.1 * n_world)) << "wholly inside";
  EXPECT_TRUE(mesh_.segmentIntersects(Eigen::Vector3d(-3, 10, 0), Eigen::Vector3d(3, 10, 0)))
      << "straight through the crate";
  EXPECT_TRUE(mesh_.segmentIntersects(pipeCentre() + Eigen::Vector3d(0, 0, 2), pipeCentre()));
  EXPECT_FALSE(mesh_.segmentIntersects(Eigen::Vector3d(5, 5, 0), Eigen::Vector3d(5, -5, 0)));
  EXPECT_FALSE(mesh_.segmentIntersects(centre, centre)) << "a point is no segment";
}

TEST_F(SceneMeshTest, FacesTableDescribesEveryFaceInSolidFaceOrder) {
  const auto& faces = mesh_.faces();
  ASSERT_EQ(faces.size(), 6u + 3u + 6u);
  for (int id = 0; id < static_cast<int>(faces.size()); ++id) {
    EXPECT_EQ(mesh_.faceId(faces[id].solid, faces[id].face), id);
  }
  for (int face = 0; face < 6; ++face) {
    SCOPED_TRACE("block face " + std::to_string(face));
    const SceneFace& f = faces[mesh_.faceId(0, face)];
    const auto [c_world, n_world] = boxFace(block(), face);
    EXPECT_TRUE(f.planar);
    EXPECT_NEAR(f.normal_world.dot(c_world) + f.d, 0.0, 1e-12)
        << "the plane contains the face centre";
    EXPECT_LT(angleBetween_deg(f.normal_world, n_world), 1e-6);
    const Eigen::Vector3d s = block().size_m;
    const double expected_area = face < 2   ? s.y() * s.z()
                                 : face < 4 ? s.x() * s.z()
                                            : s.x() * s.y();
    EXPECT_NEAR(f.area_m2, expected_area, 1e-12);
  }
  const SceneFace& side = faces[mesh_.faceId(1, 0)];
  EXPECT_FALSE(side.planar);
  EXPECT_DOUBLE_EQ(side.radius_m, 0.5);
  EXPECT_LT(angleBetween_deg(side.axis_world, pipeAxis()), 1e-6);
  EXPECT_LT((side.axis_point_world - pipeCentre()).cross(pipeAxis()).norm(), 1e-12);
  EXPECT_NEAR(side.area_m2, 2 * M_PI * 0.5 * 3.0, 1e-12);
  for (int cap : {1, 2}) {
    const SceneFace& f = faces[mesh_.faceId(1, cap)];
    const Eigen::Vector3d n = pipeAxis() * (cap == 1 ? 1.0 : -1.0);
    EXPECT_TRUE(f.planar);
    EXPECT_NEAR(f.normal_world.dot(pipeCentre() + 1.5 * n) + f.d, 0.0, 1e-12);
    EXPECT_NEAR(f.area_m2, M_PI * 0.25, 1e-12);
  }
  EXPECT_THROW(mesh_.faceId(1, 3), std::out_of_range);
  EXPECT_THROW(mesh_.faceId(3, 0), std::out_of_range);
}

TEST_F(SceneMeshTest, MeshTrianglesAreWoundOutwardsAndLabelledWithTheirFace) {
  EXPECT_EQ(mesh_.triangles().size(), 12u + 4u * 96u + 12u);
  ASSERT_EQ(mesh_.triangleFaceIds().size(), mesh_.triangles().size());
  for (size_t i = 0; i < mesh_.triangles().size(); ++i) {
    const Eigen::Vector3i& t = mesh_.triangles()[i];
    const Eigen::Vector3d a = mesh_.vertices()[t[0]];
    const Eigen::Vector3d b = mesh_.vertices()[t[1]];
    const Eigen::Vector3d c = mesh_.vertices()[t[2]];
    const Eigen::Vector3d n_triangle = (b - a).cross(c - a).normalized();
    const Eigen::Vector3d centroid = (a + b + c) / 3.0;
    const SceneFace& face = mesh_.faces()[mesh_.triangleFaceIds()[i]];
    const Eigen::Vector3d n_face =
        face.planar ? face.normal_world : mesh_.closestPoint(centroid).normal_world;
    EXPECT_LT(angleBetween_deg(n_triangle, n_face), face.planar ? 1e-6 : 2.0) << "triangle " << i;
  }
}

TEST_F(SceneMeshTest, ConditionPatchCoversItsDiscOnly) {
  const ConditionPatch& patch = block().patches.front();
  const auto [c_world, n_world] = boxFace(block(), 4);
  const SurfacePoint at_centre = mesh_.closestPoint(patch.center_world + 0.05 * n_world);
  ASSERT_TRUE(at_centre.condition.has_value());
  EXPECT_EQ(*at_centre.condition, Condition::kRust);
  const Eigen::Vector3d along = block().T_world_solid.linear().col(0);
  const auto hit_inside = mesh_.castRay(patch.center_world + 0.19 * along + n_world, -n_world, 2.0);
  ASSERT_TRUE(hit_inside.has_value());
  EXPECT_TRUE(hit_inside->surface.condition.has_value());
  const auto hit_outside =
      mesh_.castRay(patch.center_world + 0.21 * along + n_world, -n_world, 2.0);
  ASSERT_TRUE(hit_outside.has_value());
  EXPECT_FALSE(hit_outside->surface.condition.has_value());
  EXPECT_FALSE(mesh_.closestPoint(Eigen::Vector3d(0.0, 10.0, 0.6)).condition.has_value())
      << "another solid's surface";
}

TEST_F(SceneMeshTest, MovedMeshStillCastsRays) {
  SceneMesh moved(std::move(mesh_));
  const auto [c_world, n_world] = boxFace(block(), 4);
  const auto hit = moved.castRay(c_world + n_world, -n_world, 2.0);
  ASSERT_TRUE(hit.has_value());
  EXPECT_NEAR(hit->distance_m, 1.0, 1e-9);
  EXPECT_EQ(moved.scene().name, "probe");
}

TEST(SceneMeshFaceCount, MatchesTheNumbering) {
  EXPECT_EQ(faceCount(SolidShape::kBox), 6);
  EXPECT_EQ(faceCount(SolidShape::kCylinder), 3);
}

}  // namespace
}  // namespace ferroclimb

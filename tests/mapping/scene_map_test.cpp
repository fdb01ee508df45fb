// SurfaceMap::fromScene and the planner's queries on it: every face covered with its exact normal,
// id and adhesion quality; free space outside the solids; queries equal to brute force.

#include <gtest/gtest.h>

#include <filesystem>
#include <random>
#include <set>

#include "ferroclimb/mapping/surface_map.h"
#include "mapping/mapping_test_support.h"

namespace ferroclimb {
namespace {

/// Points on every face of a solid, away from its edges: (point, normal, face).
std::vector<std::tuple<Eigen::Vector3d, Eigen::Vector3d, int>> facePoints(const Solid& s, int n) {
  std::vector<std::tuple<Eigen::Vector3d, Eigen::Vector3d, int>> out;
  const Eigen::Isometry3d& T = s.T_world_solid;
  if (s.shape == SolidShape::kBox) {
    const Eigen::Vector3d h = 0.5 * s.size_m;
    for (int face = 0; face < 6; ++face) {
      const int k = face / 2, a = (k + 1) % 3, b = (k + 2) % 3;
      const double sign = face % 2 == 0 ? 1.0 : -1.0;
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
          Eigen::Vector3d p;
          p[k] = sign * h[k];
          p[a] = -h[a] + 2 * h[a] * (i + 0.5) / n;
          p[b] = -h[b] + 2 * h[b] * (j + 0.5) / n;
          out.emplace_back(T * p, T.linear().col(k) * sign, face);
        }
    }
    return out;
  }
  for (int i = 0; i < 4 * n; ++i)
    for (int j = 0; j < n; ++j) {
      const double phi = 2 * M_PI * i / (4 * n);
      const Eigen::Vector3d radial(std::cos(phi), std::sin(phi), 0);
      const Eigen::Vector3d p =
          s.radius_m * radial + Eigen::Vector3d(0, 0, s.length_m * ((j + 0.5) / n - 0.5));
      out.emplace_back(T * p, T.linear() * radial, 0);
    }
  for (int cap = 1; cap <= 2; ++cap)
    for (int i = 0; i < n; ++i) {
      const double r = s.radius_m * (i + 0.5) / n, phi = 1.3 * i;
      const double z = (cap == 1 ? 0.5 : -0.5) * s.length_m;
      out.emplace_back(T * Eigen::Vector3d(r * std::cos(phi), r * std::sin(phi), z),
                       T.linear().col(2) * (cap == 1 ? 1.0 : -1.0), cap);
    }
  return out;
}

bool insideAnother(const Scene& scene, const Eigen::Vector3d& p) {
  for (const Solid& s : scene.solids) {
    const Eigen::Vector3d q = s.T_world_solid.inverse() * p;
    if (s.shape == SolidShape::kBox) {
      if ((q.cwiseAbs() - 0.5 * s.size_m).maxCoeff() < 0) return true;
    } else if (q.head<2>().norm() < s.radius_m && std::abs(q.z()) < 0.5 * s.length_m) {
      return true;
    }
  }
  return false;
}

const Condition* conditionAt(const Solid& s, const Eigen::Vector3d& p, double margin,
                             bool* near_edge) {
  *near_edge = false;
  const Condition* c = nullptr;
  for (const ConditionPatch& patch : s.patches) {
    const double d = (p - patch.center_world).norm();
    if (std::abs(d - patch.radius_m) < margin) *near_edge = true;
    if (d <= patch.radius_m && !c) c = &patch.condition;
  }
  return c;
}

/// True if the disc of `radius` about p on its tangent plane reaches the surface of another solid.
bool nearOtherSolid(const SceneMesh& mesh, int solid, const Eigen::Vector3d& p,
                    const Eigen::Vector3d& n, double radius) {
  const Eigen::Vector3d t1 = n.unitOrthogonal(), t2 = n.cross(t1);
  for (int ring = 1; ring <= 4; ++ring)
    for (int k = 0; k < 16; ++k) {
      const double a = 2 * M_PI * k / 16, r = radius * ring / 4;
      const Eigen::Vector3d x = p + r * (std::cos(a) * t1 + std::sin(a) * t2);
      const SurfacePoint sp = mesh.closestPoint(x);
      if (sp.solid != solid && (sp.point_world - x).norm() < 0.01) return true;
    }
  return false;
}

/// The lowest adhesion factor of the true surface under a pad of `radius` at p (normal n): every
/// point of the disc, 3 mm apart, that lies on a face within 30° of n.
double trueLowestUnderPad(const SceneMesh& mesh, const AdhesionModel& adhesion,
                          const Eigen::Vector3d& p, const Eigen::Vector3d& n, double radius) {
  const Eigen::Vector3d t1 = n.unitOrthogonal(), t2 = n.cross(t1);
  double lowest = 1.0;
  const int steps = static_cast<int>(std::ceil(radius / 0.003));
  for (int i = -steps; i <= steps; ++i)
    for (int j = -steps; j <= steps; ++j) {
      const Eigen::Vector2d d(radius * i / steps, radius * j / steps);
      if (d.norm() > radius) continue;
      const Eigen::Vector3d x = p + d.x() * t1 + d.y() * t2;
      const SurfacePoint sp = mesh.closestPoint(x);
      if ((sp.point_world - x).norm() > 0.003 || sp.normal_world.dot(n) < std::cos(M_PI / 6))
        continue;
      const Condition* c = sp.condition ? &*sp.condition : nullptr;
      lowest = std::min(lowest, adhesion.factor(sp.material, c));
    }
  return lowest;
}

// The planner must never assume more adhesion than the magnet gets: wherever a foot stands in a
// voxel, the voxel's quality is at most the lowest true quality under the whole pad (rust,
// crack and paint patches of rusty_patches, the wood beside the steel of non_steel_gap), and
// where the pad is on one surface only it is that surface's.
TEST(SurfaceMapFromScene, AVoxelNeverRatesAFootAboveTheLowestQualityUnderItsPad) {
  const AdhesionModel& adhesion = test::robot().adhesion();
  const double pad = test::robot().magnet().pad_radius_m;
  EXPECT_DOUBLE_EQ(adhesion.pad_radius_m, pad);
  EXPECT_GT(pad, 0.01);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (const std::string name : {"rusty_patches", "non_steel_gap"}) {
    const SceneMesh mesh(loadScene(test::sceneFile(name)));
    const SurfaceMap map = SurfaceMap::fromScene(mesh, adhesion);
    const Scene& scene = mesh.scene();
    int checked = 0, derated = 0, at_boundaries = 0;
    for (size_t s = 0; s < scene.solids.size(); ++s) {
      const Solid& solid = scene.solids[s];
      if (adhesion.factor(solid.material) == 0.0) continue;
      // Points around every patch, within two pad radii of its edge, and on the whole solid.
      std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> points;
      for (const auto& [p, n, f] : facePoints(solid, 12)) points.emplace_back(p, n);
      // Points within two pad radii of a patch's edge or of another solid.
      for (const auto& [p, n, f] : facePoints(solid, 400)) {
        if (u(rng) > 0.03) continue;
        bool near = nearOtherSolid(mesh, static_cast<int>(s), p, n, 2 * pad);
        for (const ConditionPatch& patch : solid.patches)
          near = near || std::abs((p - patch.center_world).norm() - patch.radius_m) < 2 * pad;
        if (near) points.emplace_back(p, n);
      }
      for (const auto& [p, n] : points) {
        if (insideAnother(scene, p + 0.01 * n)) continue;
        const auto v = map.surfaceAt(p);
        if (!v || v->n_world.dot(n) < 0.99) continue;  // edges: the voxel holds another face
        const double truth = trueLowestUnderPad(mesh, adhesion, p, n, pad);
        ++checked;
        EXPECT_LE(v->quality, truth + 1e-6) << name << " " << solid.name << " at " << p.transpose();
        const Condition* c = nullptr;
        bool near_edge = false;
        c = conditionAt(solid, p, 0.0, &near_edge);
        if (v->quality < adhesion.factor(solid.material, c) - 1e-6) ++derated;
        if (truth < adhesion.factor(solid.material, c) - 1e-6) ++at_boundaries;
      }
    }
    EXPECT_GT(checked, 500) << name;
    // The pad's reach shows: feet beside a patch or the wood are derated.
    EXPECT_GT(at_boundaries, 50) << name;
    EXPECT_GE(derated, at_boundaries) << name;
  }
  // Rated by the samples inside the voxel alone (no pad), feet at the edges of rusty_patches'
  // patches are rated above what their pad gets.
  AdhesionModel point_feet = adhesion;
  point_feet.pad_radius_m = 0.0;
  const SceneMesh mesh(loadScene(test::sceneFile("rusty_patches")));
  const SurfaceMap map = SurfaceMap::fromScene(mesh, point_feet);
  int above = 0;
  for (const Solid& solid : mesh.scene().solids)
    for (const auto& [p, n, f] : facePoints(solid, 400))
      for (const ConditionPatch& patch : solid.patches)
        if (std::abs((p - patch.center_world).norm() - patch.radius_m - 0.9 * pad) < 0.002 &&
            u(rng) < 0.1) {
          const auto v = map.surfaceAt(p);
          if (v && v->quality > trueLowestUnderPad(mesh, adhesion, p, n, pad) + 1e-6) ++above;
        }
  EXPECT_GT(above, 5);
}

TEST(SurfaceMapFromScene, CoversEverySteelFaceOfEveryStoredSceneWithItsNormalIdAndQuality) {
  const AdhesionModel& adhesion = test::robot().adhesion();
  int scenes = 0;
  for (const auto& file : listSceneFiles(FERROCLIMB_SOURCE_DIR "/datasets/scenes")) {
    ++scenes;
    const SceneMesh mesh(loadScene(file));
    const Scene& scene = mesh.scene();
    const double res = 0.04;  // all scenes; the 2 cm default is tested below
    const SurfaceMap map = SurfaceMap::fromScene(mesh, adhesion, res);
    int steel_faces = 0, steel_faces_covered = 0;
    for (size_t s = 0; s < scene.solids.size(); ++s) {
      const Solid& solid = scene.solids[s];
      for (int face = 0; face < faceCount(solid.shape); ++face) {
        int visible = 0, covered = 0, owned = 0;
        for (const auto& [p, n, f] : facePoints(solid, 6)) {
          if (f != face || insideAnother(scene, p + 0.01 * n)) continue;
          ++visible;
          // A surface voxel within one voxel (a curved face only clips some voxels' corners).
          if (!map.nearestSurface(p, res)) continue;
          ++covered;
          const auto v = map.surfaceAt(p);
          if (!v) continue;
          // Voxels on an edge or a junction hold two faces and carry the majority's id.
          if (v->plane_id != mesh.faceId(static_cast<int>(s), face)) continue;
          ++owned;
          EXPECT_LT((v->n_world - n).norm(), solid.shape == SolidShape::kBox ? 1e-6 : 0.05)
              << scene.name << " " << solid.name << " face " << face;
          // A voxel holds the lowest quality under a pad anywhere in it (the pad test below):
          // away from patch edges and other solids by the pad's radius and a voxel it is the
          // face's own.
          const double margin = test::robot().magnet().pad_radius_m + 2.0 * res;
          bool near_edge = false;
          const Condition* c = conditionAt(solid, p, margin, &near_edge);
          near_edge = near_edge || nearOtherSolid(mesh, static_cast<int>(s), p, n, margin);
          if (!near_edge)
            EXPECT_NEAR(v->quality, adhesion.factor(solid.material, c), 1e-6)
                << scene.name << " " << solid.name << " face " << face;
        }
        // Faces wider than a few voxels own most of their voxels (edges and junctions with other
        // solids share theirs); of a plate thinner than two voxels only the face on the robot's
        // side does.
        const bool wide = solid.shape == SolidShape::kCylinder || [&] {
          const int k = face / 2;
          const Eigen::Vector3d n = solid.T_world_solid.linear().col(k) * (face % 2 ? -1 : 1);
          const Eigen::Vector3d c = solid.T_world_solid.translation();
          const bool robot_side = n.dot(scene.stances.front().base_position_world - c) > 0.0;
          return solid.size_m[(k + 1) % 3] >= 4 * res && solid.size_m[(k + 2) % 3] >= 4 * res &&
                 (solid.size_m[k] >= 2 * res || robot_side);
        }();
        if (wide && visible > 0)
          EXPECT_GE(owned, 0.8 * visible) << scene.name << " " << solid.name << " face " << face;
        if (visible == 0) continue;  // covered by other solids
        EXPECT_EQ(covered, visible) << scene.name << " " << solid.name << " face " << face;
        if (solid.material == Material::kSteel) {
          ++steel_faces;
          if (covered == visible) ++steel_faces_covered;
        }
      }
    }
    EXPECT_GT(steel_faces, 0) << scene.name;
    EXPECT_EQ(steel_faces_covered, steel_faces) << scene.name;
  }
  EXPECT_EQ(scenes, 13);
}

TEST(SurfaceMapFromScene, QualityFollowsMaterialsAndConditionPatches) {
  const AdhesionModel& adhesion = test::robot().adhesion();
  const SceneMesh rusty(loadScene(test::sceneFile("rusty_patches")));
  const SurfaceMap map = SurfaceMap::fromScene(rusty, adhesion);
  EXPECT_DOUBLE_EQ(map.resolution(), 0.02);
  const Condition rust = Condition::kRust;
  EXPECT_NEAR(map.nearestSurface({0.0, 0.0, 1.5}, 0.02)->quality,
              adhesion.factor(Material::kSteel, &rust), 1e-6);
  EXPECT_NEAR(map.nearestSurface({0.0, -0.4, 1.0}, 0.02)->quality, 1.0, 1e-6);
  EXPECT_NEAR(map.nearestSurface({-1.0, 0.0, 0.0}, 0.02)->quality, 0.0, 1e-6);  // concrete floor
  const SceneMesh gap(loadScene(test::sceneFile("non_steel_gap")));
  const SurfaceMap gap_map = SurfaceMap::fromScene(gap, adhesion);
  const auto wood = gap_map.nearestSurface({0.0, 0.0, 1.66}, 0.02);
  const auto steel = gap_map.nearestSurface({0.0, 0.0, 1.3}, 0.02);
  ASSERT_TRUE(wood && steel);
  EXPECT_EQ(wood->quality, 0.0);
  EXPECT_EQ(steel->quality, 1.0);
  EXPECT_NE(wood->plane_id, steel->plane_id) << "coplanar plates are separate surfaces";
  EXPECT_EQ(wood->plane_id, gap.faceId(1, 1));
  EXPECT_EQ(steel->plane_id, gap.faceId(0, 1));
}

/// A 0.5 m steel cube on a thin plate with a post through it, for interior, free space and holes.
Scene blockScene() {
  Scene scene;
  scene.name = "block";
  auto box = [](const std::string& name, const Eigen::Vector3d& c, const Eigen::Vector3d& size) {
    Solid s;
    s.name = name;
    s.shape = SolidShape::kBox;
    s.T_world_solid.translation() = c;
    s.size_m = size;
    return s;
  };
  scene.solids.push_back(box("cube", {0.0, 0.0, 0.25}, {0.5, 0.5, 0.5}));
  scene.solids.push_back(box("plate", {1.5, 0.0, 0.0}, {1.0, 1.0, 0.02}));
  scene.solids.push_back(box("post", {1.5, 0.0, 0.3}, {0.2, 0.2, 0.8}));
  SceneStance start;
  start.name = "start";
  scene.stances.push_back(start);
  return scene;
}

TEST(SurfaceMapFromScene, FreeSpaceLiesOutsideTheSolidsAndTheirInsidesStayUnknown) {
  const SceneMesh mesh(blockScene());
  const SurfaceMap map = SurfaceMap::fromScene(mesh, test::robot().adhesion(), 0.02, 0.3);
  using Occ = SurfaceMap::Occupancy;
  EXPECT_EQ(map.occupancy({0.0, 0.0, 0.25}), Occ::kUnknown);  // inside the cube
  EXPECT_EQ(map.occupancy({0.0, 0.0, 0.505}), Occ::kOccupied);
  EXPECT_EQ(map.occupancy({0.0, 0.0, 0.56}), Occ::kFree);
  EXPECT_EQ(map.occupancy({-0.29, 0.0, 0.25}), Occ::kFree);  // one voxel off the side
  EXPECT_EQ(map.occupancy({0.0, 0.0, 1.5}), Occ::kUnknown);  // beyond the free margin
  // Leg and body checks with unknown space as occupied.
  EXPECT_TRUE(map.segmentFree({-0.4, 0.0, 0.6}, {0.4, 0.2, 0.6}));
  EXPECT_FALSE(map.segmentFree({-0.4, 0.0, 0.3}, {0.4, 0.0, 0.3}));
  EXPECT_FALSE(map.segmentFree({0.0, 0.0, 0.26}, {0.0, 0.0, 0.24})) << "inside: unknown";
  EXPECT_TRUE(map.segmentFree({0.0, 0.0, 0.26}, {0.0, 0.0, 0.24}, UnknownSpace::kFree));
  Eigen::Isometry3d body = Eigen::Isometry3d::Identity();
  body.translation() = Eigen::Vector3d(0.0, 0.0, 0.62);
  EXPECT_TRUE(map.boxFree(body, {0.4, 0.3, 0.15}));
  body.translation().z() = 0.54;
  EXPECT_FALSE(map.boxFree(body, {0.4, 0.3, 0.15}, UnknownSpace::kFree));
  body.linear() = Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitX()).toRotationMatrix();
  body.translation() = Eigen::Vector3d(0.0, 0.0, 0.6);
  EXPECT_FALSE(map.boxFree(body, {0.4, 0.3, 0.1}, UnknownSpace::kFree)) << "tilted into the top";
  body.translation().z() = 0.7;
  EXPECT_TRUE(map.boxFree(body, {0.4, 0.3, 0.1}));
}

TEST(SurfaceMapFromScene, PatchesHaveTheFacesOutlinesAndHoles) {
  const AdhesionModel& adhesion = test::robot().adhesion();
  {
    const SceneMesh mesh(loadScene(test::sceneFile("wall_to_ceiling")));
    const SurfaceMap map = SurfaceMap::fromScene(mesh, adhesion);
    const auto patches = map.extractPatches();
    const SurfacePatch* wall = nullptr;
    const SurfacePatch* ceiling = nullptr;
    for (const SurfacePatch& p : patches) {
      if (p.plane_id == mesh.faceId(0, 1)) wall = &p;
      if (p.plane_id == mesh.faceId(1, 5)) ceiling = &p;
    }
    ASSERT_TRUE(wall && ceiling);
    EXPECT_LT((wall->n_world - Eigen::Vector3d(-1, 0, 0)).norm(), 1e-9);
    EXPECT_NEAR(wall->d, 0.0, 1e-6);
    EXPECT_NEAR(wall->area_m2, 3.0 * 2.5, 0.03 * 7.5);
    EXPECT_NEAR(ceiling->area_m2, 3.0 * 3.0, 0.03 * 9.0);  // x -3..0: its x 0..0.02 is on the wall
    EXPECT_NEAR(wall->mean_quality, 1.0, 1e-9);
    EXPECT_TRUE(wall->holes_world.empty());
    Eigen::AlignedBox3d box;
    for (const Eigen::Vector3d& p : wall->boundary_world) {
      EXPECT_NEAR(p.x(), 0.0, 1e-6);
      box.extend(p);
    }
    EXPECT_GE(wall->boundary_world.size(), 4u);
    EXPECT_LE(wall->boundary_world.size(), 12u);
    EXPECT_NEAR(box.min().y(), -1.5, 0.02);
    EXPECT_NEAR(box.max().y(), 1.5, 0.02);
    EXPECT_NEAR(box.min().z(), 0.0, 0.02);
    EXPECT_NEAR(box.max().z(), 2.5, 0.02);
    // Counter-clockwise seen from the free side: the polygon's normal is the surface normal.
    Eigen::Vector3d area_vector = Eigen::Vector3d::Zero();
    for (size_t i = 0; i < wall->boundary_world.size(); ++i)
      area_vector += wall->boundary_world[i].cross(
          wall->boundary_world[(i + 1) % wall->boundary_world.size()]);
    EXPECT_GT(area_vector.dot(wall->n_world), 0.0);
  }
  {
    const SceneMesh mesh(blockScene());
    const SurfaceMap map = SurfaceMap::fromScene(mesh, adhesion, 0.02, 0.0);
    const int plate_top = mesh.faceId(1, 4);
    int found = 0;
    for (const SurfacePatch& p : map.extractPatches()) {
      if (p.plane_id != plate_top) continue;
      ++found;
      EXPECT_EQ(p.holes_world.size(), 1u) << "the post leaves a hole in the plate";
      EXPECT_NEAR(p.area_m2, 1.0 - 0.04, 0.04);
    }
    EXPECT_EQ(found, 1);
  }
}

class QueriesOnAScene : public ::testing::Test {
 protected:
  QueriesOnAScene()
      : mesh_(loadScene(test::sceneFile("i_beam"))),
        map_(SurfaceMap::fromScene(mesh_, test::robot().adhesion())),
        all_(map_.allSurfaceVoxels()) {
    for (const SurfaceVoxel& v : all_) bounds_.extend(v.center_world);
    bounds_.min().array() -= 0.2;
    bounds_.max().array() += 0.2;
  }
  Eigen::Vector3d randomPoint(std::mt19937& rng) const {
    Eigen::Vector3d p;
    for (int i = 0; i < 3; ++i)
      p[i] = std::uniform_real_distribution<double>(bounds_.min()[i], bounds_.max()[i])(rng);
    return p;
  }
  SceneMesh mesh_;
  SurfaceMap map_;
  std::vector<SurfaceVoxel> all_;
  Eigen::AlignedBox3d bounds_;
};

TEST_F(QueriesOnAScene, RegionAndNearestMatchBruteForce) {
  ASSERT_GT(all_.size(), 10000u);
  std::mt19937 rng(7);
  for (int trial = 0; trial < 40; ++trial) {
    const Eigen::Vector3d a = randomPoint(rng), b = randomPoint(rng);
    const Eigen::AlignedBox3d region(a.cwiseMin(b), a.cwiseMax(b));
    const double min_q = trial % 2 ? 0.5 : 0.0;
    std::set<std::tuple<double, double, double>> expected, got;
    for (const SurfaceVoxel& v : all_)
      if (region.contains(v.center_world) && v.quality >= min_q)
        expected.emplace(v.center_world.x(), v.center_world.y(), v.center_world.z());
    for (const SurfaceVoxel& v : map_.surfaceVoxels(region, min_q))
      got.emplace(v.center_world.x(), v.center_world.y(), v.center_world.z());
    EXPECT_EQ(got, expected) << "trial " << trial;
  }
  for (int trial = 0; trial < 200; ++trial) {
    const Eigen::Vector3d p = randomPoint(rng);
    const double radius = 0.15;
    double best = radius;
    for (const SurfaceVoxel& v : all_) best = std::min(best, (v.center_world - p).norm());
    const auto got = map_.nearestSurface(p, radius);
    if (best >= radius) {
      EXPECT_FALSE(got && (got->center_world - p).norm() < radius - 1e-9);
    } else {
      ASSERT_TRUE(got) << "trial " << trial;
      EXPECT_NEAR((got->center_world - p).norm(), best, 1e-9);
    }
  }
}

TEST_F(QueriesOnAScene, SegmentAndBoxChecksAgreeWithDenseSampling) {
  std::mt19937 rng(11);
  const double res = map_.resolution();
  auto blockedAt = [&](const Eigen::Vector3d& p, UnknownSpace unknown) {
    const auto occ = map_.occupancy(p);
    return occ == SurfaceMap::Occupancy::kOccupied ||
           (occ == SurfaceMap::Occupancy::kUnknown && unknown == UnknownSpace::kOccupied);
  };
  int blocked = 0, free = 0, stricter = 0;
  for (int trial = 0; trial < 400; ++trial) {
    const UnknownSpace unknown = trial % 2 ? UnknownSpace::kFree : UnknownSpace::kOccupied;
    const Eigen::Vector3d a = randomPoint(rng);
    const Eigen::Vector3d b = a + 0.6 * Eigen::Vector3d::Random();
    bool dense_blocked = false;
    const int steps = static_cast<int>((b - a).norm() / (0.05 * res)) + 1;
    for (int i = 0; i <= steps && !dense_blocked; ++i)
      dense_blocked = blockedAt(a + (b - a) * (double(i) / steps), unknown);
    const bool seg_free = map_.segmentFree(a, b, unknown);
    if (dense_blocked) {
      EXPECT_FALSE(seg_free) << "trial " << trial;
      ++blocked;
    } else {
      ++free;
      if (!seg_free) ++stricter;  // a voxel clipped between two samples
    }
  }
  EXPECT_GT(blocked, 50);
  EXPECT_GT(free, 50);
  EXPECT_LE(stricter, 4);

  int box_blocked = 0, box_free = 0;
  for (int trial = 0; trial < 200; ++trial) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::Quaterniond::UnitRandom().toRotationMatrix();
    T.translation() = randomPoint(rng);
    const Eigen::Vector3d size =
        0.05 * Eigen::Vector3d::Ones() + 0.25 * Eigen::Vector3d::Random().cwiseAbs();
    const UnknownSpace unknown = trial % 2 ? UnknownSpace::kFree : UnknownSpace::kOccupied;
    // Samples inside the box: any blocked one means the box is not free.
    bool dense_blocked = false;
    const int n = 12;
    for (int i = 0; i <= n && !dense_blocked; ++i)
      for (int j = 0; j <= n && !dense_blocked; ++j)
        for (int k = 0; k <= n && !dense_blocked; ++k) {
          const Eigen::Vector3d local =
              (Eigen::Vector3d(i, j, k) / n - Eigen::Vector3d::Constant(0.5)).cwiseProduct(size);
          dense_blocked = blockedAt(T * local, unknown);
        }
    const bool box_is_free = map_.boxFree(T, size, unknown);
    if (dense_blocked) {
      EXPECT_FALSE(box_is_free) << "trial " << trial;
      ++box_blocked;
    } else if (!box_is_free) {
      // Only something within a voxel of the box may block it: the box grown by a voxel must
      // then contain a blocked sample.
      bool near = false;
      const Eigen::Vector3d grown = size + Eigen::Vector3d::Constant(2 * res);
      for (int i = 0; i <= 2 * n && !near; ++i)
        for (int j = 0; j <= 2 * n && !near; ++j)
          for (int k = 0; k <= 2 * n && !near; ++k) {
            const Eigen::Vector3d local =
                (Eigen::Vector3d(i, j, k) / (2 * n) - Eigen::Vector3d::Constant(0.5))
                    .cwiseProduct(grown);
            near = blockedAt(T * local, unknown);
          }
      EXPECT_TRUE(near) << "trial " << trial;
    } else {
      ++box_free;
    }
  }
  EXPECT_GT(box_blocked, 20);
  EXPECT_GT(box_free, 20);
}

}  // namespace
}  // namespace ferroclimb

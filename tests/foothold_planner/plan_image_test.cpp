// The plan pictures: the unfolded net's geometry (shared corner points at one place from both
// faces, distances across concave and convex corners kept, the curved fallback), what the
// pictures show (each leg's colour, rejected candidates by reason, per step only that step's), and
// the per-step files (names that sort, stale ones removed, a bad folder refused).

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "common/temp_dir.h"
#include "ferroclimb/core/errors.h"
#include "ferroclimb/datasets/scene_mesh.h"
#include "ferroclimb/foothold_planner/plan_3d_image.h"
#include "ferroclimb/foothold_planner/plan_image.h"
#include "ferroclimb/foothold_planner/plan_net_image.h"

namespace ferroclimb {
namespace {

namespace fs = std::filesystem;

const RobotModel& robot() {
  static const RobotModel r = RobotModel::load(FERROCLIMB_SOURCE_DIR "/config/magnecko.yaml");
  return r;
}

/// A map of a scene's true surfaces and a plan result built by hand (the pictures' input, not the
/// planner's output): each leg steps once, LF last onto `lf_target` (a point of the map).
struct Fixture {
  Scene scene;
  SurfaceMap map;
  PlanRequest request;
  PlanResult result;

  Fixture(Scene s, const Eigen::Vector3d& step_world, const Eigen::Vector3d& lf_target)
      : scene(std::move(s)), map(SurfaceMap::fromScene(SceneMesh(scene), robot().adhesion())) {
    request = makePlanRequest(scene, map, robot());
    result.status = PlanStatus::kFound;
    FootholdPlan& plan = result.plan;
    plan.stances.push_back(request.start);
    for (Leg leg : {Leg::kLH, Leg::kRH, Leg::kRF, Leg::kLF}) {
      PlanStance next = plan.stances.back();
      PlanStep step;
      step.leg = leg;
      step.from = next.feet[index(leg)];
      step.to = step.from;
      step.to.p_world += leg == Leg::kLF ? Eigen::Vector3d::Zero() : step_world;
      if (leg == Leg::kLF) {
        const auto v = map.nearestSurface(lf_target, 0.05);
        EXPECT_TRUE(v);
        step.to.p_world = lf_target;
        step.to.n_world = v->n_world;
        step.to.surface_id = v->plane_id;
      }
      step.T_world_base = next.T_world_base;
      next.feet[index(leg)] = step.to;
      plan.steps.push_back(step);
      plan.stances.push_back(next);
    }
    plan.T_world_base_final = plan.stances.back().T_world_base;
    for (int i = 0; i <= 10; ++i) {
      Eigen::Isometry3d T = request.start.T_world_base;
      T.translation() += (request.goal_position_world - T.translation()) * (i / 10.0);
      result.body_path_world.push_back(T);
    }
  }
};

Fixture wallToCeiling() {
  // Wall x = 0 (normal -x) up to z = 2.5, ceiling z = 2.5 (normal -z) over x < 0.
  return Fixture(loadScene(FERROCLIMB_SOURCE_DIR "/datasets/scenes/wall_to_ceiling.yaml"),
                 Eigen::Vector3d(0, 0, 0.1), Eigen::Vector3d(-0.15, 0.31, 2.5));
}

Fixture overABlock() {
  // A 0.6 m high steel block: start on its top (z = 0.6), LF steps over the convex edge x = 1
  // onto its +x side.
  Scene scene = parseScene(R"(
format: 1
name: block
description: a steel block on a concrete floor
gravity: [0.0, 0.0, -9.81]
solids:
  - {name: block, shape: box, center: [0.0, 0.0, 0.3], size: [2.0, 2.0, 0.6], material: steel}
  - {name: floor, shape: box, center: [0.0, 0.0, -0.01], size: [4.0, 4.0, 0.02], material: concrete}
stances:
  start:
    base_position: [0.5, 0.0, 0.72]
    base_rpy_deg: [0.0, 0.0, 0.0]
    feet:
      LF: [0.81, 0.31, 0.6]
      RF: [0.81, -0.31, 0.6]
      LH: [0.19, 0.31, 0.6]
      RH: [0.19, -0.31, 0.6]
goals:
  side:
    base_position: [1.12, 0.0, 0.3]
    base_normal: [1.0, 0.0, 0.0]
    tolerance_m: 0.1
)",
                           "block (test)");
  return Fixture(std::move(scene), Eigen::Vector3d(0.05, 0, 0), Eigen::Vector3d(1.0, 0.31, 0.45));
}

const NetFace& childFace(const PlanNet& net) {
  for (const NetFace& f : net.faces())
    if (f.parent_plane_id >= 0) return f;
  ADD_FAILURE() << "no unfolded face";
  return net.faces().front();
}

size_t countColour(const PlanPicture& p, const std::array<uint8_t, 3>& rgb) {
  size_t n = 0;
  for (int y = 0; y < p.height_px; ++y)
    for (int x = 0; x < p.width_px - PlanImageFrame::kLegendWidth_px; ++x) n += p.at(x, y) == rgb;
  return n;
}

TEST(PlanNet, ConcaveCornerPointsLieAtOnePlaceFromBothFaces) {
  const Fixture fx = wallToCeiling();
  const PlanNet net(fx.map, fx.request, fx.result);
  ASSERT_TRUE(net.unfolded()) << net.fallbackReason();
  ASSERT_EQ(net.faces().size(), 2u);
  const NetFace& ceiling = childFace(net);
  EXPECT_FALSE(ceiling.convex);
  EXPECT_NEAR(std::abs(ceiling.n_world.z()), 1.0, 1e-6);
  EXPECT_GT(ceiling.line_t1 - ceiling.line_t0, 1.0);  // the 3 m wide corner, seen by both
  const PlanImageFrame frame(net, fx.request, fx.result, 1400, 1000);
  for (double t : {ceiling.line_t0, 0.5 * (ceiling.line_t0 + ceiling.line_t1), ceiling.line_t1}) {
    const Eigen::Vector3d p = ceiling.line_point_world + t * ceiling.line_dir_world;
    const Eigen::Vector2d a = *net.toNet(p, ceiling.plane_id);
    const Eigen::Vector2d b = *net.toNet(p, ceiling.parent_plane_id);
    EXPECT_LT((a - b).norm(), 1e-9);
    EXPECT_LT((frame.pixel(a) - frame.pixel(b)).norm(), 1e-6);
  }
}

TEST(PlanNet, ConcaveUnfoldingKeepsDistancesAcrossTheCorner) {
  const Fixture fx = wallToCeiling();
  const PlanNet net(fx.map, fx.request, fx.result);
  ASSERT_TRUE(net.unfolded());
  const NetFace& ceiling = childFace(net);
  // 0.2 m below the corner on the wall, 0.3 m from it on the ceiling: 0.5 m apart in the net.
  const Eigen::Vector2d wall = *net.toNet(Eigen::Vector3d(0, 0, 2.3), ceiling.parent_plane_id);
  const Eigen::Vector2d ceil = *net.toNet(Eigen::Vector3d(-0.3, 0, 2.5), ceiling.plane_id);
  const Eigen::Vector2d corner = *net.toNet(Eigen::Vector3d(0, 0, 2.5), ceiling.plane_id);
  EXPECT_NEAR((wall - ceil).norm(), 0.5, 0.02);
  EXPECT_NEAR((wall - corner).norm(), 0.2, 0.02);
  // The travel direction is up in the net: wall below the corner, ceiling beyond it.
  EXPECT_LT(wall.y(), corner.y());
  EXPECT_GT(ceil.y(), corner.y());
}

TEST(PlanNet, ConvexEdgeUnfoldsTheSideBeyondTheTop) {
  const Fixture fx = overABlock();
  const PlanNet net(fx.map, fx.request, fx.result);
  ASSERT_TRUE(net.unfolded()) << net.fallbackReason();
  const NetFace& side = childFace(net);
  EXPECT_TRUE(side.convex);
  EXPECT_NEAR(side.n_world.x(), 1.0, 1e-6);
  const Eigen::Vector3d edge =
      side.line_point_world + 0.5 * (side.line_t0 + side.line_t1) * side.line_dir_world;
  EXPECT_LT((*net.toNet(edge, side.plane_id) - *net.toNet(edge, side.parent_plane_id)).norm(),
            1e-9);
  // 0.2 m before the edge on the top, 0.3 m down the side: 0.5 m apart, side beyond the edge.
  const Eigen::Vector2d top = *net.toNet(Eigen::Vector3d(0.8, 0, 0.6), side.parent_plane_id);
  const Eigen::Vector2d down = *net.toNet(Eigen::Vector3d(1.0, 0, 0.3), side.plane_id);
  const Eigen::Vector2d corner = *net.toNet(Eigen::Vector3d(1.0, 0, 0.6), side.plane_id);
  EXPECT_NEAR((top - down).norm(), 0.5, 0.02);
  EXPECT_GT(down.y(), corner.y());
  EXPECT_LT(top.y(), corner.y());
}

TEST(PlanNet, CurvedSurfaceFallsBackToTheOrthographicView) {
  // A small tank: a vertical steel cylinder of radius 1 m, the robot on its side.
  const Scene tank = parseScene(R"(
format: 1
name: small_tank
description: a vertical steel cylinder
gravity: [0.0, 0.0, -9.81]
solids:
  - {name: tank, shape: cylinder, center: [0.0, 0.0, 1.0], radius: 1.0, length: 2.0, material: steel}
stances:
  start:
    base_position: [-1.12, 0.0, 1.0]
    base_rpy_deg: [0.0, -90.0, 0.0]
    feet:
      LF: [-0.951, 0.309, 1.31]
      RF: [-0.951, -0.309, 1.31]
      LH: [-0.951, 0.309, 0.69]
      RH: [-0.951, -0.309, 0.69]
goals:
  up:
    base_position: [-1.12, 0.0, 1.5]
    base_normal: [-1.0, 0.0, 0.0]
    tolerance_m: 0.1
)",
                                "small tank (test)");
  const SurfaceMap map = SurfaceMap::fromScene(SceneMesh(tank), robot().adhesion());
  const PlanRequest request = makePlanRequest(tank, map, robot());
  const PlanNet net(map, request, PlanResult{});
  EXPECT_FALSE(net.unfolded());
  EXPECT_NE(net.fallbackReason().find("curved"), std::string::npos) << net.fallbackReason();
  // The picture still draws it.
  const PlanPicture p = renderPlanImage(map, request, PlanResult{});
  EXPECT_GT(countColour(p, planLegColourRgb(Leg::kLF)), 20u);
}

TEST(PlanImage, DrawsEveryLegsFootholdsInItsColour) {
  const Fixture fx = wallToCeiling();
  const PlanPicture p = renderPlanImage(fx.map, fx.request, fx.result, 1200, 900);
  ASSERT_EQ(p.width_px, 1200);
  ASSERT_EQ(p.height_px, 900);
  ASSERT_EQ(p.rgb.size(), 1200u * 900u * 3u);
  for (Leg leg : kAllLegs) EXPECT_GT(countColour(p, planLegColourRgb(leg)), 50u) << toString(leg);
}

TEST(PlanImage, MarksRejectedCandidatesByReason) {
  Fixture fx = wallToCeiling();
  const std::array<uint8_t, 3> force = planRejectColourRgb(RejectReason::kForce);
  const std::array<uint8_t, 3> tilt = planRejectColourRgb(RejectReason::kTilt);
  EXPECT_EQ(countColour(renderPlanImage(fx.map, fx.request, fx.result), force), 0u);
  for (int i = 0; i < 10; ++i) {
    fx.result.rejected.push_back(
        {Leg::kLH, 0, Eigen::Vector3d(0, 0.1 + 0.02 * i, 1.6), RejectReason::kForce});
    fx.result.rejected.push_back(
        {Leg::kRH, 1, Eigen::Vector3d(0, -0.1 - 0.02 * i, 1.6), RejectReason::kTilt});
  }
  const PlanPicture whole = renderPlanImage(fx.map, fx.request, fx.result);
  EXPECT_GT(countColour(whole, force), 10u);
  EXPECT_GT(countColour(whole, tilt), 10u);
  // A step's picture shows that step's rejections only.
  const PlanPicture step0 = renderPlanStepImage(fx.map, fx.request, fx.result, 0);
  EXPECT_GT(countColour(step0, force), 10u);
  EXPECT_EQ(countColour(step0, tilt), 0u);
  EXPECT_THROW(renderPlanStepImage(fx.map, fx.request, fx.result, 4), InputError);
}

TEST(PlanImage, StepPicturesAreNamedInOrderAndReplaceStaleOnes) {
  const Fixture fx = wallToCeiling();
  test::TempDir tmp;
  const std::string dir = tmp / "debug/steps";  // created, parents too
  fs::create_directories(dir);
  std::ofstream(dir + "/step_007.png") << "stale";
  std::ofstream(dir + "/notes.txt") << "kept";
  const int n = writePlanStepImages(dir, fx.map, fx.request, fx.result);
  EXPECT_EQ(n, 4);
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  EXPECT_EQ(names, (std::vector<std::string>{"notes.txt", "step_000.png", "step_001.png",
                                             "step_002.png", "step_003.png"}));
  EXPECT_GT(fs::file_size(dir + "/step_003.png"), 10000u);
}

TEST(PlanImage, StepPicturesIntoAFileAreBadInput) {
  const Fixture fx = wallToCeiling();
  test::TempDir tmp;
  std::ofstream(tmp / "file") << "x";
  EXPECT_THROW(writePlanStepImages(tmp / "file", fx.map, fx.request, fx.result), InputError);
}

TEST(Plan3dImage, WritesAPngOfTheSceneAndOfTheMap) {
  const Fixture fx = wallToCeiling();
  const SceneMesh mesh(fx.scene);
  test::TempDir tmp;
  writePlan3dImage(tmp / "mesh.png", fx.map, fx.request, fx.result, &mesh, robot().bodySize_m(),
                   1000, 700);
  writePlan3dImage(tmp / "map.png", fx.map, fx.request, fx.result, nullptr, robot().bodySize_m(),
                   1000, 700);
  for (const std::string f : {"mesh.png", "map.png"}) {
    std::ifstream in(tmp / f, std::ios::binary);
    std::string head(24, '\0');
    in.read(head.data(), 24);
    ASSERT_EQ(head.substr(1, 3), "PNG") << f;
    auto be32 = [&](size_t at) {
      return (uint8_t(head[at]) << 24) | (uint8_t(head[at + 1]) << 16) |
             (uint8_t(head[at + 2]) << 8) | uint8_t(head[at + 3]);
    };
    EXPECT_EQ(be32(16), 1000u) << f;
    EXPECT_EQ(be32(20), 700u) << f;
    EXPECT_GT(fs::file_size(tmp / f), 20000u) << f;  // surfaces drawn, not a blank canvas
  }
}

}  // namespace
}  // namespace ferroclimb

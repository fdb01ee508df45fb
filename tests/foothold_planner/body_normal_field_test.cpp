// The body normal field n(p) (docs/PLANNER.md, step 1) on curved steel, beside narrow faces and
// across concave corners: it follows a cylinder's radial normal (the map's patches split the side
// into planar facets), a 60 mm rib's side does not tilt the body over the plate, and at a corner
// it still turns continuously from one surface's normal to the other's.

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <memory>

#include "ferroclimb/foothold_planner/foothold_planner.h"

namespace ferroclimb {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

const RobotModel& robot() {
  static const RobotModel model = RobotModel::load(FERROCLIMB_SOURCE_DIR "/config/magnecko.yaml");
  return model;
}

struct World {
  Scene scene;
  std::unique_ptr<SceneMesh> mesh;
  std::unique_ptr<SurfaceMap> map;
  explicit World(Scene s) : scene(std::move(s)) {
    mesh = std::make_unique<SceneMesh>(scene);
    map = std::make_unique<SurfaceMap>(SurfaceMap::fromScene(*mesh, robot().adhesion()));
  }
};

// A steel tank (vertical cylinder, axis through the origin) of the given radius on a concrete
// floor, the robot's start stance 1 m up its side at azimuth 180°.
Scene tankScene(double radius) {
  const double x = -radius - 0.12;
  const std::string r = std::to_string(radius), xs = std::to_string(x);
  const std::string yaml = R"(format: 1
name: tank_test
description: steel tank on a concrete floor
gravity: [0.0, 0.0, -9.81]
solids:
  - name: tank
    shape: cylinder
    center: [0.0, 0.0, 1.2]
    radius: )" + r + R"(
    length: 2.4
    material: steel
  - name: floor
    shape: box
    center: [0.0, 0.0, -0.01]
    size: [)" + std::to_string(2 * radius + 3) +
                           ", " + std::to_string(2 * radius + 3) + R"(, 0.02]
    material: concrete
stances:
  start:
    base_position: [)" + xs +
                           R"(, 0.0, 1.0]
    base_rpy_deg: [0.0, -90.0, 0.0]
goals:
  up:
    base_position: [)" + xs +
                           R"(, 0.0, 2.0]
    base_normal: [-1.0, 0.0, 0.0]
    tolerance_m: 0.10
)";
  return parseScene(yaml, "tank_test");
}

double angleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) / kDeg;
}

TEST(BodyNormalField, FollowsTheRadialNormalOfACylinderSide) {
  for (double radius : {2.0, 6.0}) {
    const World w(tankScene(radius));
    FootholdPlanner planner(robot(), *w.map);
    double worst = 0.0;
    // Around the whole side, 0.12 m out, away from the top and bottom edges (the floor and the
    // tank's top blend in within the blend radius there).
    for (int k = 0; k < 72; ++k) {
      const double a = 2.0 * 3.14159265358979323846 * (k + 0.37) / 72;
      const Eigen::Vector3d radial(std::cos(a), std::sin(a), 0.0);
      for (double z : {0.6, 1.2, 1.8}) {
        const Eigen::Vector3d p = (radius + 0.12) * radial + Eigen::Vector3d(0, 0, z);
        const auto T = planner.bodyPose(p, 0.0);
        ASSERT_TRUE(T) << "no field at azimuth " << a / kDeg << " deg, z " << z;
        worst = std::max(worst, angleDeg(T->linear().col(2), radial));
      }
    }
    std::cout << "radius " << radius << " m: worst angle to the radial normal " << worst
              << " deg\n";
    EXPECT_LT(worst, 3.0) << "radius " << radius;
    // The start stance's body state is valid: the body is free and every leg finds the side.
    const PlanRequest request = makePlanRequest(w.scene, *w.map, robot(), "", "");
    const Eigen::Vector3d p = request.start.T_world_base.translation();
    EXPECT_EQ(
        planner.bodyStateProblem(p, FootholdPlanner::heading(request.start.T_world_base.linear())),
        "")
        << "radius " << radius;
  }
}

TEST(BodyNormalField, IsNotTiltedByARibSideOnThePlate) {
  const World w(loadScene(FERROCLIMB_SOURCE_DIR "/datasets/scenes/ship_hull_ribs.yaml"));
  FootholdPlanner planner(robot(), *w.map);
  // Over the plate (z = 0) at the body's height, across the three 60 mm flat bars at x = 1, 2, 3
  // (12 mm thick), beside and straight over them.
  double worst = 0.0;
  for (double x = 0.4; x <= 3.6; x += 0.01) {
    for (double y : {-0.3, 0.0, 0.3}) {
      const auto T = planner.bodyPose({x, y, 0.12}, 0.0);
      ASSERT_TRUE(T);
      worst = std::max(worst, angleDeg(T->linear().col(2), Eigen::Vector3d::UnitZ()));
    }
  }
  std::cout << "worst tilt over the ribbed plate: " << worst << " deg\n";
  EXPECT_LT(worst, 5.0);
}

TEST(BodyNormalField, StillTurnsContinuouslyAcrossAConcaveCorner) {
  // ground_to_wall: floor z = 0, wall x = 1.5 facing -x. Along the line 0.12 m off both surfaces
  // towards the corner, then up the wall.
  const World w(loadScene(FERROCLIMB_SOURCE_DIR "/datasets/scenes/ground_to_wall.yaml"));
  FootholdPlanner planner(robot(), *w.map);
  const Eigen::Vector3d up(0, 0, 1), wall(-1, 0, 0);
  std::vector<Eigen::Vector3d> path;
  for (double x = 0.6; x <= 1.38; x += 0.005) path.emplace_back(x, 0.0, 0.12);
  for (double z = 0.125; z <= 0.9; z += 0.005) path.emplace_back(1.38, 0.0, z);
  Eigen::Vector3d previous = up;
  double largest_jump = 0.0;
  for (size_t i = 0; i < path.size(); ++i) {
    const auto T = planner.bodyPose(path[i], 0.0);
    ASSERT_TRUE(T);
    const Eigen::Vector3d n = T->linear().col(2);
    if (i > 0) largest_jump = std::max(largest_jump, angleDeg(n, previous));
    previous = n;
    // The normal stays in the plane of the two surfaces' normals, between them.
    EXPECT_NEAR(n.y(), 0.0, 1e-6);
    EXPECT_GE(n.dot(up), -1e-6);
    EXPECT_GE(n.dot(wall), -1e-6);
  }
  const auto far_on_floor = planner.bodyPose({0.6, 0.0, 0.12}, 0.0);
  const auto in_the_corner = planner.bodyPose({1.38, 0.0, 0.12}, 0.0);
  const auto up_the_wall = planner.bodyPose({1.38, 0.0, 0.9}, 0.0);
  EXPECT_LT(angleDeg(far_on_floor->linear().col(2), up), 1.0);
  EXPECT_NEAR(angleDeg(in_the_corner->linear().col(2), up), 45.0, 5.0);
  EXPECT_LT(angleDeg(up_the_wall->linear().col(2), wall), 1.0);
  std::cout << "largest turn of n per 5 mm: " << largest_jump << " deg\n";
  EXPECT_LT(largest_jump, 5.0);
}

}  // namespace
}  // namespace ferroclimb

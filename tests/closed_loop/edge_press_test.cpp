// A pad that touches on an edge is pressed flat along the surface's normal, not tipped over it.
// The controller presses such a pad down with the leg's full gains (CrawlController's roll,
// settling `on_edge`). Its reference used to follow the ankle across the surface as well; the
// joints' stiffness is not isotropic in space, so each tick's press pushed the ankle a little
// sideways too, with nothing pulling it back: on wall_to_ground variant 11 of `bench walk` a hind
// pad planned flat on the ground touched 12° tilted and was tipped over its edge to 43° in 0.2 s,
// the body rose 4 cm and a knee hit the structure (a fall). Pressed along the normal from where the
// roll stopped, it stays below its flip angle, lies flat once it stands, and the walk reaches the
// goal.

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <string>
#include <tuple>
#include <vector>

#include "ferroclimb/closed_loop/sim_run.h"
#include "variant_plan.h"

namespace ferroclimb {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

TEST(EdgePress, APadTouchingOnAnEdgeIsPressedFlatNotTippedOver) {
  const RobotModel& robot = test::referenceRobot();
  const test::PlannedVariant pv = test::planVariant("wall_to_ground", 11);
  ASSERT_EQ(pv.planned.status, PlanStatus::kFound) << pv.planned.message;

  SimRunOptions options;
  options.controller = ControllerKind::kMpc;
  options.duration_s = 40.0;
  options.progress = false;
  options.plan = pv.planned.plan;
  const SimRunResult r = runSimulation(pv.variant.scene, robot, options);
  EXPECT_TRUE(r.goal_reached) << r.failure << ", steps " << r.steps_completed;
  EXPECT_FALSE(r.fell) << r.failure;

  // Beyond its flip angle (the ankle past the pad's edge: atan(r / l)) a pressed pad turns over.
  // Every touchdown of a pad that met the surface below that angle: its largest tilt from the touch
  // until the controller takes the foot as standing.
  const double flip_rad =
      std::atan(robot.magnet().pad_radius_m / robot.legGeometry().foot_length_m);
  int pressed = 0;
  for (int l = 0; l < kNumLegs; ++l) {
    bool in_touchdown = false;
    double worst_rad = 0.0, t_touch = 0.0;
    for (size_t i = 1; i < r.samples.size(); ++i) {
      const FootSample& before = r.samples[i - 1].feet[l];
      const FootSample& f = r.samples[i].feet[l];
      if (!in_touchdown && !f.planned_stance && f.contact && !before.contact &&
          f.pad_tilt_rad < flip_rad) {
        in_touchdown = true;
        worst_rad = 0.0;
        t_touch = r.samples[i].t_s;
      }
      if (!in_touchdown) continue;
      if (f.contact) worst_rad = std::max(worst_rad, f.pad_tilt_rad);
      if (f.planned_stance || !f.contact) {
        in_touchdown = false;
        ++pressed;
        EXPECT_LT(worst_rad, flip_rad) << toString(static_cast<Leg>(l)) << " touching at "
                                       << t_touch << " s tipped to " << worst_rad / kDeg << "°";
      }
    }
  }
  EXPECT_GE(pressed, 8);
}

// On ground the other feet hold the robot by its weight alone (about 110 N): a pad standing on its
// edge is pressed with the roll's soft gains there. With the leg's full gains the press (50-70 N)
// lifted the body: ground_to_wall 45 (on the simulator's truth) rose 11 cm above its reference
// until a released foot let go and a knee hit the floor; ground_to_wall 23 (on the estimate) held
// after a foot slid. The body stays within 3 cm of the gait's height and both reach the goal.
class GroundEdgePress : public ::testing::TestWithParam<std::tuple<int, SimStateSource>> {};

TEST_P(GroundEdgePress, APadPressedOnItsEdgeOnTheGroundDoesNotLiftTheBody) {
  const auto [index, state] = GetParam();
  const test::PlannedVariant pv = test::planVariant("ground_to_wall", index);
  ASSERT_EQ(pv.planned.status, PlanStatus::kFound) << pv.planned.message;
  SimRunOptions options;
  options.controller = ControllerKind::kMpc;
  options.duration_s = 40.0;
  options.progress = false;
  options.state = state;
  options.plan = pv.planned.plan;
  const SimRunResult r = runSimulation(pv.variant.scene, test::referenceRobot(), options);
  EXPECT_TRUE(r.goal_reached) << r.failure << ", steps " << r.steps_completed;
  EXPECT_FALSE(r.fell) << r.failure;
  const Eigen::Vector3d up = -pv.variant.scene.gravity_world.normalized();
  double rise = 0.0, at = 0.0;
  for (const SimSample& s : r.samples) {
    const double d = (s.p_world_base - s.p_world_base_ref).dot(up);
    if (d > rise) rise = d, at = s.t_s;
  }
  EXPECT_LT(rise, 0.03) << "the body rose " << rise << " m above its reference at " << at << " s";
}

INSTANTIATE_TEST_SUITE_P(Variants, GroundEdgePress,
                         ::testing::Values(std::make_tuple(45, SimStateSource::kTruth),
                                           std::make_tuple(23, SimStateSource::kEstimated)));

}  // namespace
}  // namespace ferroclimb

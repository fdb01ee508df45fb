#pragma once
// The built-in foothold generator: a straight crawl on the plane the robot stands on, toward a
// goal, for walking on one surface (ground, wall, ceiling) until the foothold planner drives
// locomotion. It produces a FootholdPlan like the planner does, so the controllers cannot tell them
// apart.
//
// Gait. Legs step in the crawl order left-hind, left-front, right-hind, right-front (named relative
// to the heading, so a robot may walk sideways); the body advances a quarter stride per step, each
// foot lands half a stride ahead of its nominal place and lifts half a stride behind it. The first
// four steps place the feet with the body still, so every stance stays within ±½ stride of the
// nominal one. On the ground (gravity pressing the feet down) each swing's body pose is moved into
// the support triangle of the three stance feet with a margin; on walls and ceilings the magnets
// hold the robot and the body moves straight.

#include <Eigen/Geometry>
#include <array>

#include "ferroclimb/core/foothold_plan.h"
#include "ferroclimb/core/robot_model.h"

namespace ferroclimb {

struct CrawlConfig {
  double stride_m = 0.26;  ///< how far each foot moves per step (and the body per cycle)
  /// The stride on the ground, where gravity presses the feet down and longer steps hold.
  double ground_stride_m = 0.32;
  double swing_clearance_m = 0.05;  ///< swing height off the surface
  /// Ground only: the body's centre of mass stays this far inside the support triangle.
  double ground_support_margin_m = 0.03;
  /// A stance counts as ground when the surface normal is within this angle of "up".
  double ground_max_tilt_deg = 30.0;
  int max_steps = 4000;
};

/// A straight crawl from the start stance (body pose, four feet on one plane whose normal is the
/// body's z axis) until the body reaches `p_world_goal` projected onto that plane. Every stance is
/// checked with the leg IK (joint limits, ankle tilt); throws RunError naming the step and leg that
/// cannot reach, InputError for a bad start (feet not on the body's plane, NaN).
FootholdPlan generateCrawl(const RobotModel& robot, const Eigen::Isometry3d& T_world_base_start,
                           const std::array<Eigen::Vector3d, kNumLegs>& p_world_feet_start,
                           const Eigen::Vector3d& p_world_goal,
                           const Eigen::Vector3d& gravity_world, const CrawlConfig& config);

}  // namespace ferroclimb

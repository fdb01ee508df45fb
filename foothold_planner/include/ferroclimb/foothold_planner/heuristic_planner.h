#pragma once
// HeuristicPlanner: the published Magnecko transition heuristic, written here as the baseline the
// foothold planner is compared with (docs/ROBOT.md, "Published results"). It does not search:
// - on a plane it crawls (legs LH, LF, RH, RF) straight towards the goal with a fixed stride,
//   the body keeping its heading and the feet their nominal rectangle, so the front–hind foot
//   distance stays at its set value; each foot moves along a straight-line (polynomial) swing;
// - the plane ahead is estimated by fitting a plane to the map's surface voxels in a patch in
//   front of the body (as the robot fits one to the central patch of its depth image); when it
//   differs from the plane underfoot by about 90° (a concave corner), the robot walks up to the
//   corner and crosses it with a fixed six-step pattern: front feet onto the new surface, hind
//   feet up to the corner line, hind feet onto the new surface, with fixed body poses in between
//   chosen so that the front–hind foot distance is the set value;
// - every stance it reaches is solved by IK (joint limits, ankle tilt, nearest branch), every
//   swing checked reachable and its static force feasibility evaluated (static_stability.h) for
//   the margins; it has no collision model (the checker's); where its fixed pattern does not
//   fit (a foot unreachable, a stance that does not hold, a foothold off adhesive surface) it
//   fails with no_path and says where.
// Its output is a FootholdPlan like the planner's, so the same checker (plan_checker.h) judges it.

#include <array>
#include <memory>

#include "ferroclimb/core/robot_model.h"
#include "ferroclimb/foothold_planner/foothold_planner.h"
#include "ferroclimb/foothold_planner/static_stability.h"
#include "ferroclimb/mapping/surface_map.h"

namespace ferroclimb {

struct HeuristicPlannerConfig {
  /// Distance each foot moves per step on a plane (the body moves a quarter of it per step).
  double stride_m = 0.15;
  /// The set front–hind foot distance (negative: the robot's nominal stance length).
  double front_hind_distance_m = -1.0;
  /// The plane ahead is fitted to the map voxels in a square of this half size this far ahead of
  /// the body centre (in the direction of travel).
  double look_ahead_m = 0.6;
  double patch_half_size_m = 0.2;
  /// A fitted plane whose normal is more than this from the current one starts a transition.
  double transition_angle_deg = 60.0;
  /// Corner pattern: the front feet stop corner_approach_m before the corner line; steps 1, 2 put
  /// them corner_front_height_m up the new surface; steps 3, 4 bring the hind feet forward on the
  /// old surface to where the front–hind foot distance is the set value again; steps 5, 6 put
  /// them corner_hind_height_m up the new surface.
  double corner_approach_m = 0.08;
  double corner_front_height_m = 0.4;
  double corner_hind_height_m = 0.1;
  /// The body pose of each of the six steps, relative to the corner: pitched by pitch_deg from
  /// the old surface towards the new one about the corner line, its origin along_m along the
  /// direction of travel from the line (negative: before it) and above_m off the old surface.
  /// Tuned once, on a steel ground-to-wall corner, so that every shift and swing of the pattern
  /// stays within the joint and ankle tilt limits on a continuous IK branch, with the body clear
  /// of both surfaces and the three-foot stances holding.
  struct CornerBodyPose {
    double pitch_deg;
    double along_m;
    double above_m;
  };
  std::array<CornerBodyPose, 6> corner_body_poses = {{{22.5, -0.475, 0.15},
                                                      {22.5, -0.475, 0.15},
                                                      {22.5, -0.475, 0.15},
                                                      {22.5, -0.475, 0.15},
                                                      {60.0, -0.25, 0.275},
                                                      {75.0, -0.225, 0.425}}};
  double swing_clearance_m = 0.05;
  double min_quality = 0.05;  ///< footholds of lower adhesion quality make the pattern fail
  int max_steps = 400;
  StaticStabilityConfig stability;
};

class HeuristicPlanner {
 public:
  HeuristicPlanner(const RobotModel& robot, const SurfaceMap& map,
                   const HeuristicPlannerConfig& config = {});
  ~HeuristicPlanner();
  HeuristicPlanner(const HeuristicPlanner&) = delete;
  HeuristicPlanner& operator=(const HeuristicPlanner&) = delete;

  /// found (a plan the heuristic believes in: the checker has the last word), no_path (the fixed
  /// pattern does not fit: message says at which step and why), invalid_start.
  PlanResult plan(const PlanRequest& request) const;

  const HeuristicPlannerConfig& config() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ferroclimb

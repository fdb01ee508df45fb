#pragma once
// The independent plan checker: re-verifies every stance, body shift and swing of a FootholdPlan
// against the scene's true geometry (the SceneMesh, not the planner's SurfaceMap) and the robot
// model, with its own sampling. Used by the tests and by `ferroclimb plan --check PLAN.json`.
//
// What it checks, every 1 cm and 2° of each body shift (stances included) and every 1 cm of each
// swing:
// - every foot in support lies on the structure (within contact_tolerance_m) with the foothold's
//   normal within normal_tolerance_deg of the true one; adhesion quality from the true material
//   and condition (AdhesionModel::factor), never the planner's;
// - IK within joint limits with the ankle tilt within its limit for every supporting leg, on a
//   branch that stays continuous (no joint jump above max_joint_jump_rad between samples);
// - leg segments (hip pitch, knee, ankle) and the body box clear of the structure;
// - static force feasibility (static_stability.h) of the four feet over each shift and of the
//   three feet during each swing, with the true qualities;
// - the swing path (see foothold_plan.h) reachable by the swinging leg and clear of the structure;
// - the final body pose within the goal's tolerance (when a goal is given).

#include <optional>
#include <string>
#include <vector>

#include "ferroclimb/core/foothold_plan.h"
#include "ferroclimb/core/robot_model.h"
#include "ferroclimb/datasets/scene_mesh.h"
#include "ferroclimb/foothold_planner/static_stability.h"

namespace ferroclimb {

struct PlanCheckConfig {
  StaticStabilityConfig stability;
  double contact_tolerance_m = 0.01;
  double normal_tolerance_deg = 5.0;
  double max_joint_jump_rad = 0.35;
  double goal_normal_tolerance_deg = 20.0;
  /// Stop collecting issues after this many.
  int max_issues = 50;
};

struct PlanIssue {
  int step = -1;  ///< step index; -1: the start stance, steps.size(): the final shift
  std::string what;
};

struct PlanCheckReport {
  bool ok = false;
  std::vector<PlanIssue> issues;
  double min_stability_margin = 0.0;
  double min_adhesion_margin = 0.0;
  int poses_checked = 0;        ///< body poses whose support was verified
  std::string summary() const;  ///< one line
};

struct PlanGoal {
  Eigen::Vector3d position_world = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal_world = Eigen::Vector3d::UnitZ();
  double tolerance_m = 0.1;
};

PlanCheckReport checkPlan(const SceneMesh& mesh, const RobotModel& robot, const FootholdPlan& plan,
                          const std::optional<PlanGoal>& goal, const PlanCheckConfig& config = {});

}  // namespace ferroclimb

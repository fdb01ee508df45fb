#pragma once
// The plan JSON that `ferroclimb plan` and `ferroclimb climb` write (ARCHITECTURE.md), and reading
// it back into a FootholdPlan: for `plan --check` and for `sim --plan`.

#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "ferroclimb/core/foothold_plan.h"
#include "ferroclimb/core/robot_model.h"
#include "ferroclimb/foothold_planner/foothold_planner.h"
#include "ferroclimb/foothold_planner/plan_checker.h"

namespace ferroclimb::apps {

struct PlanFile {
  FootholdPlan plan;  ///< stances (without joint angles), steps, final pose
  std::string scene;  ///< the scene it was planned on, as written
  std::optional<PlanGoal> goal;
};

/// InputError naming the file and the key for anything missing or malformed, or a status other
/// than "found".
PlanFile readPlanFile(const std::string& path);

/// The plan's JSON: status, steps (leg, foothold, body pose, margins, landing tilt), metrics, the
/// start stance, the goal and the final pose.
nlohmann::json planJson(const PlanResult& r, const PlanRequest& req, const std::string& scene,
                        const RobotModel& robot);

}  // namespace ferroclimb::apps

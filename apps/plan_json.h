#pragma once
// Reading the plan JSON that `ferroclimb plan` writes (ARCHITECTURE.md) back into a FootholdPlan:
// for `plan --check` and for `sim --plan`.

#include <optional>
#include <string>

#include "ferroclimb/core/foothold_plan.h"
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

}  // namespace ferroclimb::apps

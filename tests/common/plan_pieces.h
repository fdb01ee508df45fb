#pragma once
// Cutting a FootholdPlan in two, as a receding-horizon planner hands plans over: the first
// stances of a plan standing at its last one, and the rest from a stance on.

#include "ferroclimb/core/foothold_plan.h"

namespace ferroclimb::test {

/// The plan's first `stances - 1` steps, ending standing in that stance (no final shift).
inline FootholdPlan headOf(const FootholdPlan& plan, int stances) {
  FootholdPlan head = plan;
  head.stances.resize(stances);
  head.steps.resize(stances - 1);
  head.T_world_base_final = head.stances.back().T_world_base;
  return head;
}

/// The plan's stances from `from` on, as a plan of its own (what a replanner hands over).
inline FootholdPlan tailOf(const FootholdPlan& plan, int from) {
  FootholdPlan tail = plan;
  tail.stances.erase(tail.stances.begin(), tail.stances.begin() + from);
  tail.steps.erase(tail.steps.begin(), tail.steps.begin() + from);
  return tail;
}

}  // namespace ferroclimb::test

# Expected outcomes of the foothold planner on this scene, planned on the map of its true surfaces with the default
# configuration (tests/foothold_planner/regression_test.cpp, ctest -L regression). steps: inclusive range; margins:
# lower bounds (docs/PLANNER.md defines them). Every found plan must also pass the independent checker.
# Corners: the bounds are the floors the planner keeps (FootholdPlannerConfig::min_stability_margin and min_adhesion_margin,
# 0.1 each, raised from 0.05: plans at 0.05 had releases refused in closed loop); their longer corner strides trade
# margin for steps, and the bench (docs/BENCHMARKS.md) shows the spread.
format: 1
plans:
  - {status: found, steps: [8, 20], min_stability_margin: 0.1, min_adhesion_margin: 0.1}

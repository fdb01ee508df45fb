# Expected outcomes of the foothold planner on this scene, planned on the map of its true surfaces with the default
# configuration (tests/foothold_planner/regression_test.cpp, ctest -L regression). steps: inclusive range; margins:
# lower bounds (docs/PLANNER.md defines them). Every found plan must also pass the independent checker.
format: 1
plans:
  - {goal: across_wood, status: found, steps: [10, 16], min_stability_margin: 0.12, min_adhesion_margin: 0.17}  # were 0.3 / 0.3; the landing stance counts: the landed pad pressed with 20 N, its magnet not yet on (2026-12-24)
  - {goal: across_aluminium, status: no_path}

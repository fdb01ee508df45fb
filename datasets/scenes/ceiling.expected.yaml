# Expected outcomes of the foothold planner on this scene, planned on the map of its true surfaces with the default
# configuration (tests/foothold_planner/regression_test.cpp, ctest -L regression). steps: inclusive range; margins:
# lower bounds (docs/PLANNER.md defines them). Every found plan must also pass the independent checker.
format: 1
plans:
  - {goal: near, status: found, steps: [8, 12], min_stability_margin: 0.13, min_adhesion_margin: 0.1}  # were 0.25 / 0.2; the landing stance counts: the landed pad pressed with 20 N, its magnet not yet on (2026-12-24)
  - {goal: far_end, status: found, steps: [36, 50], min_stability_margin: 0.13, min_adhesion_margin: 0.1}  # were 0.25 / 0.2; the landing stance counts: the landed pad pressed with 20 N, its magnet not yet on (2026-12-24)

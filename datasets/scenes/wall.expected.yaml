# Expected outcomes of the foothold planner on this scene, planned on the map of its true surfaces with the default
# configuration (tests/foothold_planner/regression_test.cpp, ctest -L regression). steps: inclusive range; margins:
# lower bounds (docs/PLANNER.md defines them). Every found plan must also pass the independent checker.
format: 1
plans:
  - {goal: near, status: found, steps: [4, 8], min_stability_margin: 0.13, min_adhesion_margin: 0.16}  # were 0.25 / 0.3 (0.16: the perceived map): the landing stance counts: the landed pad pressed with 20 N, its magnet not yet on (2026-12-24); stability was 0.3 before that: the statics take the pad's tipping limit r / L = 0.5, not the magnet's 0.57 (2026-12-23)
  - {goal: top, status: found, steps: [24, 34], min_stability_margin: 0.1, min_adhesion_margin: 0.1}  # were 0.25 / 0.25: the landing stance counts: the landed pad pressed with 20 N, its magnet not yet on (2026-12-24); stability was 0.3 before that: the statics take the pad's tipping limit r / L = 0.5, not the magnet's 0.57 (2026-12-23); adhesion was 0.3: touchdown short of the foothold reachable and within the landing tilt (2026-12-21, evening)

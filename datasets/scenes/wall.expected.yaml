# Expected outcomes of the foothold planner on this scene, planned on the map of its true surfaces with the default
# configuration (tests/foothold_planner/regression_test.cpp, ctest -L regression). steps: inclusive range; margins:
# lower bounds (docs/PLANNER.md defines them). Every found plan must also pass the independent checker.
format: 1
plans:
  - {goal: near, status: found, steps: [4, 8], min_stability_margin: 0.25, min_adhesion_margin: 0.3}  # was 0.3; the statics take the pad's tipping limit r / L = 0.5, not the magnet's 0.57 (2026-12-23)
  - {goal: top, status: found, steps: [24, 34], min_stability_margin: 0.25, min_adhesion_margin: 0.25}  # stability was 0.3: the statics take the pad's tipping limit r / L = 0.5, not the magnet's 0.57 (2026-12-23); adhesion was 0.3: touchdown short of the foothold reachable and within the landing tilt (2026-12-21, evening)

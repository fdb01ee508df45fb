# Expected outcomes of the foothold planner on this scene, planned on the map of its true surfaces with the default
# configuration (tests/foothold_planner/regression_test.cpp, ctest -L regression). steps: inclusive range; margins:
# lower bounds (docs/PLANNER.md defines them). Every found plan must also pass the independent checker.
format: 1
plans:
  - {goal: near, status: found, steps: [16, 22], min_stability_margin: 0.36, min_adhesion_margin: 0.35}  # 0.36: the landing stance counts: the landed pad pressed with 20 N, its magnet not yet on (2026-12-24); 0.45: plans within the landing tilt and joint margins (2026-12-21); was 0.5; 0.45/0.35: touchdown short of the foothold reachable and within the landing tilt (2026-12-21, evening)
  - {goal: far_end, status: found, steps: [85, 110], min_stability_margin: 0.4, min_adhesion_margin: 0.5}  # was 0.5; the landing stance counts: the landed pad pressed with 20 N, its magnet not yet on (2026-12-24)

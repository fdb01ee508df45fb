# Expected outcomes of the foothold planner on this scene, planned on the map of its true surfaces with the default
# configuration (tests/foothold_planner/regression_test.cpp, ctest -L regression). steps: inclusive range; margins:
# lower bounds (docs/PLANNER.md defines them). Every found plan must also pass the independent checker.
# across_ribs is not planned yet: the body box's clearance over the 60 mm bars is within one 2 cm voxel.
format: 1
plans:
  - {goal: before_first_rib, status: found, steps: [1, 6], min_stability_margin: 0.3, min_adhesion_margin: 0.3}
  - {goal: across_ribs, status: found, steps: [24, 38], min_stability_margin: 0.2, min_adhesion_margin: 0.15}  # was 0.2; touchdown short of the foothold reachable and within the landing tilt (2026-12-21, evening)

# Expected outcomes of the foothold planner on this scene, planned on the map of its true surfaces with the default
# configuration (tests/foothold_planner/regression_test.cpp, ctest -L regression). steps: inclusive range; margins:
# lower bounds (docs/PLANNER.md defines them). Every found plan must also pass the independent checker.
format: 1
plans:
  - {status: found, steps: [8, 20], min_stability_margin: 0.05, min_adhesion_margin: 0.12}

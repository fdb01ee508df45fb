# Expected outcomes of the foothold planner on this scene, planned on the map of its true surfaces with the default
# configuration (tests/foothold_planner/regression_test.cpp, ctest -L regression). steps: inclusive range; margins:
# lower bounds (docs/PLANNER.md defines them). Every found plan must also pass the independent checker.
# along_web (over the flange's convex edge onto the web) is not planned yet: convex corners are to come.
format: 1
plans:
  - {goal: along_top_flange, status: found, steps: [28, 40], min_stability_margin: 0.3, min_adhesion_margin: 0.3}

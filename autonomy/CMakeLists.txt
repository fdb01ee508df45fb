# Online autonomy: the robot's camera, SurfaceMap, receding-horizon foothold planning and plan
# hand-over to the crawl controller in one loop (ClimbAgent), and its run in the simulation
# (`ferroclimb climb`). Above perception, mapping, foothold_planner, locomotion, sim and closed_loop.
ferroclimb_add_part(autonomy
  PUBLIC_DEPS ferroclimb::core ferroclimb::datasets ferroclimb::perception ferroclimb::mapping
  ferroclimb::foothold_planner ferroclimb::closed_loop
  PRIVATE_DEPS ferroclimb::locomotion ferroclimb::sim)

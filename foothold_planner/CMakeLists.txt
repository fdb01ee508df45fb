ferroclimb_add_part(foothold_planner PUBLIC_DEPS ferroclimb::core ferroclimb::mapping
  PRIVATE_DEPS ferroclimb_third_party_ompl opencv_core opencv_imgproc)

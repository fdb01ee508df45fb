# The foothold planner: OMPL body paths over a SurfaceMap, stance-by-stance foothold search with
# reachability, collision and static force checks, an independent plan checker on the true scene,
# and debug pictures. OMPL and OpenCV stay private.
ferroclimb_add_part(foothold_planner PUBLIC_DEPS ferroclimb::core ferroclimb::mapping
  ferroclimb::datasets PRIVATE_DEPS ferroclimb_third_party_ompl opencv_core opencv_imgproc
  opencv_imgcodecs)

# SurfaceMap: an OctoMap of steel surfaces (normals, plane ids, adhesion quality), fusion of posed frames, the
# planner's queries, files and pictures. OctoMap and OpenCV stay private (the public headers include neither).
ferroclimb_add_part(mapping
  PUBLIC_DEPS ferroclimb::core ferroclimb::perception ferroclimb::datasets
  PRIVATE_DEPS ferroclimb_third_party_octomap opencv_core opencv_imgproc opencv_imgcodecs)

# Scenes (model, loader, mesh with a CGAL AABB tree) and recorded sequences (readers and writer).
ferroclimb_add_part(datasets
  PUBLIC_DEPS ferroclimb::core ferroclimb_third_party_pcl
  PRIVATE_DEPS CGAL::CGAL yaml-cpp opencv_core opencv_imgproc opencv_imgcodecs)

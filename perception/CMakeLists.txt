ferroclimb_add_part(perception PUBLIC_DEPS ferroclimb::core ferroclimb_third_party_pcl
  PRIVATE_DEPS opencv_core opencv_imgproc CGAL::CGAL)

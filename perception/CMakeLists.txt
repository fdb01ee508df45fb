# Depth frames to plane segments, corner lines and surface quality.
ferroclimb_add_part(perception PUBLIC_DEPS ferroclimb::core ferroclimb_third_party_pcl
  PRIVATE_DEPS opencv_core opencv_imgproc opencv_imgcodecs CGAL::CGAL)
# Reassociating float sums lets the per-pixel moment loops vectorise; NaN tests stay exact (no -ffinite-math-only).
set_source_files_properties(src/plane_segmenter.cpp PROPERTIES COMPILE_OPTIONS
  "-fno-math-errno;-fno-trapping-math;-fno-signed-zeros;-fassociative-math")

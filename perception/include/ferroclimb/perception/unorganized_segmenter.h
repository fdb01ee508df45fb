#pragma once
// Plane segmentation of unorganized clouds (.ply, unorganized .pcd, merged scans):
// voxel-downsampled, normals by local PCA, then CGAL's region growing on points with a
// least-squares plane fit per region. Slower than the organized segmenter, which exploits the image
// grid; the results have the same form.

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "ferroclimb/perception/planes.h"

namespace ferroclimb {

struct UnorganizedSegmenterConfig {
  double voxel_m =
      0.0;  ///< downsampling voxel; 0: the smallest of 5 mm, 1 cm, 2 cm, … giving ≤ 150 k voxels
  int k_neighbors = 12;         ///< for normals and region growing
  double max_angle_deg = 15.0;  ///< between a point's normal and its region's plane
  double merge_angle_deg =
      8.0;  ///< adjacent regions whose planes agree this well, and in offset, merge
  /// Depth noise σ(Z) = noise_a_m + noise_b_per_m · Z² (Z along the sensor's z); points join a
  /// plane within distance_factor · σ of it, and never less than one voxel.
  double noise_a_m = 0.001;
  double noise_b_per_m = 0.0036;
  double distance_factor = 3.0;
  int min_region_voxels = 60;
  double min_plane_fraction = 0.005;  ///< planes with fewer of the cloud's points are dropped
  double corner_min_angle_deg = 30.0;
};

/// Segments any cloud of points in the sensor frame (NaNs are skipped). Labels are per input point.
PlaneSegmentation segmentUnorganized(const pcl::PointCloud<pcl::PointXYZ>& cloud,
                                     const UnorganizedSegmenterConfig& config = {});

}  // namespace ferroclimb

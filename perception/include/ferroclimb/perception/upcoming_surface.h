#pragma once
// The published controller's surface detector, kept for comparison: one least-squares plane fitted
// to every point of the central patch of the depth image. It assumes the patch holds one surface;
// the segmenter does not.

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <Eigen/Core>

namespace ferroclimb {

struct UpcomingSurface {
  bool found = false;  ///< false when the patch holds fewer than 3·10 valid points
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  ///< toward the sensor
  double d = 0.0;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  double rms_m = 0.0;
  int points = 0;
  /// Distance along the optical axis to the plane (infinite if the axis is parallel to it).
  double axis_distance_m = 0.0;
};

/// Fits the plane of the central window covering `fraction` of the image's width and of its height.
/// The cloud must be organized.
UpcomingSurface fitCentralPatch(const pcl::PointCloud<pcl::PointXYZ>& cloud, double fraction = 0.2);

}  // namespace ferroclimb

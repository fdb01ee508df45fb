#pragma once
// Pictures of a plane segmentation: each plane coloured over the depth image, its boundary polygon,
// corner lines (concave red, convex blue) and a legend.

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <string>

#include "ferroclimb/perception/planes.h"

namespace ferroclimb {

/// Writes the overlay as a PNG (an unorganized segmentation is drawn through a virtual camera at
/// the sensor), atomically (a temporary file renamed into place). Throws RunError if it cannot.
void writeSegmentationImage(const PlaneSegmentation& segmentation,
                            const pcl::PointCloud<pcl::PointXYZ>& cloud,
                            const std::string& png_path);

}  // namespace ferroclimb

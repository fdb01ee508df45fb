#pragma once
// Pictures of a plane segmentation: each plane coloured over the depth image, its boundary polygon,
// corner lines (concave red, convex blue) and a legend.

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <cstdint>
#include <string>
#include <vector>

#include "ferroclimb/perception/planes.h"

namespace ferroclimb {

/// Writes the overlay as a PNG (an unorganized segmentation is drawn through a virtual camera at
/// the sensor), atomically (a temporary file renamed into place). Throws RunError if it cannot.
void writeSegmentationImage(const PlaneSegmentation& segmentation,
                            const pcl::PointCloud<pcl::PointXYZ>& cloud,
                            const std::string& png_path);

/// An 8-bit RGB picture, rows top to bottom.
struct RgbImage {
  int width = 0;
  int height = 0;
  std::vector<uint8_t> rgb;  ///< width × height × 3
};

/// The overlay of writeSegmentationImage without its legend, scaled down to `width` pixels across.
RgbImage drawSegmentationThumbnail(const PlaneSegmentation& segmentation,
                                   const pcl::PointCloud<pcl::PointXYZ>& cloud, int width);

/// Pictures side by side, `per_row` to a row, each with its caption under it and a title above
/// them all, written as a PNG atomically. Throws RunError if there is nothing to draw or it
/// cannot write.
void writeImageStrip(const std::vector<RgbImage>& images, const std::vector<std::string>& captions,
                     int per_row, const std::string& title, const std::string& png_path);

}  // namespace ferroclimb

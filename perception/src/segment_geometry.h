#pragma once
// Geometry on top of a pixel labelling: the camera's pinhole model recovered from an organized
// cloud, boundary polygons of the segments, and corner lines between adjacent segments. Private to
// perception.

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <optional>
#include <vector>

#include "ferroclimb/perception/planes.h"

namespace ferroclimb::perception_internal {

/// u = fx·x/z + cx, v = fy·y/z + cy, fitted to the valid pixels of an organized cloud.
struct Pinhole {
  bool valid = false;
  double fx = 0, fy = 0, cx = 0, cy = 0;
  double rms_px = 0;  ///< reprojection RMS of the fit
  Eigen::Vector3d ray(double u, double v) const {
    return Eigen::Vector3d((u - cx) / fx, (v - cy) / fy, 1.0);
  }
};

/// Least-squares fit on a sample of valid pixels; invalid when too few pixels or not a pinhole
/// projection (> 1 px).
Pinhole estimatePinhole(const pcl::PointCloud<pcl::PointXYZ>& cloud);

/// Outer boundary polygon of each plane from its labelled pixels, back-projected onto the plane.
void computeBoundaries(PlaneSegmentation& seg, const Pinhole& pinhole);

/// The corner line of two planes that meet near `contact_points` (points where their segments
/// touch), or nothing if they are closer to parallel than `min_angle_deg` or neither concave nor
/// convex (one occludes the other).
std::optional<CornerLine> cornerBetween(const PlaneSegment& a, const PlaneSegment& b,
                                        const std::vector<Eigen::Vector3d>& contact_points,
                                        double min_angle_deg);

/// Corner lines between planes whose pixels come within `adjacency_px` of each other and whose
/// normals differ by at least `min_angle_deg`. Concave when each plane lies on the free side of the
/// other, convex when each lies behind the other; pairs that are neither (one occluding the other)
/// make no corner.
void computeCorners(PlaneSegmentation& seg, const pcl::PointCloud<pcl::PointXYZ>& cloud,
                    double min_angle_deg, int adjacency_px);

}  // namespace ferroclimb::perception_internal

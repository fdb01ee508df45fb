#pragma once
// Value types perception hands to mapping and to the tools: plane segments, corner lines, timings.

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace ferroclimb {

/// A planar segment of a depth frame, in the sensor (camera) frame. Plane: n·p + d = 0, |n| = 1, n
/// toward the sensor.
struct PlaneSegment {
  int id = -1;  ///< index in PlaneSegmentation::planes; the label of its pixels
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  double d = 0.0;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  int inliers = 0;       ///< pixels (or points) assigned to the plane
  double rms_m = 0.0;    ///< RMS distance of the inliers to the plane
  double area_m2 = 0.0;  ///< surface area covered by the inliers
  double mean_depth_m = 0.0;
  /// Outer boundary polygon on the plane, in the sensor frame, in image order (counter-clockwise in
  /// the image).
  std::vector<Eigen::Vector3d> boundary;

  double distance(const Eigen::Vector3d& p) const { return normal.dot(p) + d; }
};

enum class CornerType { kConcave, kConvex };

/// The intersection line of two adjacent planes.
struct CornerLine {
  int plane_a = -1, plane_b = -1;
  CornerType type = CornerType::kConcave;
  Eigen::Vector3d point =
      Eigen::Vector3d::Zero();  ///< on the line, near where the two segments meet
  Eigen::Vector3d direction = Eigen::Vector3d::UnitX();  ///< unit
  /// Angle between the two surfaces through free space for a concave corner, through the solid for
  /// a convex one: 90 for a right-angled corner either way, 180 for coplanar surfaces.
  double angle_deg = 180.0;
  double distance_m =
      0.0;  ///< from the sensor origin to the line's closest point near the segments
  /// Endpoints of the shared boundary along the line (sensor frame).
  Eigen::Vector3d start = Eigen::Vector3d::Zero(), end = Eigen::Vector3d::Zero();
};

struct PlaneSegmentation {
  int width = 0, height = 0;
  std::vector<PlaneSegment> planes;
  /// width*height plane ids per pixel, -1 for none (organized input); per point for unorganized
  /// input.
  std::vector<int32_t> labels;
  std::vector<CornerLine> corners;
  /// Stage timings in milliseconds (cells, grow, merge, refine, boundaries, corners, total).
  std::map<std::string, double> timing_ms;
};

}  // namespace ferroclimb

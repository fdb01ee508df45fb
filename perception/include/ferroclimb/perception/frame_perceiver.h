#pragma once
// Everything perception says about one depth frame, organized or not: plane segments and corner
// lines, their surface quality, the published central-patch surface estimate, and the concave
// corner ahead. The one entry point the tools and the online pipeline call per frame.

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <memory>
#include <optional>
#include <vector>

#include "ferroclimb/core/robot_model.h"
#include "ferroclimb/perception/plane_segmenter.h"
#include "ferroclimb/perception/surface_quality.h"
#include "ferroclimb/perception/unorganized_segmenter.h"
#include "ferroclimb/perception/upcoming_surface.h"

namespace ferroclimb {

struct FramePerceiverConfig {
  PlaneSegmenterConfig organized;
  UnorganizedSegmenterConfig unorganized;
  SurfaceQualityConfig quality;
  bool assess_quality = true;
  double central_patch_fraction = 0.2;
  /// A concave corner counts as "ahead" when its angle is within this of 90°.
  double corner_ahead_tolerance_deg = 15.0;
};

struct FramePerception {
  bool organized = true;
  PlaneSegmentation segmentation;
  /// Per plane, same order. Quality needs the image grid (pixel footprints): organized frames only.
  std::vector<SegmentQuality> quality;
  std::optional<UpcomingSurface> upcoming;  ///< organized frames only
  /// Index into segmentation.corners of the nearest concave corner of about 90° in front of the
  /// sensor.
  std::optional<size_t> corner_ahead;
};

class FramePerceiver {
 public:
  FramePerceiver(const FramePerceiverConfig& config, const AdhesionModel& adhesion);
  /// Throws InputError for a cloud without any point.
  FramePerception perceive(const pcl::PointCloud<pcl::PointXYZ>& cloud_camera);

 private:
  FramePerceiverConfig config_;
  AdhesionModel adhesion_;
  PlaneSegmenter segmenter_;
};

}  // namespace ferroclimb

#include "ferroclimb/perception/frame_perceiver.h"

#include <chrono>
#include <cmath>

#include "ferroclimb/core/errors.h"

namespace ferroclimb {

FramePerceiver::FramePerceiver(const FramePerceiverConfig& config, const AdhesionModel& adhesion)
    : config_(config), adhesion_(adhesion), segmenter_(config.organized) {}

FramePerception FramePerceiver::perceive(const pcl::PointCloud<pcl::PointXYZ>& cloud) {
  if (cloud.empty()) throw InputError("the frame has no points");
  FramePerception out;
  out.organized = cloud.height > 1;
  if (out.organized) {
    out.segmentation = segmenter_.segment(cloud);
    out.upcoming = fitCentralPatch(cloud, config_.central_patch_fraction);
  } else {
    out.segmentation = segmentUnorganized(cloud, config_.unorganized);
  }
  if (config_.assess_quality && out.organized) {
    const auto t0 = std::chrono::steady_clock::now();
    out.quality = assessSurfaceQuality(cloud, out.segmentation, adhesion_, config_.quality);
    out.segmentation.timing_ms["quality"] =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  }
  double best = std::numeric_limits<double>::infinity();
  const auto& corners = out.segmentation.corners;
  for (size_t i = 0; i < corners.size(); ++i) {
    const CornerLine& c = corners[i];
    if (c.type != CornerType::kConcave) continue;
    if (std::abs(c.angle_deg - 90.0) > config_.corner_ahead_tolerance_deg) continue;
    if (c.point.z() <= 0.0 || c.distance_m >= best) continue;
    best = c.distance_m;
    out.corner_ahead = i;
  }
  return out;
}

}  // namespace ferroclimb

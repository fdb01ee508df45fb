#pragma once
// How well a magnetic foot would hold on what the camera sees: per plane segment and per foot-sized
// patch, the flatness and roughness left after the sensor's own noise is accounted for, holes and
// edges, and a predicted adhesion factor from the robot's adhesion model (EPM force falls with air
// gap: roughness and tilt reduce it).
//
// A segment is tiled on its own plane with square patches of the foot's area. In each patch the
// pixels are fitted with a local plane. Their residual variance minus the sensor's depth-noise
// variance (σ(Z)² from the same noise model as the segmenter) is the surface's own roughness; only
// the excess beyond `significance` standard errors of the variance estimate counts, so a clean
// plate seen by a noisy camera reads as smooth. The tilt of the local plane from the segment's
// plane is the residual tilt of the foot's face. Patches with too few pixels are holes; patches
// without a full ring of neighbours lie at the segment's edge, where a foot would overhang.

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <vector>

#include "ferroclimb/core/robot_model.h"
#include "ferroclimb/perception/planes.h"

namespace ferroclimb {

struct SurfaceQualityConfig {
  double foot_diameter_m = 0.07;
  /// The sensor's depth noise σ(Z) = noise_a_m + noise_b_per_m · Z². Unlike the segmenter's
  /// tolerance this must be the sensor's true noise (for a stereo camera σ_disparity / (f ·
  /// baseline)): what exceeds it is read as relief.
  double noise_a_m = 0.0;
  double noise_b_per_m = 0.0036;
  double significance = 3.0;  ///< standard errors of the variance estimate before roughness counts
  double min_patch_coverage =
      0.5;  ///< a patch with fewer pixels than this fraction of the expected count is a hole
  int pixel_stride =
      2;  ///< use every n-th pixel in u and v (the estimate needs far fewer than all)
};

struct PatchQuality {
  Eigen::Vector3d center = Eigen::Vector3d::Zero();   ///< sensor frame, on the segment's plane
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  ///< of the local fit, toward the sensor
  double roughness_m =
      0.0;                ///< RMS of the surface's own relief within the patch, after sensor noise
  double tilt_rad = 0.0;  ///< local plane against the segment's plane
  double coverage =
      0.0;  ///< measured pixels / pixels the patch area would give at that depth (≤ 1 ideally)
  bool at_edge = false;  ///< not surrounded by measured patches: the foot would overhang
  double adhesion =
      0.0;  ///< predicted factor 0..1 of the magnet's holding force (clean steel assumed)
};

struct SegmentQuality {
  int plane_id = -1;
  double flatness_rms_m =
      0.0;  ///< RMS of the segment's residuals to its plane (sensor noise included)
  double roughness_m = 0.0;    ///< median roughness of its patches
  double hole_fraction = 0.0;  ///< interior patches that are holes / interior patches
  double adhesion =
      0.0;  ///< median predicted adhesion of its patches away from the edge (0 if none)
  std::vector<PatchQuality> patches;
};

/// Quality of every plane of `segmentation` (same order as its planes). `adhesion` is the robot's
/// model.
std::vector<SegmentQuality> assessSurfaceQuality(const pcl::PointCloud<pcl::PointXYZ>& cloud,
                                                 const PlaneSegmentation& segmentation,
                                                 const AdhesionModel& adhesion,
                                                 const SurfaceQualityConfig& config = {});

}  // namespace ferroclimb

#pragma once
// Scoring a segmentation against ground-truth labels, in the manner of the SegComp comparison
// (Hoover et al. 1996): correct detections, over- and under-segmentations, missed truth regions and
// noise regions at an overlap tolerance T, plus the plane errors (normal angle, offset) of each
// correctly detected truth plane.

#include <Eigen/Geometry>
#include <vector>

#include "ferroclimb/perception/planes.h"

namespace ferroclimb {

/// A true plane in the sensor frame (n·p + d = 0); its pixels carry `id` in the truth labels.
struct TruthPlane {
  int id = -1;
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  double d = 0.0;
};

struct PlaneError {
  int truth_id = -1;
  int plane_id = -1;
  double normal_error_deg = 0.0;
  double offset_error_m = 0.0;  ///< |d − d_true| with both normals facing the sensor
  double mean_depth_m = 0.0;
  int truth_pixels = 0;
};

struct SegmentationScore {
  int truth_regions = 0;  ///< truth planes covering at least min_fraction of the image
  int correct = 0;
  int over_segmented = 0;
  int under_segmented = 0;
  int missed = 0;
  int noise = 0;                   ///< detected regions matching no truth region
  std::vector<PlaneError> errors;  ///< one per correct detection
  double correctRate() const { return truth_regions > 0 ? double(correct) / truth_regions : 1.0; }
};

/// Scores of many frames added up: counts summed, plane errors as mean and maximum.
struct ScoreTotals {
  SegmentationScore sum;  ///< counts summed; errors left empty
  double mean_normal_error_deg = 0.0;
  double max_normal_error_deg = 0.0;
  double max_offset_error_m = 0.0;  ///< over planes whose mean depth is within `near_m`
};
ScoreTotals addUp(const std::vector<SegmentationScore>& scores, double near_m = 2.0);

/// Ground truth of one frame from world-frame truth planes: the planes moved into the camera frame
/// (T_world_camera), and planes that coincide in the world (faces of different solids flush with
/// each other, one surface to a depth camera) merged under the first one's id, `labels` rewritten
/// to match.
std::vector<TruthPlane> truthInCameraFrame(const std::vector<TruthPlane>& planes_world,
                                           const Eigen::Isometry3d& T_world_camera,
                                           std::vector<int>& labels);

/// `truth_labels` holds a truth id per pixel (-1 none), the same size as seg.labels. Truth regions
/// smaller than `min_fraction` of the image are not scored (nor are detections inside them counted
/// as noise).
SegmentationScore scoreSegmentation(const PlaneSegmentation& seg,
                                    const std::vector<int>& truth_labels,
                                    const std::vector<TruthPlane>& truth,
                                    double min_fraction = 0.02, double overlap = 0.8);

}  // namespace ferroclimb

#pragma once
// Multi-plane segmentation of organized depth frames, designed for speed on one core.
//
// The image is cut into square cells. Each cell's points are summarised by their moments (count,
// sums, second moments), from which a plane and its RMS residual follow in closed form; a cell is
// planar when the residual is within the sensor's depth noise at that depth (noise grows with Z²,
// so far walls are not lost). Planar cells grow into regions over the cell grid, adding a neighbour
// only if its normal agrees and its centroid lies on the region's plane within the depth-dependent
// tolerance (so parallel surfaces a few cm apart stay apart). Adjacent regions on the same plane
// merge. Pixels are then assigned individually (in boundary and non-planar cells too) to the
// closest neighbouring plane within tolerance, and every plane is refitted from its inlier pixels.

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <memory>

#include "ferroclimb/perception/planes.h"

namespace ferroclimb {

struct PlaneSegmenterConfig {
  int cell_size_px = 0;                  ///< 0: chosen from the image width (about width / 53)
  double min_cell_valid_fraction = 0.6;  ///< a cell needs this fraction of valid pixels
  /// Depth noise model σ(Z) = noise_a_m + noise_b_per_m · Z² (D435 at 848 px: ≈ 0.0036 Z²; Kinect ≈
  /// 0.0029 Z²).
  double noise_a_m = 0.001;
  double noise_b_per_m = 0.0036;
  double cell_rms_factor = 2.0;  ///< a cell is planar if its RMS residual ≤ factor · σ(Z)
  /// A cell's plane is trusted only if its points spread across it by this many noise σ; otherwise
  /// the cell takes the plane of the 2×2, 4×4 or 8×8 block of cells around it (far surfaces, where
  /// noise exceeds a cell's width).
  double min_spread_noise_ratio = 1.0;
  double grow_normal_deg = 12.0;  ///< normals of a cell and its region agree within this
  double grow_distance_factor =
      4.0;  ///< a cell's centroid lies within factor · σ(Z) of the region's plane
  double merge_normal_deg = 6.0;
  double merge_distance_factor = 4.0;
  double pixel_distance_factor = 3.0;  ///< a pixel joins a plane within factor · σ(Z)
  int min_region_cells = 4;            ///< smaller regions are dropped
  int min_plane_pixels = 800;          ///< planes with fewer inliers are dropped
  /// Planes smaller than this fraction of the image are dissolved into larger neighbouring planes
  /// when those explain at least absorb_explained_fraction of their pixels (cells straddling a
  /// corner fit tilted planes).
  double absorb_max_fraction = 0.05;
  double absorb_explained_fraction = 0.8;
  /// Planes meeting in a boundary cell merge when their normals are within this angle and one plane
  /// fits the pixels of both with an RMS no more than pixel_merge_rms_ratio times the larger of
  /// their own.
  double pixel_merge_max_angle_deg = 20.0;
  double pixel_merge_rms_ratio = 1.1;
  bool compute_boundaries = true;
  bool compute_corners = true;
  double corner_min_angle_deg = 30.0;  ///< planes closer to parallel than this make no corner
  int corner_adjacency_px = 6;         ///< planes whose pixels come this close are adjacent
};

class PlaneSegmenter {
 public:
  explicit PlaneSegmenter(const PlaneSegmenterConfig& config = {});
  ~PlaneSegmenter();

  /// Segments an organized cloud (width × height, NaN for invalid pixels) in the sensor frame.
  /// Throws InputError if the cloud is not organized. Buffers are kept between calls: call it on
  /// every frame.
  PlaneSegmentation segment(const pcl::PointCloud<pcl::PointXYZ>& cloud);

  const PlaneSegmenterConfig& config() const { return config_; }

 private:
  struct Impl;
  PlaneSegmenterConfig config_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ferroclimb

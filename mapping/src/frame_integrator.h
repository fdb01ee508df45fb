#pragma once
// Fusion of one posed frame into a SurfaceMap: per-voxel aggregation of the frame's points, plane
// association, projective free-space carving and one batch update of the tree. Keeps its buffers
// between frames so that a steady stream of frames does not allocate.

#include <Eigen/Geometry>
#include <optional>
#include <vector>

#include "surface_map_impl.h"

namespace ferroclimb::mapping_detail {

/// Min and max pyramids of a depth image (z, m; 0 where there is no return), for the extreme
/// depth over an image rectangle in a few lookups.
class DepthPyramid {
 public:
  void build(const std::vector<float>& depth, int width, int height);
  /// Min and max depth over pixels [u0, u1] × [v0, v1] (inclusive, inside the image). Looked up
  /// on the level where the rectangle spans at most 4 texels a side: the answer covers a slightly
  /// larger rectangle, so the min may be lower and the max higher than the exact ones (both on the
  /// safe side for carving).
  void range(int u0, int v0, int u1, int v1, float& dmin, float& dmax) const;
  /// Max over texel (x, y) of `level` (texels of 2^level × 2^level pixels).
  float levelMax(int level, int x, int y) const;
  int levels() const { return static_cast<int>(levels_.size()); }
  int width() const { return width_; }
  int height() const { return height_; }

 private:
  struct Level {
    int w = 0, h = 0;
    std::vector<float> min, max;
  };
  std::vector<Level> levels_;
  int width_ = 0, height_ = 0;
};

class FrameIntegrator {
 public:
  IntegrationStats integrate(MapState& map, const Cloud& cloud_camera,
                             const Eigen::Isometry3d& T_world_camera, const PlaneSegmentation& seg,
                             const std::vector<double>& plane_quality, const CameraInfo* camera);

 private:
  struct Accum {
    uint64_t packed = 0;  ///< k0 | k1 << 16 | k2 << 32
    uint32_t n = 0;       ///< samples
    uint32_t pixels = 0;  ///< pixels the samples stand for
    uint32_t nu = 0;      ///< points without a plane
    int32_t label[3] = {-1, -1, -1};
    uint32_t label_n[3] = {0, 0, 0};
    float sum[3] = {0, 0, 0};   ///< of (p - voxel centre)
    float usum[3] = {0, 0, 0};  ///< unlabelled points only
    float uxx = 0, uxy = 0, uxz = 0, uyy = 0, uyz = 0, uzz = 0;
  };
  Accum& accumFor(uint64_t packed);
  void clearTable();
  const CameraInfo* intrinsicsFor(const Cloud& cloud_camera);
  void carve(MapState& map, const Eigen::Isometry3d& T_world_camera, const CameraInfo& camera,
             IntegrationStats& stats);

  std::vector<Accum> accums_;
  std::vector<int32_t> slots_;  ///< open addressing into accums_, -1 empty
  int slot_bits_ = 0;
  std::vector<float> depth_;  ///< carving depth per pixel
  DepthPyramid pyramid_;
  std::vector<int> scratch_decision_;
  std::vector<uint64_t> point_codes_;  ///< sorted Morton codes of every voxel with a point
  std::vector<SurfaceObservation> observations_;
  std::vector<BatchUpdate> hits_, free_, batch_;
  std::optional<CameraInfo> fitted_;
};

}  // namespace ferroclimb::mapping_detail

#pragma once
// SurfaceMap's private state, shared by the files that implement it (integration, queries, scene
// maps, patches, files).

#include <Eigen/Core>
#include <memory>
#include <vector>

#include "ferroclimb/mapping/surface_map.h"
#include "surface_octree.h"

namespace ferroclimb {

namespace mapping_detail {

/// Running moments of the surface points of a map plane, for refitting it as frames add to it.
struct PlaneMoments {
  double count = 0.0;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  Eigen::Matrix3d sum_outer = Eigen::Matrix3d::Zero();
  Eigen::AlignedBox3d bounds;

  void add(const Eigen::Vector3d& p) {
    count += 1.0;
    sum += p;
    sum_outer += p * p.transpose();
    bounds.extend(p);
  }
  void add(const PlaneMoments& other) {
    count += other.count;
    sum += other.sum;
    sum_outer += other.sum_outer;
    bounds.extend(other.bounds);
  }
};

class FrameIntegrator;  // frame_integrator.cpp

/// Refits a map plane to its moments, keeping its normal on the side of `n_side`.
void refitPlane(MapPlane& plane, const PlaneMoments& moments, const Eigen::Vector3d& n_side);

/// Key <-> coordinates (OctoMap convention: key = floor(x / resolution) + 32768).
constexpr int kKeyOffset = 32768;
inline double keyMin(unsigned key, double resolution) {
  return (static_cast<double>(key) - kKeyOffset) * resolution;
}
inline Eigen::Vector3d voxelCenter(const octomap::OcTreeKey& key, double resolution) {
  return Eigen::Vector3d((key[0] - kKeyOffset + 0.5) * resolution,
                         (key[1] - kKeyOffset + 0.5) * resolution,
                         (key[2] - kKeyOffset + 0.5) * resolution);
}
/// False if `p` lies outside the tree's ±32768 voxels.
inline bool keyOf(const Eigen::Vector3d& p, double inv_resolution, octomap::OcTreeKey& key) {
  for (int i = 0; i < 3; ++i) {
    const double k = std::floor(p[i] * inv_resolution) + kKeyOffset;
    if (!(k >= 0.0 && k < 65536.0)) return false;  // also rejects NaN
    key[i] = static_cast<octomap::key_type>(k);
  }
  return true;
}

/// Separating-axis test of an axis-aligned box (centre m, half sizes h) against an oriented box
/// (centre c, unit axes A as columns, half sizes e). Touching counts as overlap.
inline bool aabbOverlapsObb(const Eigen::Vector3d& m, const Eigen::Vector3d& h,
                            const Eigen::Vector3d& c, const Eigen::Matrix3d& A,
                            const Eigen::Vector3d& e, const Eigen::Matrix3d& absA) {
  const Eigen::Vector3d t = c - m;
  for (int i = 0; i < 3; ++i)
    if (std::abs(t[i]) > h[i] + absA.row(i).dot(e)) return false;
  for (int j = 0; j < 3; ++j)
    if (std::abs(t.dot(A.col(j))) > absA.col(j).dot(h) + e[j]) return false;
  for (int i = 0; i < 3; ++i) {
    const int i1 = (i + 1) % 3, i2 = (i + 2) % 3;
    for (int j = 0; j < 3; ++j) {
      const int j1 = (j + 1) % 3, j2 = (j + 2) % 3;
      const double ra = h[i1] * absA(i2, j) + h[i2] * absA(i1, j);
      const double rb = e[j1] * absA(i, j2) + e[j2] * absA(i, j1);
      if (std::abs(t[i2] * A(i1, j) - t[i1] * A(i2, j)) > ra + rb) return false;
    }
  }
  return true;
}

struct MapState {
  explicit MapState(const SurfaceMapConfig& c);
  ~MapState();

  SurfaceMapConfig config;
  mapping_detail::SurfaceOcTree tree;
  std::vector<MapPlane> planes;                       ///< index = id
  std::vector<mapping_detail::PlaneMoments> moments;  ///< index = id
  std::vector<Eigen::Isometry3d> trajectory;
  int frames = 0;
  std::unique_ptr<mapping_detail::FrameIntegrator> integrator;  ///< buffers, made on first use

  /// Makes a new plane with the next id.
  MapPlane& newPlane();
  int resolve(int id) const;
  /// Relabels every voxel of plane `from` to `to` and records the merge.
  void mergePlanes(int from, int to);
  SurfaceVoxel toVoxel(const mapping_detail::SurfaceNode& node,
                       const octomap::OcTreeKey& key) const;
  bool occupied(const mapping_detail::SurfaceNode& node) const {
    return node.getLogOdds() >= tree.occupancyThresholdLog();
  }
};

}  // namespace mapping_detail

/// Applies the config's occupancy parameters to a tree.
void configureTree(mapping_detail::SurfaceOcTree& tree, const SurfaceMapConfig& config);
/// Validates a configuration; throws InputError naming the bad key.
void validateConfig(const SurfaceMapConfig& config);

}  // namespace ferroclimb

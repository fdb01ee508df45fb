// SurfaceMap: construction, integration entry points and the planner's queries.

#include "ferroclimb/mapping/surface_map.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>

#include "ferroclimb/core/errors.h"
#include "frame_integrator.h"
#include "surface_map_impl.h"

namespace ferroclimb {

using mapping_detail::aabbOverlapsObb;
using mapping_detail::MapState;
using mapping_detail::SurfaceNode;
using mapping_detail::SurfaceOcTree;
using octomap::OcTreeKey;

namespace mapping_detail {

void refitPlane(MapPlane& plane, const PlaneMoments& m, const Eigen::Vector3d& n_side) {
  if (m.count < 3.0) return;
  const Eigen::Vector3d mean = m.sum / m.count;
  const Eigen::Matrix3d cov = m.sum_outer / m.count - mean * mean.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(cov);
  Eigen::Vector3d n = solver.eigenvectors().col(0);
  // Points along a strip (two small eigenvalues) do not fix the normal: keep the given side's.
  if (solver.eigenvalues()(1) < 4.0 * solver.eigenvalues()(0) + 1e-12) n = n_side;
  if (n.dot(n_side) < 0.0) n = -n;
  plane.n_world = n.normalized();
  plane.centroid_world = mean;
  plane.d = -plane.n_world.dot(mean);
}

}  // namespace mapping_detail

void validateConfig(const SurfaceMapConfig& c) {
  auto bad = [](const std::string& key, const std::string& why) {
    throw InputError("SurfaceMapConfig: " + key + ": " + why);
  };
  if (!(c.resolution_m >= 0.001 && c.resolution_m <= 1.0))
    bad("resolution_m", "must be 0.001..1 m");
  if (!(c.prob_hit > 0.5 && c.prob_hit < 1.0)) bad("prob_hit", "must be in (0.5, 1)");
  if (!(c.prob_miss > 0.0 && c.prob_miss < 0.5)) bad("prob_miss", "must be in (0, 0.5)");
  if (!(c.occupancy_threshold > 0.0 && c.occupancy_threshold < 1.0))
    bad("occupancy_threshold", "must be in (0, 1)");
  if (!(c.clamp_min > 0.0 && c.clamp_min < c.occupancy_threshold))
    bad("clamp_min", "must be in (0, occupancy_threshold)");
  if (!(c.clamp_max > c.occupancy_threshold && c.clamp_max < 1.0))
    bad("clamp_max", "must be in (occupancy_threshold, 1)");
  if (!(c.max_range_m > 0.0)) bad("max_range_m", "must be positive");
  if (!(c.max_range_unlabelled_m > 0.0)) bad("max_range_unlabelled_m", "must be positive");
  if (!(c.label_tolerance_m >= 0.0)) bad("label_tolerance_m", "must not be negative");
  if (!(c.label_tolerance_per_m2 >= 0.0)) bad("label_tolerance_per_m2", "must not be negative");
  if (c.pixel_stride < 0) bad("pixel_stride", "must be 0 (adaptive) or positive");
  if (c.min_points_per_voxel < 1) bad("min_points_per_voxel", "must be at least 1");
  if (!(c.min_plane_fraction > 0.0 && c.min_plane_fraction <= 1.0))
    bad("min_plane_fraction", "must be in (0, 1]");
  if (!(c.unlabelled_quality >= 0.0 && c.unlabelled_quality <= 1.0))
    bad("unlabelled_quality", "must be in 0..1");
  if (!(c.carve_margin_m >= 0.0)) bad("carve_margin_m", "must not be negative");
  if (!(c.carve_min_cell_m > 0.0)) bad("carve_min_cell_m", "must be positive");
  if (!(c.carve_fine_depth_m >= 0.0)) bad("carve_fine_depth_m", "must not be negative");
  if (!(c.carve_max_cell_m >= c.carve_min_cell_m))
    bad("carve_max_cell_m", "must be at least carve_min_cell_m");
  if (!(c.plane_normal_tolerance_deg > 0.0 && c.plane_normal_tolerance_deg < 90.0))
    bad("plane_normal_tolerance_deg", "must be in (0, 90)");
  if (!(c.plane_offset_tolerance_m > 0.0)) bad("plane_offset_tolerance_m", "must be positive");
  if (!(c.plane_gap_m >= 0.0)) bad("plane_gap_m", "must not be negative");
}

void configureTree(SurfaceOcTree& tree, const SurfaceMapConfig& c) {
  tree.setProbHit(c.prob_hit);
  tree.setProbMiss(c.prob_miss);
  tree.setOccupancyThres(c.occupancy_threshold);
  tree.setClampingThresMin(c.clamp_min);
  tree.setClampingThresMax(c.clamp_max);
}

MapState::MapState(const SurfaceMapConfig& c) : config(c), tree(c.resolution_m) {
  configureTree(tree, config);
}
MapState::~MapState() = default;

MapPlane& MapState::newPlane() {
  MapPlane plane;
  plane.id = static_cast<int>(planes.size());
  planes.push_back(plane);
  moments.emplace_back();
  return planes.back();
}

int MapState::resolve(int id) const {
  // Merges point from younger to older ids, so a chain ends.
  while (id >= 0 && id < static_cast<int>(planes.size()) && planes[id].merged_into >= 0)
    id = planes[id].merged_into;
  return id;
}

void MapState::mergePlanes(int from, int to) {
  tree.forEachNodeMutable([&](SurfaceNode& node, const OcTreeKey&, unsigned) {
    if (node.plane_id == from) node.plane_id = to;
  });
  moments[to].add(moments[from]);
  moments[from] = {};
  planes[to].frames += planes[from].frames;
  planes[from].merged_into = to;
  mapping_detail::refitPlane(planes[to], moments[to], planes[to].n_world);
}

SurfaceVoxel MapState::toVoxel(const SurfaceNode& node, const OcTreeKey& key) const {
  const double res = tree.getResolution();
  SurfaceVoxel v;
  v.center_world = mapping_detail::voxelCenter(key, res);
  const double scale = res / 254.0;
  v.surface_point_world =
      v.center_world + Eigen::Vector3d(node.offset[0], node.offset[1], node.offset[2]) * scale;
  v.n_world = Eigen::Vector3d(node.n[0], node.n[1], node.n[2]);
  v.quality = node.quality;
  v.plane_id = resolve(node.plane_id);
  v.observations = node.observations;
  v.occupancy = node.getOccupancy();
  return v;
}

// --- construction ---

SurfaceMap::SurfaceMap(const SurfaceMapConfig& config) {
  validateConfig(config);
  impl_ = std::make_unique<MapState>(config);
}
SurfaceMap::~SurfaceMap() = default;
SurfaceMap::SurfaceMap(SurfaceMap&&) noexcept = default;
SurfaceMap& SurfaceMap::operator=(SurfaceMap&&) noexcept = default;

IntegrationStats SurfaceMap::integrate(const Cloud& cloud_camera,
                                       const Eigen::Isometry3d& T_world_camera,
                                       const PlaneSegmentation& seg,
                                       const std::vector<double>& plane_quality) {
  if (!impl_->integrator) impl_->integrator = std::make_unique<mapping_detail::FrameIntegrator>();
  return impl_->integrator->integrate(*impl_, cloud_camera, T_world_camera, seg, plane_quality,
                                      nullptr);
}

IntegrationStats SurfaceMap::integrate(const Cloud& cloud_camera,
                                       const Eigen::Isometry3d& T_world_camera,
                                       const PlaneSegmentation& seg,
                                       const std::vector<double>& plane_quality,
                                       const CameraInfo& camera) {
  if (!impl_->integrator) impl_->integrator = std::make_unique<mapping_detail::FrameIntegrator>();
  return impl_->integrator->integrate(*impl_, cloud_camera, T_world_camera, seg, plane_quality,
                                      &camera);
}

// --- queries ---

namespace {

constexpr int kDepth = 16;

/// Keys of the voxels whose centres lie in [lo, hi] along one axis (empty if lo > hi).
void keyRange(double lo, double hi, double res, int& k0, int& k1) {
  k0 = static_cast<int>(std::ceil(lo / res - 0.5)) + mapping_detail::kKeyOffset;
  k1 = static_cast<int>(std::floor(hi / res - 0.5)) + mapping_detail::kKeyOffset;
  k0 = std::max(k0, 0);
  k1 = std::min(k1, 65535);
}

struct KeyBox {
  int lo[3], hi[3];
  bool empty() const { return lo[0] > hi[0] || lo[1] > hi[1] || lo[2] > hi[2]; }
  bool overlapsCell(const OcTreeKey& kmin, unsigned depth) const {
    const int size = 1 << (kDepth - depth);
    for (int i = 0; i < 3; ++i)
      if (int(kmin[i]) > hi[i] || int(kmin[i]) + size - 1 < lo[i]) return false;
    return true;
  }
};

OcTreeKey childKey(const OcTreeKey& kmin, unsigned depth, unsigned i) {
  const unsigned half = 1u << (kDepth - depth - 1);
  OcTreeKey k = kmin;
  if (i & 1) k[0] += half;
  if (i & 2) k[1] += half;
  if (i & 4) k[2] += half;
  return k;
}

}  // namespace

void SurfaceMap::surfaceVoxels(const Eigen::AlignedBox3d& region, std::vector<SurfaceVoxel>& out,
                               double min_quality) const {
  out.clear();
  const MapState& m = *impl_;
  const SurfaceNode* root = m.tree.rootNode();
  if (!root || region.isEmpty()) return;
  const double res = m.tree.getResolution();
  KeyBox box;
  for (int i = 0; i < 3; ++i) keyRange(region.min()[i], region.max()[i], res, box.lo[i], box.hi[i]);
  if (box.empty()) return;
  const float occ = m.tree.occupancyThresholdLog();
  struct Walk {
    const MapState& m;
    const KeyBox& box;
    float occ;
    double min_quality;
    std::vector<SurfaceVoxel>& out;
    void operator()(const SurfaceNode* node, const OcTreeKey& kmin, unsigned depth) const {
      if (!box.overlapsCell(kmin, depth) || node->getLogOdds() < occ) return;
      if (!m.tree.nodeHasChildren(node)) {
        if (!node->hasSurface() || node->quality < min_quality) return;
        // A pruned block of identical occupied voxels: every voxel of it in the box.
        const int size = 1 << (kDepth - depth);
        int lo[3], hi[3];
        for (int i = 0; i < 3; ++i) {
          lo[i] = std::max<int>(kmin[i], box.lo[i]);
          hi[i] = std::min<int>(kmin[i] + size - 1, box.hi[i]);
        }
        for (int z = lo[2]; z <= hi[2]; ++z)
          for (int y = lo[1]; y <= hi[1]; ++y)
            for (int x = lo[0]; x <= hi[0]; ++x)
              out.push_back(m.toVoxel(*node, OcTreeKey(x, y, z)));
        return;
      }
      for (unsigned i = 0; i < 8; ++i)
        if (m.tree.nodeChildExists(node, i))
          (*this)(m.tree.getNodeChild(node, i), childKey(kmin, depth, i), depth + 1);
    }
  };
  Walk{m, box, occ, min_quality, out}(root, OcTreeKey(0, 0, 0), 0);
}

std::vector<SurfaceVoxel> SurfaceMap::surfaceVoxels(const Eigen::AlignedBox3d& region,
                                                    double min_quality) const {
  std::vector<SurfaceVoxel> out;
  surfaceVoxels(region, out, min_quality);
  return out;
}

std::vector<SurfaceVoxel> SurfaceMap::allSurfaceVoxels() const {
  const double big = 0.5 * impl_->tree.getResolution() * 65536.0;
  return surfaceVoxels(
      Eigen::AlignedBox3d(Eigen::Vector3d::Constant(-big), Eigen::Vector3d::Constant(big)));
}

std::optional<SurfaceVoxel> SurfaceMap::nearestSurface(const Eigen::Vector3d& p,
                                                       double radius_m) const {
  const MapState& m = *impl_;
  const SurfaceNode* root = m.tree.rootNode();
  if (!root || !(radius_m >= 0.0) || !p.allFinite()) return std::nullopt;
  const double res = m.tree.getResolution();
  KeyBox box;
  for (int i = 0; i < 3; ++i) keyRange(p[i] - radius_m, p[i] + radius_m, res, box.lo[i], box.hi[i]);
  if (box.empty()) return std::nullopt;
  const float occ = m.tree.occupancyThresholdLog();
  double best_d2 = radius_m * radius_m;
  const SurfaceNode* best = nullptr;
  OcTreeKey best_key;
  // Squared distance from p to the nearest voxel centre a cell could hold.
  auto cellDist2 = [&](const OcTreeKey& kmin, unsigned depth) {
    const int size = 1 << (kDepth - depth);
    double d2 = 0.0;
    for (int i = 0; i < 3; ++i) {
      const double lo = (int(kmin[i]) - mapping_detail::kKeyOffset + 0.5) * res;
      const double hi = lo + (size - 1) * res;
      const double d = p[i] < lo ? lo - p[i] : (p[i] > hi ? p[i] - hi : 0.0);
      d2 += d * d;
    }
    return d2;
  };
  struct Walk {
    const MapState& m;
    const KeyBox& box;
    float occ;
    const Eigen::Vector3d& p;
    double res;
    double& best_d2;
    const SurfaceNode*& best;
    OcTreeKey& best_key;
    decltype(cellDist2)& dist2;
    void operator()(const SurfaceNode* node, const OcTreeKey& kmin, unsigned depth) const {
      if (node->getLogOdds() < occ || !box.overlapsCell(kmin, depth)) return;
      if (!m.tree.nodeHasChildren(node)) {
        if (!node->hasSurface()) return;
        const int size = 1 << (kDepth - depth);
        for (int z = 0; z < size; ++z)
          for (int y = 0; y < size; ++y)
            for (int x = 0; x < size; ++x) {
              const OcTreeKey k(kmin[0] + x, kmin[1] + y, kmin[2] + z);
              const double d2 = (mapping_detail::voxelCenter(k, res) - p).squaredNorm();
              if (d2 <= best_d2) {
                best_d2 = d2;
                best = node;
                best_key = k;
              }
            }
        return;
      }
      std::pair<double, unsigned> order[8];
      int n = 0;
      for (unsigned i = 0; i < 8; ++i) {
        if (!m.tree.nodeChildExists(node, i)) continue;
        const OcTreeKey ck = childKey(kmin, depth, i);
        order[n++] = {dist2(ck, depth + 1), i};
      }
      for (int a = 1; a < n; ++a)  // insertion sort: at most 8 entries
        for (int b = a; b > 0 && order[b].first < order[b - 1].first; --b)
          std::swap(order[b], order[b - 1]);
      for (int k = 0; k < n; ++k) {
        if (order[k].first > best_d2) break;
        const unsigned i = order[k].second;
        (*this)(m.tree.getNodeChild(node, i), childKey(kmin, depth, i), depth + 1);
      }
    }
  };
  Walk{m, box, occ, p, res, best_d2, best, best_key, cellDist2}(root, OcTreeKey(0, 0, 0), 0);
  if (!best) return std::nullopt;
  return m.toVoxel(*best, best_key);
}

std::optional<SurfaceVoxel> SurfaceMap::surfaceAt(const Eigen::Vector3d& p) const {
  OcTreeKey key;
  if (!mapping_detail::keyOf(p, 1.0 / impl_->tree.getResolution(), key)) return std::nullopt;
  const SurfaceNode* node = impl_->tree.findNode(key, nullptr);
  if (!node || !impl_->occupied(*node) || !node->hasSurface()) return std::nullopt;
  return impl_->toVoxel(*node, key);
}

SurfaceMap::Occupancy SurfaceMap::occupancy(const Eigen::Vector3d& p) const {
  OcTreeKey key;
  if (!mapping_detail::keyOf(p, 1.0 / impl_->tree.getResolution(), key)) return Occupancy::kUnknown;
  const SurfaceNode* node = impl_->tree.findNode(key, nullptr);
  if (!node) return Occupancy::kUnknown;
  return impl_->occupied(*node) ? Occupancy::kOccupied : Occupancy::kFree;
}

bool SurfaceMap::segmentFree(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const {
  return segmentFree(a, b, impl_->config.unknown_space);
}

bool SurfaceMap::segmentFree(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                             UnknownSpace unknown) const {
  const MapState& m = *impl_;
  const double res = m.tree.getResolution();
  const double inv_res = 1.0 / res;
  const bool unknown_free = unknown == UnknownSpace::kFree;
  const SurfaceNode* root = m.tree.rootNode();
  if (!a.allFinite() || !b.allFinite()) return false;
  if (!root) return unknown_free;
  const Eigen::Vector3d dir = b - a;
  const double len = dir.norm();
  OcTreeKey key;
  if (!mapping_detail::keyOf(a, inv_res, key) || !mapping_detail::keyOf(b, inv_res, key))
    return unknown_free;  // outside the tree: never observed
  mapping_detail::keyOf(a, inv_res, key);
  const Eigen::Vector3d d = len > 0.0 ? Eigen::Vector3d(dir / len) : Eigen::Vector3d::Zero();
  double t = 0.0;
  // Walks the cells the segment crosses, a whole pruned leaf (or unknown block) at a time.
  for (int guard = 0; guard < 4 * 65536; ++guard) {
    // The deepest node containing the key; `depth` is that of the cell deciding the answer.
    const SurfaceNode* node = root;
    unsigned depth = 0;
    bool known = true;
    while (depth < static_cast<unsigned>(kDepth) && m.tree.nodeHasChildren(node)) {
      const unsigned pos = octomap::computeChildIdx(key, kDepth - 1 - depth);
      ++depth;
      if (!m.tree.nodeChildExists(node, pos)) {
        known = false;
        break;
      }
      node = m.tree.getNodeChild(node, pos);
    }
    if (known ? m.occupied(*node) : !unknown_free) return false;
    // Leave the cell: the slab exit along the segment.
    const int size = 1 << (kDepth - depth);
    const unsigned mask = ~static_cast<unsigned>(size - 1);
    double t_exit = std::numeric_limits<double>::infinity();
    int exit_axis = -1;
    int cell_lo[3];
    for (int i = 0; i < 3; ++i) {
      cell_lo[i] = static_cast<int>(key[i] & mask);
      if (d[i] == 0.0) continue;
      const double bound = mapping_detail::keyMin(d[i] > 0 ? cell_lo[i] + size : cell_lo[i], res);
      const double ti = (bound - a[i]) / d[i];
      if (ti < t_exit) {
        t_exit = ti;
        exit_axis = i;
      }
    }
    if (exit_axis < 0 || t_exit >= len) return true;
    t = std::max(t, t_exit);
    const Eigen::Vector3d q = a + t * d;
    OcTreeKey next;
    if (!mapping_detail::keyOf(q, inv_res, next)) return unknown_free;
    // Make sure the walk moves on even when rounding puts q back into the cell: the next cell is
    // across the exit face, and along the other axes within this cell's extent (q lies on the
    // face). Where the segment crosses an edge, two axes exit at the same t; rounding q back
    // across the other one made the walk swap between the two cells beside the edge until its
    // guard gave up (and answered "not free").
    const int step = d[exit_axis] > 0 ? cell_lo[exit_axis] + size : cell_lo[exit_axis] - 1;
    if (step < 0 || step > 65535) return unknown_free;
    for (int i = 0; i < 3; ++i) {
      if (i == exit_axis) continue;
      next[i] = static_cast<octomap::key_type>(
          std::clamp<int>(next[i], cell_lo[i], cell_lo[i] + size - 1));
    }
    next[exit_axis] = static_cast<octomap::key_type>(step);
    key = next;
  }
  return false;
}

bool SurfaceMap::boxFree(const Eigen::Isometry3d& T_world_box,
                         const Eigen::Vector3d& size_m) const {
  return boxFree(T_world_box, size_m, impl_->config.unknown_space);
}

bool SurfaceMap::boxFree(const Eigen::Isometry3d& T_world_box, const Eigen::Vector3d& size_m,
                         UnknownSpace unknown) const {
  const MapState& m = *impl_;
  const bool unknown_free = unknown == UnknownSpace::kFree;
  const SurfaceNode* root = m.tree.rootNode();
  if (!T_world_box.matrix().allFinite() || !size_m.allFinite()) return false;
  if (!root) return unknown_free;
  const double res = m.tree.getResolution();
  const Eigen::Vector3d c = T_world_box.translation();
  const Eigen::Matrix3d A = T_world_box.linear();
  const Eigen::Vector3d e = 0.5 * size_m.cwiseAbs();
  const Eigen::Matrix3d absA = A.cwiseAbs().array() + 1e-12;
  const float occ = m.tree.occupancyThresholdLog();
  auto overlaps = [&](const OcTreeKey& kmin, unsigned depth) {
    const double half = 0.5 * res * double(1 << (kDepth - depth));
    const Eigen::Vector3d center(mapping_detail::keyMin(kmin[0], res) + half,
                                 mapping_detail::keyMin(kmin[1], res) + half,
                                 mapping_detail::keyMin(kmin[2], res) + half);
    return aabbOverlapsObb(center, Eigen::Vector3d::Constant(half), c, A, e, absA);
  };
  struct Walk {
    const MapState& m;
    bool unknown_free;
    float occ;
    decltype(overlaps)& overlaps_fn;
    bool operator()(const SurfaceNode* node, const OcTreeKey& kmin, unsigned depth) const {
      if (!overlaps_fn(kmin, depth)) return true;
      if (!m.tree.nodeHasChildren(node)) return node->getLogOdds() < occ;
      // Inner occupancy is the children's maximum: below the threshold nothing under it is
      // occupied, so only unknown parts could still matter.
      if (unknown_free && node->getLogOdds() < occ) return true;
      for (unsigned i = 0; i < 8; ++i) {
        const OcTreeKey ck = childKey(kmin, depth, i);
        if (m.tree.nodeChildExists(node, i)) {
          if (!(*this)(m.tree.getNodeChild(node, i), ck, depth + 1)) return false;
        } else if (!unknown_free && overlaps_fn(ck, depth + 1)) {
          return false;
        }
      }
      return true;
    }
  };
  return Walk{m, unknown_free, occ, overlaps}(root, OcTreeKey(0, 0, 0), 0);
}

const std::vector<MapPlane>& SurfaceMap::planes() const { return impl_->planes; }
int SurfaceMap::resolvePlaneId(int plane_id) const { return impl_->resolve(plane_id); }
const SurfaceMapConfig& SurfaceMap::config() const { return impl_->config; }
double SurfaceMap::resolution() const { return impl_->tree.getResolution(); }
const std::vector<Eigen::Isometry3d>& SurfaceMap::trajectory() const { return impl_->trajectory; }

MapStatistics SurfaceMap::statistics() const {
  const MapState& m = *impl_;
  MapStatistics s;
  s.nodes = m.tree.size();
  s.memory_bytes = m.tree.memoryUsage();
  s.frames = m.frames;
  for (const MapPlane& p : m.planes)
    if (p.merged_into < 0) ++s.live_planes;
  const double res = m.tree.getResolution();
  m.tree.forEachNode([&](const SurfaceNode& node, const OcTreeKey& kmin, unsigned depth) {
    if (m.tree.nodeHasChildren(&node)) return;
    const size_t count = size_t(1) << (3 * (kDepth - depth));
    if (m.occupied(node)) {
      if (!node.hasSurface()) return;
      s.surface_voxels += count;
      const double size = res * double(1 << (kDepth - depth));
      const Eigen::Vector3d lo(mapping_detail::keyMin(kmin[0], res),
                               mapping_detail::keyMin(kmin[1], res),
                               mapping_detail::keyMin(kmin[2], res));
      s.surface_bounds_world.extend(lo);
      s.surface_bounds_world.extend(lo + Eigen::Vector3d::Constant(size));
    } else {
      ++s.free_leaves;
    }
  });
  return s;
}

}  // namespace ferroclimb

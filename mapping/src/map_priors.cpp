// What the map knows without a frame: the robot's own volume (free: the robot is there) and the
// surface its feet stand on (known from contact: SurfaceMap::integrateSupport).

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <unordered_map>

#include "ferroclimb/mapping/surface_map.h"
#include "surface_map_impl.h"

namespace ferroclimb {

using mapping_detail::BatchUpdate;
using mapping_detail::MapState;
using mapping_detail::SurfaceNode;
using mapping_detail::SurfaceObservation;
using octomap::OcTreeKey;

namespace {

/// A log-odds update far below any clamping minimum: the voxel ends confidently free.
constexpr float kSetFree = -1000.f;

/// Convex hull (counter-clockwise) of 2D points, Andrew's monotone chain.
std::vector<Eigen::Vector2d> convexHull(std::vector<Eigen::Vector2d> p) {
  std::sort(p.begin(), p.end(), [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  auto cross = [](const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return (a - o).x() * (b - o).y() - (a - o).y() * (b - o).x();
  };
  std::vector<Eigen::Vector2d> h(2 * p.size());
  size_t k = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && cross(h[k - 2], h[k - 1], p[i]) <= 0.0) --k;
    h[k++] = p[i];
  }
  for (size_t i = p.size() - 1, t = k + 1; i-- > 0;) {
    while (k >= t && cross(h[k - 2], h[k - 1], p[i]) <= 0.0) --k;
    h[k++] = p[i];
  }
  h.resize(k > 1 ? k - 1 : k);
  return h;
}

/// Distance from q to the convex polygon `hull` (0 inside).
double distanceToHull(const std::vector<Eigen::Vector2d>& hull, const Eigen::Vector2d& q) {
  bool inside = hull.size() >= 3;
  double best = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < hull.size(); ++i) {
    const Eigen::Vector2d& a = hull[i];
    const Eigen::Vector2d& b = hull[(i + 1) % hull.size()];
    const Eigen::Vector2d ab = b - a;
    const double len2 = ab.squaredNorm();
    const double s = len2 > 0.0 ? std::clamp((q - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
    best = std::min(best, (q - (a + s * ab)).norm());
    if (ab.x() * (q - a).y() - ab.y() * (q - a).x() < 0.0) inside = false;
  }
  return inside ? 0.0 : best;
}

}  // namespace

int SurfaceMap::markFree(const Eigen::Isometry3d& T_world_box, const Eigen::Vector3d& size_m) {
  MapState& m = *impl_;
  const double res = m.tree.getResolution();
  const Eigen::Vector3d half = 0.5 * size_m.cwiseAbs();
  if (!half.allFinite() || !T_world_box.matrix().allFinite()) return 0;
  const Eigen::Matrix3d A = T_world_box.linear();
  const Eigen::Vector3d c = T_world_box.translation();
  const Eigen::Matrix3d absA = A.cwiseAbs();
  const Eigen::Vector3d extent = absA * half + Eigen::Vector3d::Constant(0.5 * res);
  OcTreeKey lo, hi;
  if (!mapping_detail::keyOf(c - extent, 1.0 / res, lo) ||
      !mapping_detail::keyOf(c + extent, 1.0 / res, hi)) {
    return 0;
  }
  std::vector<BatchUpdate> updates;
  for (unsigned x = lo[0]; x <= hi[0]; ++x)
    for (unsigned y = lo[1]; y <= hi[1]; ++y)
      for (unsigned z = lo[2]; z <= hi[2]; ++z) {
        const OcTreeKey key(x, y, z);
        if (mapping_detail::aabbOverlapsObb(mapping_detail::voxelCenter(key, res),
                                            Eigen::Vector3d::Constant(0.5 * res), c, A, half,
                                            absA)) {
          updates.push_back({mapping_detail::mortonCode(key), 16, kSetFree, nullptr});
        }
      }
  std::sort(updates.begin(), updates.end(),
            [](const BatchUpdate& a, const BatchUpdate& b) { return a.code < b.code; });
  m.tree.applyBatch(updates);
  return static_cast<int>(updates.size());
}

int SurfaceMap::integrateSupport(const std::vector<Eigen::Vector3d>& feet_world,
                                 const Eigen::Vector3d& n_world, double quality, double margin_m,
                                 double free_height_m) {
  MapState& m = *impl_;
  const double res = m.tree.getResolution();
  if (feet_world.size() < 3 || !(n_world.norm() > 0.5) || !std::isfinite(quality) ||
      !(margin_m >= 0.0) || !(free_height_m >= 0.0)) {
    return 0;
  }
  const Eigen::Vector3d n = n_world.normalized();
  Eigen::Vector3d p0 = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& f : feet_world) p0 += f;
  p0 /= static_cast<double>(feet_world.size());
  // Feet on more than one surface (a corner stance) give no one plane.
  for (const Eigen::Vector3d& f : feet_world) {
    if (std::abs(n.dot(f - p0)) > m.config.plane_offset_tolerance_m) return 0;
  }
  const Eigen::Vector3d u = n.unitOrthogonal();
  const Eigen::Vector3d v = n.cross(u);
  std::vector<Eigen::Vector2d> flat;
  for (const Eigen::Vector3d& f : feet_world) flat.emplace_back(u.dot(f - p0), v.dot(f - p0));
  const std::vector<Eigen::Vector2d> hull = convexHull(flat);
  Eigen::AlignedBox2d box;
  for (const Eigen::Vector2d& q : hull) box.extend(q);
  box.min().array() -= margin_m;
  box.max().array() += margin_m;

  // The map plane it belongs to: one that agrees (as frames associate), else a new one.
  const double d = -n.dot(p0);
  const double cos_tol = std::cos(m.config.plane_normal_tolerance_deg * M_PI / 180.0);
  int plane_id = -1;
  for (const MapPlane& plane : m.planes) {
    if (plane.merged_into >= 0 || !plane.planar) continue;
    if (plane.n_world.dot(n) >= cos_tol &&
        std::abs(plane.n_world.dot(p0) + plane.d) <= m.config.plane_offset_tolerance_m) {
      plane_id = plane.id;
      break;
    }
  }
  if (plane_id < 0) {
    MapPlane& plane = m.newPlane();
    plane.n_world = n;
    plane.d = d;
    plane.centroid_world = p0;
    plane_id = plane.id;
  }

  struct Cell {
    Eigen::Vector3d offset_sum = Eigen::Vector3d::Zero();
    int count = 0;
  };
  std::unordered_map<uint64_t, Cell> surface;
  std::unordered_map<uint64_t, char> above;
  const double spacing = 0.5 * res;
  const double inv_res = 1.0 / res;
  for (double a = box.min().x(); a <= box.max().x(); a += spacing) {
    for (double b = box.min().y(); b <= box.max().y(); b += spacing) {
      if (distanceToHull(hull, Eigen::Vector2d(a, b)) > margin_m) continue;
      const Eigen::Vector3d p = p0 + a * u + b * v;
      OcTreeKey key;
      if (!mapping_detail::keyOf(p, inv_res, key)) continue;
      Cell& cell = surface[mapping_detail::mortonCode(key)];
      cell.offset_sum += p - mapping_detail::voxelCenter(key, res);
      ++cell.count;
      for (double h = 1.5 * res; h <= free_height_m; h += spacing) {
        if (mapping_detail::keyOf(p + h * n, inv_res, key))
          above.emplace(mapping_detail::mortonCode(key), 0);
      }
    }
  }
  // Seen surfaces keep what the frames said; space seen occupied stays so (the robot stands over
  // the support, but what a frame saw there is not overruled by a prior).
  auto seen = [&](uint64_t code, bool* occupied) {
    const SurfaceNode* node = m.tree.findNode(mapping_detail::keyFromMorton(code), nullptr);
    *occupied = node != nullptr && m.occupied(*node);
    return node != nullptr;
  };
  std::vector<SurfaceObservation> observations;
  observations.reserve(surface.size());
  std::vector<BatchUpdate> updates;
  mapping_detail::PlaneMoments& moments = m.moments[plane_id];
  for (const auto& [code, cell] : surface) {
    bool occupied = false;
    if (seen(code, &occupied) && occupied) continue;
    SurfaceObservation obs;
    obs.plane_id = plane_id;
    obs.has_normal = true;
    obs.quality = static_cast<float>(std::clamp(quality, 0.0, 1.0));
    const Eigen::Vector3d offset = cell.offset_sum / cell.count;
    for (int k = 0; k < 3; ++k) {
      obs.n_world[k] = static_cast<float>(n[k]);
      obs.offset[k] = static_cast<float>(offset[k]);
    }
    observations.push_back(obs);
    updates.push_back({code, 16, m.tree.clampingMaxLog(), &observations.back()});
    moments.add(mapping_detail::voxelCenter(mapping_detail::keyFromMorton(code), res) + offset);
  }
  const int inserted = static_cast<int>(updates.size());
  for (const auto& [code, unused] : above) {
    bool occupied = false;
    if (surface.count(code) > 0 || seen(code, &occupied)) continue;  // unknown space only
    updates.push_back({code, 16, kSetFree, nullptr});
  }
  std::sort(updates.begin(), updates.end(),
            [](const BatchUpdate& a, const BatchUpdate& b) { return a.code < b.code; });
  m.tree.applyBatch(updates);
  if (m.planes[plane_id].frames > 0) refitPlane(m.planes[plane_id], moments, n);
  return inserted;
}

}  // namespace ferroclimb

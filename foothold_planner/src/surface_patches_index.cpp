#include "surface_patches_index.h"

#include <algorithm>
#include <cmath>

namespace ferroclimb::planner_detail {
namespace {

bool insidePolygon(const std::vector<Eigen::Vector2d>& poly, const Eigen::Vector2d& q) {
  bool inside = false;
  for (size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const Eigen::Vector2d& a = poly[i];
    const Eigen::Vector2d& b = poly[j];
    if ((a.y() > q.y()) != (b.y() > q.y()) &&
        q.x() < (b.x() - a.x()) * (q.y() - a.y()) / (b.y() - a.y()) + a.x())
      inside = !inside;
  }
  return inside;
}

Eigen::Vector2d closestOnBoundary(const std::vector<Eigen::Vector2d>& poly,
                                  const Eigen::Vector2d& q) {
  Eigen::Vector2d best = poly.front();
  double best_d2 = (q - best).squaredNorm();
  for (size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const Eigen::Vector2d a = poly[j], ab = poly[i] - poly[j];
    const double l2 = ab.squaredNorm();
    const double t = l2 > 0 ? std::clamp((q - a).dot(ab) / l2, 0.0, 1.0) : 0.0;
    const Eigen::Vector2d c = a + t * ab;
    const double d2 = (q - c).squaredNorm();
    if (d2 < best_d2) {
      best_d2 = d2;
      best = c;
    }
  }
  return best;
}

// √(12 λ_min) of the second moments of the polygon's area about its centroid: a w × l rectangle's
// min(w, l).
double minorExtent(const std::vector<Eigen::Vector2d>& poly) {
  double a = 0.0, cx = 0.0, cy = 0.0, ixx = 0.0, iyy = 0.0, ixy = 0.0;
  for (size_t i = 0, n = poly.size(); i < n; ++i) {
    const Eigen::Vector2d& p = poly[i];
    const Eigen::Vector2d& q = poly[(i + 1) % n];
    const double c = p.x() * q.y() - q.x() * p.y();
    a += c;
    cx += (p.x() + q.x()) * c;
    cy += (p.y() + q.y()) * c;
    ixx += (p.x() * p.x() + p.x() * q.x() + q.x() * q.x()) * c;
    iyy += (p.y() * p.y() + p.y() * q.y() + q.y() * q.y()) * c;
    ixy += (p.x() * q.y() + 2.0 * p.x() * p.y() + 2.0 * q.x() * q.y() + q.x() * p.y()) * c;
  }
  a *= 0.5;
  if (std::abs(a) < 1e-12) return 0.0;
  cx /= 6.0 * a;
  cy /= 6.0 * a;
  const double sxx = ixx / (12.0 * a) - cx * cx;
  const double syy = iyy / (12.0 * a) - cy * cy;
  const double sxy = ixy / (24.0 * a) - cx * cy;
  const double mid = 0.5 * (sxx + syy);
  const double lambda_min = mid - std::sqrt(0.25 * (sxx - syy) * (sxx - syy) + sxy * sxy);
  return std::sqrt(12.0 * std::max(0.0, lambda_min));
}

}  // namespace

SurfacePatchIndex::SurfacePatchIndex(const std::vector<SurfacePatch>& patches) {
  for (const SurfacePatch& sp : patches) {
    if (sp.boundary_world.size() < 3) continue;
    IndexedPatch p;
    p.plane_id = sp.plane_id;
    p.n_world = sp.n_world.normalized();
    p.d = sp.d;
    p.origin_world = sp.centroid_world - (p.n_world.dot(sp.centroid_world) + p.d) * p.n_world;
    const Eigen::Vector3d ref =
        std::abs(p.n_world.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
    p.u_world = (ref - ref.dot(p.n_world) * p.n_world).normalized();
    p.v_world = p.n_world.cross(p.u_world);
    for (const Eigen::Vector3d& b : sp.boundary_world) {
      const Eigen::Vector3d r = b - p.origin_world;
      p.boundary.emplace_back(r.dot(p.u_world), r.dot(p.v_world));
      p.bounds_world.extend(b);
    }
    p.quality = sp.mean_quality;
    p.minor_extent_m = minorExtent(p.boundary);
    patches_.push_back(std::move(p));
  }
}

bool SurfacePatchIndex::contains(const IndexedPatch& patch, const Eigen::Vector3d& p_world) {
  const Eigen::Vector3d r = p_world - patch.origin_world;
  return insidePolygon(patch.boundary, {r.dot(patch.u_world), r.dot(patch.v_world)});
}

void SurfacePatchIndex::closestPoints(const Eigen::Vector3d& p_world, double radius_m,
                                      std::vector<PatchPoint>& out) const {
  out.clear();
  for (const IndexedPatch& patch : patches_) {
    const double signed_d = patch.n_world.dot(p_world) + patch.d;
    if (signed_d < -0.02 || signed_d > radius_m) continue;  // behind the steel, or too far
    if (patch.bounds_world.exteriorDistance(p_world) > radius_m) continue;
    const Eigen::Vector3d r = p_world - patch.origin_world;
    Eigen::Vector2d q(r.dot(patch.u_world), r.dot(patch.v_world));
    if (!insidePolygon(patch.boundary, q)) q = closestOnBoundary(patch.boundary, q);
    const Eigen::Vector3d c = patch.origin_world + q.x() * patch.u_world + q.y() * patch.v_world;
    const double dist = (c - p_world).norm();
    if (dist <= radius_m) out.push_back({&patch, c, dist});
  }
}

}  // namespace ferroclimb::planner_detail

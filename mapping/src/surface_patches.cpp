// Planar surface patches with polygon boundaries: the surface voxels of each map plane (or of each
// planar facet of a curved one), fitted with a plane, drawn into an image on that plane (4 pixels
// per voxel, each voxel a disc that closes the gaps between voxels of a tilted plane) whose
// connected components' contours are the outer boundaries and holes.

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <map>
#include <opencv2/imgproc.hpp>
#include <tuple>
#include <unordered_map>

#include "ferroclimb/mapping/surface_map.h"
#include "surface_map_impl.h"

namespace ferroclimb {
namespace {

double signedArea(const std::vector<Eigen::Vector2d>& poly) {
  double a = 0.0;
  for (size_t i = 0, n = poly.size(); i < n; ++i) {
    const Eigen::Vector2d& p = poly[i];
    const Eigen::Vector2d& q = poly[(i + 1) % n];
    a += p.x() * q.y() - q.x() * p.y();
  }
  return 0.5 * a;
}

// Mean and covariance of the voxels' surface points.
struct PointFit {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
};
PointFit fitPoints(const std::vector<SurfaceVoxel>& voxels) {
  PointFit f;
  for (const SurfaceVoxel& v : voxels) f.mean += v.surface_point_world;
  f.mean /= double(voxels.size());
  for (const SurfaceVoxel& v : voxels) {
    const Eigen::Vector3d d = v.surface_point_world - f.mean;
    f.cov += d * d.transpose();
  }
  f.cov /= double(voxels.size());
  return f;
}

// The plane normal of a point set (the covariance's least eigenvector, towards `n_side`), or
// `n_side` when the points lie along a line (no plane is defined).
Eigen::Vector3d planeNormal(const Eigen::Matrix3d& cov, const Eigen::Vector3d& n_side) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(cov);
  Eigen::Vector3d n = solver.eigenvectors().col(0);
  if (solver.eigenvalues()(1) < 4.0 * solver.eigenvalues()(0) + 1e-12) n = n_side;
  if (n.dot(n_side) < 0.0) n = -n;
  return n.normalized();
}

// Splits the voxels of a curved surface into planar facets by region growing over the voxel grid
// (26-neighbourhood): from the first voxel not yet in a facet, a voxel joins while its surface
// point lies within `tolerance_m` of the facet's plane (refitted to its voxels as it grows) and its
// normal within `max_angle_rad` of the facet's. Voxels are taken in a fixed order (by grid index),
// so the facets do not depend on the octree's traversal.
std::vector<std::vector<SurfaceVoxel>> splitIntoFacets(std::vector<SurfaceVoxel> voxels, double res,
                                                       double tolerance_m, double max_angle_rad) {
  auto cell = [&](const Eigen::Vector3d& c) {
    return Eigen::Vector3i(static_cast<int>(std::floor(c.x() / res)),
                           static_cast<int>(std::floor(c.y() / res)),
                           static_cast<int>(std::floor(c.z() / res)));
  };
  auto key = [](const Eigen::Vector3i& k) {
    return (static_cast<int64_t>(k.x() & 0x1FFFFF) << 42) |
           (static_cast<int64_t>(k.y() & 0x1FFFFF) << 21) | static_cast<int64_t>(k.z() & 0x1FFFFF);
  };
  std::sort(voxels.begin(), voxels.end(), [&](const SurfaceVoxel& a, const SurfaceVoxel& b) {
    const Eigen::Vector3i ka = cell(a.center_world), kb = cell(b.center_world);
    return std::tie(ka.x(), ka.y(), ka.z()) < std::tie(kb.x(), kb.y(), kb.z());
  });
  std::unordered_map<int64_t, int> at;
  at.reserve(voxels.size() * 2);
  for (size_t i = 0; i < voxels.size(); ++i) at[key(cell(voxels[i].center_world))] = int(i);

  const double cos_max = std::cos(max_angle_rad);
  std::vector<int> facet_of(voxels.size(), -1);
  std::vector<std::vector<SurfaceVoxel>> facets;
  std::vector<int> queue;
  for (size_t seed = 0; seed < voxels.size(); ++seed) {
    if (facet_of[seed] >= 0 || !voxels[seed].hasNormal()) continue;
    const int id = static_cast<int>(facets.size());
    std::vector<int> members{int(seed)};
    facet_of[seed] = id;
    Eigen::Vector3d n = voxels[seed].n_world.normalized();
    Eigen::Vector3d n_sum = n;
    Eigen::Vector3d p_sum = voxels[seed].surface_point_world;
    Eigen::Matrix3d pp_sum = p_sum * p_sum.transpose();
    Eigen::Vector3d c = p_sum;
    size_t next_refit = 4;
    queue.assign(1, int(seed));
    for (size_t head = 0; head < queue.size(); ++head) {
      const Eigen::Vector3i k = cell(voxels[queue[head]].center_world);
      for (int dx = -1; dx <= 1; ++dx)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dz = -1; dz <= 1; ++dz) {
            const auto it = at.find(key(k + Eigen::Vector3i(dx, dy, dz)));
            if (it == at.end() || facet_of[it->second] >= 0) continue;
            const SurfaceVoxel& v = voxels[it->second];
            if (std::abs(n.dot(v.surface_point_world - c)) > tolerance_m) continue;
            if (v.hasNormal() && v.n_world.normalized().dot(n) < cos_max) continue;
            facet_of[it->second] = id;
            members.push_back(it->second);
            queue.push_back(it->second);
            if (v.hasNormal()) n_sum += v.n_world.normalized();
            p_sum += v.surface_point_world;
            pp_sum += v.surface_point_world * v.surface_point_world.transpose();
            if (members.size() >= next_refit) {
              const double m = double(members.size());
              c = p_sum / m;
              n = planeNormal(pp_sum / m - c * c.transpose(), n_sum.normalized());
              next_refit = members.size() + std::max<size_t>(4, members.size() / 4);
            }
          }
    }
    std::vector<SurfaceVoxel> facet;
    facet.reserve(members.size());
    for (int i : members) facet.push_back(voxels[i]);
    facets.push_back(std::move(facet));
  }
  return facets;
}

// Patches of one set of voxels on one plane: the fitted plane, the outline image, its connected
// components.
void patchesOf(int plane_id, const std::vector<SurfaceVoxel>& voxels, const Eigen::Vector3d& n_side,
               bool facet, double res, const PatchExtractionOptions& options,
               std::vector<SurfacePatch>& patches) {
  if (static_cast<int>(voxels.size()) < options.min_voxels) return;
  // Plane of the voxels' surface points, on the side of `n_side`.
  const PointFit fit = fitPoints(voxels);
  const Eigen::Vector3d& mean = fit.mean;
  const Eigen::Vector3d n = planeNormal(fit.cov, n_side);
  // Right-handed basis (u, v, n): counter-clockwise in (u, v) is counter-clockwise seen from
  // the free side.
  const Eigen::Vector3d u = n.unitOrthogonal();
  const Eigen::Vector3d w = n.cross(u);

  constexpr int kPixelsPerVoxel = 4;
  const double pixel = res / kPixelsPerVoxel;
  double xmin = 1e300, ymin = 1e300, xmax = -1e300, ymax = -1e300;
  std::vector<Eigen::Vector2d> uv(voxels.size());
  for (size_t i = 0; i < voxels.size(); ++i) {
    const Eigen::Vector3d d = voxels[i].surface_point_world - mean;
    uv[i] = Eigen::Vector2d(d.dot(u), d.dot(w));
    xmin = std::min(xmin, uv[i].x());
    xmax = std::max(xmax, uv[i].x());
    ymin = std::min(ymin, uv[i].y());
    ymax = std::max(ymax, uv[i].y());
  }
  const int border = 2 * kPixelsPerVoxel;
  const int width = static_cast<int>(std::ceil((xmax - xmin) / pixel)) + 2 * border + 1;
  const int height = static_cast<int>(std::ceil((ymax - ymin) / pixel)) + 2 * border + 1;
  if (width > 20000 || height > 20000) return;  // a plane spanning kilometres: not a patch
  auto toPixel = [&](const Eigen::Vector2d& p) {
    return cv::Point(static_cast<int>(std::lround((p.x() - xmin) / pixel)) + border,
                     static_cast<int>(std::lround((p.y() - ymin) / pixel)) + border);
  };
  cv::Mat mask = cv::Mat::zeros(height, width, CV_8U);
  // A disc of 0.75 voxel joins neighbours up to 1.5 voxels apart (a 45° plane's voxels).
  const int radius = static_cast<int>(std::lround(0.75 * kPixelsPerVoxel));
  for (const Eigen::Vector2d& p : uv) cv::circle(mask, toPixel(p), radius, 255, cv::FILLED);
  std::vector<std::vector<cv::Point>> contours;
  std::vector<cv::Vec4i> hierarchy;
  cv::findContours(mask, contours, hierarchy, cv::RETR_CCOMP, cv::CHAIN_APPROX_SIMPLE);

  // Which component each voxel belongs to: fill each outer contour with its index.
  cv::Mat index = cv::Mat::zeros(height, width, CV_32S);
  for (int c = 0; c < static_cast<int>(contours.size()); ++c)
    if (hierarchy[c][3] < 0) cv::drawContours(index, contours, c, c + 1, cv::FILLED);
  std::map<int, std::vector<size_t>> members;
  for (size_t i = 0; i < uv.size(); ++i) {
    const cv::Point px = toPixel(uv[i]);
    const int c = index.at<int>(px) - 1;
    if (c >= 0) members[c].push_back(i);
  }

  auto toWorld = [&](const cv::Point& px) {
    const double x = (px.x - border) * pixel + xmin, y = (px.y - border) * pixel + ymin;
    return Eigen::Vector2d(x, y);
  };
  auto polygon = [&](const std::vector<cv::Point>& contour, bool ccw) {
    std::vector<cv::Point> simple;
    cv::approxPolyDP(contour, simple, options.simplify_voxels * kPixelsPerVoxel, true);
    std::vector<Eigen::Vector2d> poly;
    poly.reserve(simple.size());
    for (const cv::Point& px : simple) poly.push_back(toWorld(px));
    if ((signedArea(poly) > 0.0) != ccw) std::reverse(poly.begin(), poly.end());
    return poly;
  };
  auto lift = [&](const std::vector<Eigen::Vector2d>& poly) {
    std::vector<Eigen::Vector3d> out;
    out.reserve(poly.size());
    for (const Eigen::Vector2d& p : poly) out.push_back(mean + p.x() * u + p.y() * w);
    return out;
  };

  for (const auto& [c, idx] : members) {
    if (static_cast<int>(idx.size()) < options.min_voxels) continue;
    SurfacePatch patch;
    patch.plane_id = plane_id;
    patch.facet = facet;
    patch.voxels = static_cast<int>(idx.size());
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    double q_sum = 0.0, q_min = 1.0;
    for (size_t i : idx) {
      centroid += voxels[i].surface_point_world;
      q_sum += voxels[i].quality;
      q_min = std::min(q_min, voxels[i].quality);
    }
    patch.centroid_world = centroid / double(idx.size());
    patch.n_world = n;
    patch.d = -n.dot(patch.centroid_world);
    double sq = 0.0;
    for (size_t i : idx) {
      const double e = n.dot(voxels[i].surface_point_world) + patch.d;
      sq += e * e;
    }
    patch.rms_m = std::sqrt(sq / double(idx.size()));
    patch.mean_quality = q_sum / double(idx.size());
    patch.min_quality = q_min;
    const std::vector<Eigen::Vector2d> outer = polygon(contours[c], true);
    if (outer.size() < 3) continue;  // a strip one voxel wide: an edge, not a patch
    patch.boundary_world = lift(outer);
    double area = std::abs(signedArea(outer));
    for (int h = hierarchy[c][2]; h >= 0; h = hierarchy[h][0]) {
      const std::vector<Eigen::Vector2d> hole = polygon(contours[h], false);
      if (hole.size() < 3) continue;
      area -= std::abs(signedArea(hole));
      patch.holes_world.push_back(lift(hole));
    }
    patch.area_m2 = std::max(0.0, area);
    patches.push_back(std::move(patch));
  }
}

}  // namespace

std::vector<SurfacePatch> SurfaceMap::extractPatches(const PatchExtractionOptions& options) const {
  const double res = resolution();
  std::map<int, std::vector<SurfaceVoxel>> by_plane;
  for (SurfaceVoxel& v : allSurfaceVoxels()) {
    if (v.plane_id < 0) continue;
    const MapPlane& plane = impl_->planes[v.plane_id];
    if (plane.merged_into >= 0) continue;
    by_plane[v.plane_id].push_back(std::move(v));
  }

  std::vector<SurfacePatch> patches;
  const double max_angle = options.facet_max_angle_deg * 3.14159265358979323846 / 180.0;
  for (auto& [plane_id, voxels] : by_plane) {
    if (static_cast<int>(voxels.size()) < options.min_voxels) continue;
    const MapPlane& plane = impl_->planes[plane_id];
    if (plane.planar) {
      // A plane whose voxels lie flat (RMS within half the tolerance) is one plane.
      const PointFit fit = fitPoints(voxels);
      const double rms = std::sqrt(
          std::max(0.0, Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(fit.cov).eigenvalues()(0)));
      if (rms <= 0.5 * options.flatness_tolerance_m) {
        patchesOf(plane_id, voxels, plane.n_world, false, res, options, patches);
        continue;
      }
    }
    for (const std::vector<SurfaceVoxel>& facet :
         splitIntoFacets(std::move(voxels), res, options.flatness_tolerance_m, max_angle)) {
      if (static_cast<int>(facet.size()) < options.min_voxels) continue;
      Eigen::Vector3d n_side = Eigen::Vector3d::Zero();
      for (const SurfaceVoxel& v : facet)
        if (v.hasNormal()) n_side += v.n_world.normalized();
      patchesOf(plane_id, facet, n_side.normalized(), true, res, options, patches);
    }
  }
  return patches;
}

}  // namespace ferroclimb

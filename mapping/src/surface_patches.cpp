// Planar surface patches with polygon boundaries: the surface voxels of each map plane, fitted
// with a plane, drawn into an image on that plane (4 pixels per voxel, each voxel a disc that
// closes the gaps between voxels of a tilted plane) whose connected components' contours are the
// outer boundaries and holes.

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <map>
#include <opencv2/imgproc.hpp>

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

}  // namespace

std::vector<SurfacePatch> SurfaceMap::extractPatches(const PatchExtractionOptions& options) const {
  const double res = resolution();
  std::map<int, std::vector<SurfaceVoxel>> by_plane;
  for (SurfaceVoxel& v : allSurfaceVoxels()) {
    if (v.plane_id < 0) continue;
    const MapPlane& plane = impl_->planes[v.plane_id];
    if (!plane.planar || plane.merged_into >= 0) continue;
    by_plane[v.plane_id].push_back(std::move(v));
  }

  std::vector<SurfacePatch> patches;
  for (const auto& [plane_id, voxels] : by_plane) {
    if (static_cast<int>(voxels.size()) < options.min_voxels) continue;
    // Plane of the voxels' surface points, on the side of the map plane's normal.
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const SurfaceVoxel& v : voxels) mean += v.surface_point_world;
    mean /= double(voxels.size());
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (const SurfaceVoxel& v : voxels) {
      const Eigen::Vector3d d = v.surface_point_world - mean;
      cov += d * d.transpose();
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(cov / double(voxels.size()));
    const Eigen::Vector3d n_side = impl_->planes[plane_id].n_world;
    Eigen::Vector3d n = solver.eigenvectors().col(0);
    if (solver.eigenvalues()(1) < 4.0 * solver.eigenvalues()(0) + 1e-12) n = n_side;
    if (n.dot(n_side) < 0.0) n = -n;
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
    if (width > 20000 || height > 20000) continue;  // a plane spanning kilometres: not a patch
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
  return patches;
}

}  // namespace ferroclimb

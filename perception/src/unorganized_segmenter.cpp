#include "ferroclimb/perception/unorganized_segmenter.h"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Shape_detection/Region_growing/Region_growing.h>
#include <CGAL/Shape_detection/Region_growing/Region_growing_on_point_set.h>
#include <CGAL/pca_estimate_normals.h>
#include <CGAL/property_map.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <set>
#include <unordered_map>

#include "moments.h"
#include "segment_geometry.h"

namespace ferroclimb {

using perception_internal::fitPlane;
using perception_internal::Moments;

namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point3 = Kernel::Point_3;
using Vector3 = Kernel::Vector_3;
using PointWithNormal = std::pair<Point3, Vector3>;
using InputRange = std::vector<PointWithNormal>;
using PointMap = CGAL::First_of_pair_property_map<PointWithNormal>;
using NormalMap = CGAL::Second_of_pair_property_map<PointWithNormal>;
using NeighborQuery =
    CGAL::Shape_detection::Point_set::K_neighbor_query<Kernel, InputRange, PointMap>;
using RegionType =
    CGAL::Shape_detection::Point_set::Least_squares_plane_fit_region<Kernel, InputRange, PointMap,
                                                                     NormalMap>;
using Sorting =
    CGAL::Shape_detection::Point_set::Least_squares_plane_fit_sorting<Kernel, InputRange,
                                                                      NeighborQuery, PointMap>;
using RegionGrowing =
    CGAL::Shape_detection::Region_growing<InputRange, NeighborQuery, RegionType, Sorting::Seed_map>;

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

struct VoxelKey {
  int64_t x, y, z;
  bool operator==(const VoxelKey& o) const { return x == o.x && y == o.y && z == o.z; }
};
struct VoxelHash {
  size_t operator()(const VoxelKey& k) const {
    return size_t(k.x * 73856093) ^ size_t(k.y * 19349663) ^ size_t(k.z * 83492791);
  }
};

}  // namespace

PlaneSegmentation segmentUnorganized(const pcl::PointCloud<pcl::PointXYZ>& cloud,
                                     const UnorganizedSegmenterConfig& cfg) {
  const auto t_start = Clock::now();
  PlaneSegmentation out;
  out.width = static_cast<int>(cloud.size());
  out.height = 1;
  out.labels.assign(cloud.size(), -1);
  auto sigma = [&](double z) { return cfg.noise_a_m + cfg.noise_b_per_m * z * z; };

  // 1. Voxel grid: each voxel keeps its points' moments; the voxel centroids are what regions grow
  // over.
  auto t0 = Clock::now();
  std::vector<int> valid;
  valid.reserve(cloud.size());
  for (size_t i = 0; i < cloud.size(); ++i) {
    const auto& p = cloud.points[i];
    if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z))
      valid.push_back(static_cast<int>(i));
  }
  if (valid.size() < size_t(cfg.min_region_voxels)) return out;
  // Depth of the bulk of the cloud, for the noise-scaled tolerances.
  std::vector<double> depths;
  for (size_t i = 0; i < valid.size(); i += std::max<size_t>(1, valid.size() / 2000)) {
    depths.push_back(std::abs(cloud.points[valid[i]].z));
  }
  std::nth_element(depths.begin(), depths.begin() + depths.size() / 2, depths.end());
  const double median_z = depths[depths.size() / 2];
  // Voxels no smaller than the noise, so that normals from a dozen neighbours see the surface, not
  // the noise.
  double voxel = cfg.voxel_m > 0 ? cfg.voxel_m : std::max(0.005, 1.5 * sigma(median_z));
  std::unordered_map<VoxelKey, int, VoxelHash> voxel_of;
  std::vector<int> point_voxel(cloud.size(), -1);
  for (;; voxel *= 2.0) {
    voxel_of.clear();
    for (int i : valid) {
      const auto& p = cloud.points[i];
      const VoxelKey k{int64_t(std::floor(p.x / voxel)), int64_t(std::floor(p.y / voxel)),
                       int64_t(std::floor(p.z / voxel))};
      point_voxel[i] = voxel_of.emplace(k, static_cast<int>(voxel_of.size())).first->second;
    }
    if (cfg.voxel_m > 0 || voxel_of.size() <= 150000) break;
  }
  std::vector<Moments> voxel_moments(voxel_of.size());
  for (int i : valid) {
    const auto& p = cloud.points[i];
    voxel_moments[point_voxel[i]].add(p.x, p.y, p.z);
  }
  InputRange points(voxel_of.size());
  for (size_t v = 0; v < points.size(); ++v) {
    const Eigen::Vector3d c = voxel_moments[v].mean();
    points[v].first = Point3(c.x(), c.y(), c.z());
  }
  out.timing_ms["voxels"] = msSince(t0);

  // 2. Normals by PCA over k neighbours, turned toward the sensor at the origin.
  t0 = Clock::now();
  CGAL::pca_estimate_normals<CGAL::Sequential_tag>(
      points, cfg.k_neighbors, CGAL::parameters::point_map(PointMap()).normal_map(NormalMap()));
  for (auto& pn : points) {
    if (pn.second * (pn.first - CGAL::ORIGIN) > 0) pn.second = -pn.second;
  }
  out.timing_ms["normals"] = msSince(t0);

  // 3. Region growing with a plane-fit criterion; seeds in order of local planarity.
  t0 = Clock::now();
  const double distance_tol = std::max(voxel, cfg.distance_factor * sigma(median_z));
  NeighborQuery neighbors(points, static_cast<size_t>(cfg.k_neighbors), PointMap());
  RegionType region_type(points, distance_tol, cfg.max_angle_deg,
                         static_cast<size_t>(cfg.min_region_voxels), PointMap(), NormalMap());
  Sorting sorting(points, neighbors, PointMap());
  sorting.sort();
  RegionGrowing growing(points, neighbors, region_type, sorting.seed_map());
  std::vector<std::vector<std::size_t>> regions;
  growing.detect(std::back_inserter(regions));
  out.timing_ms["grow"] = msSince(t0);

  // 4. Merge adjacent regions on one plane: noisy normals far from the sensor split a surface into
  // pieces.
  t0 = Clock::now();
  std::vector<int> voxel_region(points.size(), -1);
  for (size_t r = 0; r < regions.size(); ++r) {
    for (size_t v : regions[r]) voxel_region[v] = static_cast<int>(r);
  }
  std::vector<std::vector<std::size_t>> voxel_neighbors(points.size());
  std::set<std::pair<int, int>> adjacent;
  for (size_t v = 0; v < points.size(); ++v) {
    neighbors(v, voxel_neighbors[v]);
    const int a = voxel_region[v];
    if (a < 0) continue;
    for (size_t w : voxel_neighbors[v]) {
      const int b = voxel_region[w];
      if (b >= 0 && b != a) adjacent.emplace(std::min(a, b), std::max(a, b));
    }
  }
  std::vector<int> parent(regions.size());
  std::vector<Moments> region_moments(regions.size());
  std::vector<size_t> region_voxels(regions.size());
  for (size_t r = 0; r < regions.size(); ++r) {
    parent[r] = static_cast<int>(r);
    for (size_t v : regions[r]) region_moments[r].add(voxel_moments[v]);
    region_voxels[r] = regions[r].size();
  }
  auto root = [&](int r) {
    while (parent[r] != r) r = parent[r] = parent[parent[r]];
    return r;
  };
  const double merge_cos = std::cos(cfg.merge_angle_deg * 3.14159265358979323846 / 180.0);
  for (bool merged = true; merged;) {
    merged = false;
    for (const auto& [ra, rb] : adjacent) {
      int a = root(ra), b = root(rb);
      if (a == b) continue;
      if (region_moments[a].n < region_moments[b].n) std::swap(a, b);
      const auto fa = fitPlane(region_moments[a]), fb = fitPlane(region_moments[b]);
      if (fa.normal.dot(fb.normal) < merge_cos) continue;
      const double tol = std::max(voxel, cfg.distance_factor * sigma(std::abs(fb.centroid.z())) /
                                             std::sqrt(std::max(1.0, double(region_voxels[b]))));
      if (std::abs(fa.normal.dot(fb.centroid) + fa.d) > std::max(tol, 0.01)) continue;
      parent[b] = a;
      region_moments[a].add(region_moments[b]);
      region_voxels[a] += region_voxels[b];
      merged = true;
    }
  }
  out.timing_ms["merge"] = msSince(t0);

  // 5. Planes, and every point to the nearest plane of its voxel's neighbourhood within tolerance.
  t0 = Clock::now();
  std::vector<int> plane_of_root(regions.size(), -1);
  std::vector<perception_internal::PlaneFit> fits;
  for (size_t r = 0; r < regions.size(); ++r) {
    if (root(static_cast<int>(r)) != static_cast<int>(r)) continue;
    plane_of_root[r] = static_cast<int>(fits.size());
    fits.push_back(fitPlane(region_moments[r]));
  }
  std::vector<int> voxel_plane(points.size(), -1);
  for (size_t v = 0; v < points.size(); ++v) {
    if (voxel_region[v] >= 0) voxel_plane[v] = plane_of_root[root(voxel_region[v])];
  }
  std::vector<Moments> plane_moments(fits.size());
  std::vector<int> candidates;
  for (int i : valid) {
    const size_t v = point_voxel[i];
    candidates.clear();
    if (voxel_plane[v] >= 0) candidates.push_back(voxel_plane[v]);
    for (size_t w : voxel_neighbors[v]) {
      const int p = voxel_plane[w];
      if (p >= 0 && std::find(candidates.begin(), candidates.end(), p) == candidates.end())
        candidates.push_back(p);
    }
    const auto& pt = cloud.points[i];
    const Eigen::Vector3d q(pt.x, pt.y, pt.z);
    double best = std::max(voxel, cfg.distance_factor * sigma(std::abs(q.z())));
    for (int p : candidates) {
      const double dist = std::abs(fits[p].normal.dot(q) + fits[p].d);
      if (dist <= best) {
        best = dist;
        out.labels[i] = p;
      }
    }
    if (out.labels[i] >= 0) plane_moments[out.labels[i]].add(q.x(), q.y(), q.z());
  }
  std::vector<int> final_id(fits.size(), -1);
  for (size_t p = 0; p < fits.size(); ++p) {
    if (plane_moments[p].n < cfg.min_plane_fraction * valid.size()) continue;
    const auto fit = fitPlane(plane_moments[p]);
    PlaneSegment seg;
    seg.id = static_cast<int>(out.planes.size());
    final_id[p] = seg.id;
    seg.normal = fit.normal;
    seg.d = fit.d;
    seg.centroid = fit.centroid;
    seg.inliers = static_cast<int>(plane_moments[p].n);
    seg.rms_m = fit.rms;
    seg.mean_depth_m = fit.centroid.z();
    out.planes.push_back(seg);
  }
  for (auto& l : out.labels) {
    if (l >= 0) l = final_id[l];
  }
  for (auto& vp : voxel_plane) {
    if (vp >= 0) vp = final_id[vp];
  }
  // Area: occupied cells of a voxel-sized grid on each plane; boundary: the convex hull there.
  const size_t P = out.planes.size();
  std::vector<Eigen::Vector3d> e1(P), e2(P);
  std::vector<std::set<std::pair<int, int>>> cells(P);
  std::vector<std::vector<cv::Point2f>> flat(P);
  for (size_t p = 0; p < P; ++p) {
    const Eigen::Vector3d& n = out.planes[p].normal;
    e1[p] = (std::abs(n.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY())
                .cross(n)
                .normalized();
    e2[p] = n.cross(e1[p]);
  }
  for (size_t v = 0; v < points.size(); ++v) {
    const int p = voxel_plane[v];
    if (p < 0) continue;
    const Eigen::Vector3d r = voxel_moments[v].mean() - out.planes[p].centroid;
    const double s = r.dot(e1[p]), t = r.dot(e2[p]);
    cells[p].emplace(int(std::floor(s / voxel)), int(std::floor(t / voxel)));
    flat[p].emplace_back(static_cast<float>(s), static_cast<float>(t));
  }
  for (size_t p = 0; p < P; ++p) {
    PlaneSegment& seg = out.planes[p];
    seg.area_m2 = cells[p].size() * voxel * voxel;
    if (flat[p].size() < 3) continue;
    std::vector<cv::Point2f> hull;
    cv::convexHull(flat[p], hull);
    for (const auto& h : hull)
      seg.boundary.push_back(seg.centroid + double(h.x) * e1[p] + double(h.y) * e2[p]);
  }
  out.timing_ms["planes"] = msSince(t0);

  // 6. Corners between planes whose voxels are neighbours.
  t0 = Clock::now();
  std::vector<std::vector<Eigen::Vector3d>> contacts(P * P);
  for (size_t v = 0; v < points.size(); ++v) {
    const int a = voxel_plane[v];
    if (a < 0) continue;
    for (size_t w : voxel_neighbors[v]) {
      const int b = voxel_plane[w];
      if (b <= a) continue;
      contacts[size_t(a) * P + b].push_back(0.5 *
                                            (voxel_moments[v].mean() + voxel_moments[w].mean()));
    }
  }
  for (size_t a = 0; a < P; ++a) {
    for (size_t b = a + 1; b < P; ++b) {
      const auto& c = contacts[a * P + b];
      if (c.size() < 5) continue;
      if (auto line = perception_internal::cornerBetween(out.planes[a], out.planes[b], c,
                                                         cfg.corner_min_angle_deg)) {
        out.corners.push_back(*line);
      }
    }
  }
  out.timing_ms["corners"] = msSince(t0);
  out.timing_ms["total"] = msSince(t_start);
  return out;
}

}  // namespace ferroclimb

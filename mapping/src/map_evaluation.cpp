#include "ferroclimb/mapping/map_evaluation.h"

#include <algorithm>
#include <cmath>
#include <unordered_set>

namespace ferroclimb {
namespace {

uint64_t packCell(const Eigen::Vector3d& p, double inv_res) {
  const auto k = [&](double v) {
    return static_cast<uint64_t>(static_cast<int64_t>(std::floor(v * inv_res)) + (1 << 20)) &
           0x1FFFFF;
  };
  return k(p.x()) | (k(p.y()) << 21) | (k(p.z()) << 42);
}

}  // namespace

SurfaceAccuracy evaluateSurfaceAccuracy(const std::vector<SurfaceVoxel>& voxels, double resolution,
                                        const SceneMesh& mesh,
                                        const std::vector<Eigen::Vector3d>& observed_truth_world,
                                        bool oriented) {
  SurfaceAccuracy acc;
  acc.voxels = voxels.size();
  const double inv_res = 1.0 / resolution;

  // Coverage: every truth voxel with a map voxel in its 26-neighbourhood.
  std::unordered_set<uint64_t> map_cells;
  map_cells.reserve(voxels.size() * 2);
  for (const SurfaceVoxel& v : voxels) map_cells.insert(packCell(v.center_world, inv_res));
  std::unordered_set<uint64_t> truth_cells;
  truth_cells.reserve(observed_truth_world.size());
  size_t covered = 0;
  for (const Eigen::Vector3d& p : observed_truth_world) {
    const uint64_t cell = packCell(p, inv_res);
    if (!truth_cells.insert(cell).second) continue;
    bool hit = false;
    for (int dz = -1; dz <= 1 && !hit; ++dz)
      for (int dy = -1; dy <= 1 && !hit; ++dy)
        for (int dx = -1; dx <= 1 && !hit; ++dx)
          hit =
              map_cells.count(packCell(p + resolution * Eigen::Vector3d(dx, dy, dz), inv_res)) > 0;
    if (hit) ++covered;
  }
  acc.truth_voxels = truth_cells.size();
  acc.coverage = truth_cells.empty() ? 0.0 : double(covered) / double(truth_cells.size());

  // Precision and normals.
  size_t close = 0, wrong_side = 0;
  std::vector<double> errors;
  errors.reserve(voxels.size());
  for (const SurfaceVoxel& v : voxels) {
    // The voxel's surface point, not its centre: a 2 cm plate's voxel centre lies midway between
    // its two faces.
    if (mesh.distance(v.center_world) > resolution) continue;
    const SurfacePoint sp = mesh.closestPoint(v.surface_point_world);
    ++close;
    if (!v.hasNormal()) continue;
    const double c = v.n_world.normalized().dot(sp.normal_world);
    if (oriented && c < 0.0) ++wrong_side;
    const double angle = std::acos(std::clamp(oriented ? c : std::abs(c), -1.0, 1.0));
    errors.push_back(angle * 180.0 / M_PI);
  }
  acc.precision = voxels.empty() ? 0.0 : double(close) / double(voxels.size());
  acc.normals = errors.size();
  if (!errors.empty()) {
    std::sort(errors.begin(), errors.end());
    auto quantile = [&](double q) {
      return errors[std::min(errors.size() - 1,
                             size_t(std::lround(q * double(errors.size() - 1))))];
    };
    acc.normal_error_median_deg = quantile(0.5);
    acc.normal_error_p95_deg = quantile(0.95);
    double sum = 0.0;
    for (double e : errors) sum += e;
    acc.normal_error_mean_deg = sum / double(errors.size());
    acc.wrong_side_fraction = double(wrong_side) / double(errors.size());
  }
  return acc;
}

}  // namespace ferroclimb

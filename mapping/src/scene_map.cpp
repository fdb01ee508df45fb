// SurfaceMap::fromScene: a map of a scene's true surfaces, so that the planner can be tested apart
// from perception.

#include <algorithm>
#include <cmath>
#include <limits>
#include <unordered_map>

#include "ferroclimb/mapping/surface_map.h"
#include "surface_map_impl.h"

namespace ferroclimb {

using mapping_detail::BatchUpdate;
using mapping_detail::MapState;
using mapping_detail::SurfaceObservation;
using octomap::OcTreeKey;

namespace {

struct FaceSample {
  int count = 0;
  Eigen::Vector3d n_sum = Eigen::Vector3d::Zero();
  Eigen::Vector3d offset_sum = Eigen::Vector3d::Zero();
};
struct VoxelSamples {
  int face[3] = {-1, -1, -1};
  FaceSample s[3];
};
/// A sample for the quality under the magnet pad: where it is, its face's normal, and the lowest
/// adhesion factor within one sample spacing of it.
struct PadSample {
  uint64_t code;
  Eigen::Vector3f p, n;
  float quality;
};

/// Signed distance to a solid (negative inside), exact for boxes and capped cylinders.
double signedDistance(const Solid& solid, const Eigen::Vector3d& p_world) {
  const Eigen::Vector3d p = solid.T_world_solid.inverse() * p_world;
  if (solid.shape == SolidShape::kBox) {
    const Eigen::Vector3d q = p.cwiseAbs() - 0.5 * solid.size_m;
    return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
  }
  const Eigen::Vector2d q(p.head<2>().norm() - solid.radius_m,
                          std::abs(p.z()) - 0.5 * solid.length_m);
  return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
}

bool insideAnySolid(const Scene& scene, const Eigen::Vector3d& p, int except) {
  for (size_t i = 0; i < scene.solids.size(); ++i)
    if (int(i) != except && signedDistance(scene.solids[i], p) < 0.0) return true;
  return false;
}

/// Calls f(point_world, normal_world, face) for samples of every face of a solid, `spacing` apart
/// or closer, edges included.
template <typename F>
void sampleSolid(const Solid& solid, double spacing, F&& f) {
  const Eigen::Isometry3d& T = solid.T_world_solid;
  const Eigen::Matrix3d R = T.linear();
  auto steps = [&](double length) { return std::max(1, int(std::ceil(length / spacing))); };
  if (solid.shape == SolidShape::kBox) {
    const Eigen::Vector3d h = 0.5 * solid.size_m;
    for (int face = 0; face < 6; ++face) {
      const int k = face / 2;
      const double sign = (face % 2 == 0) ? 1.0 : -1.0;
      const int a = (k + 1) % 3, b = (k + 2) % 3;
      const int na = steps(2 * h[a]), nb = steps(2 * h[b]);
      const Eigen::Vector3d n_world = R.col(k) * sign;
      for (int i = 0; i <= na; ++i)
        for (int j = 0; j <= nb; ++j) {
          Eigen::Vector3d p = Eigen::Vector3d::Zero();
          p[k] = sign * h[k];
          p[a] = -h[a] + 2 * h[a] * i / na;
          p[b] = -h[b] + 2 * h[b] * j / nb;
          f(T * p, n_world, face);
        }
    }
    return;
  }
  const double r = solid.radius_m, half_len = 0.5 * solid.length_m;
  const int n_around = steps(2 * M_PI * r);
  const int n_along = steps(solid.length_m);
  for (int i = 0; i < n_around; ++i) {
    const double phi = 2 * M_PI * i / n_around;
    const Eigen::Vector3d radial(std::cos(phi), std::sin(phi), 0.0);
    for (int j = 0; j <= n_along; ++j) {
      const Eigen::Vector3d p =
          r * radial + Eigen::Vector3d(0, 0, -half_len + solid.length_m * j / n_along);
      f(T * p, R * radial, 0);
    }
  }
  const int n_rings = steps(r);
  for (int cap = 1; cap <= 2; ++cap) {
    const double z = cap == 1 ? half_len : -half_len;
    const Eigen::Vector3d n_world = R.col(2) * (cap == 1 ? 1.0 : -1.0);
    f(T * Eigen::Vector3d(0, 0, z), n_world, cap);
    for (int ring = 1; ring <= n_rings; ++ring) {
      const double rr = r * ring / n_rings;
      const int n = steps(2 * M_PI * rr);
      for (int i = 0; i < n; ++i) {
        const double phi = 2 * M_PI * i / n;
        f(T * Eigen::Vector3d(rr * std::cos(phi), rr * std::sin(phi), z), n_world, cap);
      }
    }
  }
}

}  // namespace

SurfaceMap SurfaceMap::fromScene(const SceneMesh& mesh, const AdhesionModel& adhesion,
                                 double resolution_m, double free_margin_m) {
  SurfaceMapConfig config;
  config.resolution_m = resolution_m;
  return fromScene(mesh, adhesion, config, free_margin_m);
}

SurfaceMap SurfaceMap::fromScene(const SceneMesh& mesh, const AdhesionModel& adhesion,
                                 const SurfaceMapConfig& config, double free_margin_m) {
  SurfaceMap map(config);
  MapState& m = *map.impl_;
  const Scene& scene = mesh.scene();
  const double res = m.tree.getResolution();
  const double inv_res = 1.0 / res;

  // Planes: one per face, id = global face id.
  for (const SceneFace& face : mesh.faces()) {
    MapPlane& plane = m.newPlane();
    plane.planar = face.planar;
    plane.n_world = face.planar ? face.normal_world : face.axis_world;
    plane.d = face.planar ? face.d : 0.0;
  }

  // Samples at half the resolution reach every voxel a face passes through.
  const double spacing = 0.5 * res;
  std::unordered_map<uint64_t, VoxelSamples> voxels;
  voxels.reserve(1 << 16);
  std::vector<PadSample> pad_samples;
  for (size_t s = 0; s < scene.solids.size(); ++s) {
    const Solid& solid = scene.solids[s];
    sampleSolid(solid, spacing, [&](const Eigen::Vector3d& p, const Eigen::Vector3d& n, int face) {
      // A face under another solid (a wall's top under the ceiling) is not a surface.
      if (insideAnySolid(scene, p + 0.25 * res * n, -1)) return;
      OcTreeKey key;
      if (!mapping_detail::keyOf(p, inv_res, key)) return;
      // Every point of the face lies within one spacing of a sample: the lowest factor of the
      // patches that reach that far is the lowest anywhere around the sample.
      double quality = adhesion.factor(solid.material);
      for (const ConditionPatch& patch : solid.patches)
        if ((p - patch.center_world).norm() <= patch.radius_m + spacing)
          quality = std::min(quality, adhesion.factor(solid.material, &patch.condition));
      const int id = mesh.faceId(static_cast<int>(s), face);
      const uint64_t code = mapping_detail::mortonCode(key);
      VoxelSamples& v = voxels[code];
      for (int k = 0; k < 3; ++k) {
        if (v.face[k] != id && v.face[k] >= 0) continue;
        v.face[k] = id;
        FaceSample& fs = v.s[k];
        ++fs.count;
        fs.n_sum += n;
        fs.offset_sum += p - mapping_detail::voxelCenter(key, res);
        break;
      }
      pad_samples.push_back({code, p.cast<float>(), n.cast<float>(), static_cast<float>(quality)});
      m.moments[id].add(p);
    });
  }
  // The quality under the magnet pad: a foot planned in a voxel stands at a point of the voxel,
  // so its pad covers only surface within pad_radius_m of the voxel's cube. A voxel's quality is
  // the lowest factor of the samples within that distance plus one spacing (every point under
  // the pad has a sample of its face that near) whose face is within 45° of the voxel's normal
  // (the pad lies flat on its face; the checker counts faces within 30°). Lower than or equal to
  // the true lowest factor under the pad wherever the foot stands in the voxel.
  std::sort(pad_samples.begin(), pad_samples.end(),
            [](const PadSample& a, const PadSample& b) { return a.code < b.code; });
  struct SampleRange {
    size_t begin, end;
    float min_quality;
  };
  std::unordered_map<uint64_t, SampleRange> sample_ranges;
  sample_ranges.reserve(voxels.size());
  for (size_t i = 0; i < pad_samples.size();) {
    size_t j = i;
    float q = 1.0f;
    for (; j < pad_samples.size() && pad_samples[j].code == pad_samples[i].code; ++j)
      q = std::min(q, pad_samples[j].quality);
    sample_ranges[pad_samples[i].code] = {i, j, q};
    i = j;
  }
  const double reach = adhesion.pad_radius_m + spacing;
  const int reach_voxels = static_cast<int>(std::ceil(reach / res));
  std::vector<OcTreeKey> offsets;  // key offsets (+reach_voxels) of voxels whose cube is in reach
  for (int dx = -reach_voxels; dx <= reach_voxels; ++dx)
    for (int dy = -reach_voxels; dy <= reach_voxels; ++dy)
      for (int dz = -reach_voxels; dz <= reach_voxels; ++dz) {
        const Eigen::Vector3d gap(std::max(0, std::abs(dx) - 1), std::max(0, std::abs(dy) - 1),
                                  std::max(0, std::abs(dz) - 1));
        if (gap.norm() * res <= reach)
          offsets.emplace_back(dx + reach_voxels, dy + reach_voxels, dz + reach_voxels);
      }
  const float cos_pad_face = static_cast<float>(std::cos(45.0 * M_PI / 180.0));
  auto padQuality = [&](uint64_t code, const Eigen::Vector3d& n_voxel) {
    const OcTreeKey key = mapping_detail::keyFromMorton(code);
    const Eigen::Vector3d lo(mapping_detail::keyMin(key[0], res),
                             mapping_detail::keyMin(key[1], res),
                             mapping_detail::keyMin(key[2], res));
    const Eigen::AlignedBox3f cube(lo.cast<float>(),
                                   (lo + Eigen::Vector3d::Constant(res)).cast<float>());
    const Eigen::Vector3f n = n_voxel.cast<float>();
    const float reach2 = static_cast<float>(reach * reach);
    float best = std::numeric_limits<float>::infinity();
    for (const OcTreeKey& o : offsets) {
      const int kx = key[0] + o[0] - reach_voxels, ky = key[1] + o[1] - reach_voxels,
                kz = key[2] + o[2] - reach_voxels;
      if (kx < 0 || ky < 0 || kz < 0 || kx > 65535 || ky > 65535 || kz > 65535) continue;
      const auto it = sample_ranges.find(mapping_detail::mortonCode(OcTreeKey(kx, ky, kz)));
      if (it == sample_ranges.end() || it->second.min_quality >= best) continue;
      for (size_t i = it->second.begin; i < it->second.end; ++i) {
        const PadSample& ps = pad_samples[i];
        if (ps.quality >= best || ps.n.dot(n) < cos_pad_face) continue;
        if (cube.squaredExteriorDistance(ps.p) <= reach2) best = ps.quality;
      }
    }
    return std::isfinite(best) ? best : 0.0f;
  };
  for (MapPlane& plane : m.planes)
    if (m.moments[plane.id].count > 0)
      plane.centroid_world = m.moments[plane.id].sum / m.moments[plane.id].count;

  std::vector<uint64_t> codes;
  codes.reserve(voxels.size());
  for (const auto& [code, v] : voxels) codes.push_back(code);
  std::sort(codes.begin(), codes.end());
  std::vector<SurfaceObservation> observations;
  observations.reserve(codes.size());
  std::vector<BatchUpdate> hits;
  hits.reserve(codes.size());
  const float occupied_log = m.tree.clampingMaxLog();
  // Where the robot is meant to be: a plate thinner than a voxel puts both its faces into one
  // voxel, which holds one normal; it keeps the face on the robot's side.
  std::vector<Eigen::Vector3d> robot_positions;
  for (const SceneStance& st : scene.stances) robot_positions.push_back(st.base_position_world);
  for (const SceneGoal& g : scene.goals) robot_positions.push_back(g.base_position_world);
  auto facingRobot = [&](const FaceSample& fs, const Eigen::Vector3d& center) {
    const Eigen::Vector3d n = fs.n_sum.normalized();
    const Eigen::Vector3d p = center + fs.offset_sum / fs.count;
    int k = 0;
    for (const Eigen::Vector3d& q : robot_positions) k += n.dot(q - p) > 0.0;
    return k;
  };
  for (uint64_t code : codes) {
    const VoxelSamples& v = voxels[code];
    const Eigen::Vector3d center =
        mapping_detail::voxelCenter(mapping_detail::keyFromMorton(code), res);
    int best = 0;
    for (int k = 1; k < 3; ++k) {
      if (v.face[k] < 0) continue;
      const bool opposite = v.s[k].n_sum.dot(v.s[best].n_sum) < 0.0;
      const int a = opposite ? facingRobot(v.s[k], center) : 0;
      const int b = opposite ? facingRobot(v.s[best], center) : 0;
      if (a > b || (a == b && v.s[k].count > v.s[best].count)) best = k;
    }
    const FaceSample& fs = v.s[best];
    SurfaceObservation obs;
    obs.plane_id = v.face[best];
    obs.has_normal = true;
    const Eigen::Vector3d n = fs.n_sum.normalized();
    const Eigen::Vector3d offset = fs.offset_sum / fs.count;
    for (int k = 0; k < 3; ++k) {
      obs.n_world[k] = static_cast<float>(n[k]);
      obs.offset[k] = static_cast<float>(offset[k]);
    }
    obs.quality = padQuality(code, n);
    observations.push_back(obs);
    hits.push_back({code, 16, occupied_log, &observations.back()});
  }

  // Free space: every cell of the grown bounds outside all solids, coarse where possible.
  std::vector<BatchUpdate> free_cells;
  const float free_log = m.tree.clampingMinLog();
  Eigen::AlignedBox3d bounds;
  for (const Eigen::Vector3d& v : mesh.vertices()) bounds.extend(v);
  if (free_margin_m > 0.0 && !bounds.isEmpty()) {
    bounds.min().array() -= free_margin_m;
    bounds.max().array() += free_margin_m;
    const unsigned top_depth = 10;  // cells of 64 voxels
    const unsigned cell_keys = 1u << (16 - top_depth);
    auto containsSurface = [&](uint64_t code, unsigned depth) {
      const uint64_t end = code + (uint64_t(1) << (3 * (16 - depth)));
      auto it = std::lower_bound(codes.begin(), codes.end(), code);
      return it != codes.end() && *it < end;
    };
    struct Recurse {
      const Scene& scene;
      const Eigen::AlignedBox3d& bounds;
      double res;
      float free_log;
      decltype(containsSurface)& contains;
      std::vector<BatchUpdate>& out;
      void operator()(const OcTreeKey& kmin, unsigned depth) const {
        const double size = res * double(1u << (16 - depth));
        const Eigen::Vector3d lo(mapping_detail::keyMin(kmin[0], res),
                                 mapping_detail::keyMin(kmin[1], res),
                                 mapping_detail::keyMin(kmin[2], res));
        const Eigen::AlignedBox3d cell(lo, lo + Eigen::Vector3d::Constant(size));
        if (!cell.intersects(bounds)) return;
        const bool inside_bounds = bounds.contains(cell);
        const Eigen::Vector3d c = cell.center();
        const double half_diag = 0.5 * size * std::sqrt(3.0);
        double sdf = std::numeric_limits<double>::infinity();
        for (const Solid& solid : scene.solids) {
          const double d = signedDistance(solid, c);
          if (d < -half_diag) return;  // inside a solid: unknown, as for a sensor
          sdf = std::min(sdf, d);
        }
        const uint64_t code = mapping_detail::mortonCode(kmin);
        if (inside_bounds && sdf > half_diag && !contains(code, depth)) {
          out.push_back({code, static_cast<uint8_t>(depth), free_log, nullptr});
          return;
        }
        if (depth >= 16) return;
        const unsigned half_keys = 1u << (16 - depth - 1);
        for (unsigned i = 0; i < 8; ++i) {
          OcTreeKey child = kmin;
          if (i & 1) child[0] += half_keys;
          if (i & 2) child[1] += half_keys;
          if (i & 4) child[2] += half_keys;
          (*this)(child, depth + 1);
        }
      }
    };
    Recurse recurse{scene, bounds, res, free_log, containsSurface, free_cells};
    OcTreeKey kmin_all, kmax_all;
    if (mapping_detail::keyOf(bounds.min(), inv_res, kmin_all) &&
        mapping_detail::keyOf(bounds.max(), inv_res, kmax_all)) {
      std::vector<std::pair<uint64_t, OcTreeKey>> tops;
      for (unsigned z = kmin_all[2] / cell_keys * cell_keys; z <= kmax_all[2]; z += cell_keys)
        for (unsigned y = kmin_all[1] / cell_keys * cell_keys; y <= kmax_all[1]; y += cell_keys)
          for (unsigned x = kmin_all[0] / cell_keys * cell_keys; x <= kmax_all[0]; x += cell_keys) {
            const OcTreeKey k(x, y, z);
            tops.emplace_back(mapping_detail::mortonCode(k), k);
          }
      std::sort(tops.begin(), tops.end(),
                [](const auto& a, const auto& b) { return a.first < b.first; });
      for (const auto& [code, key] : tops) recurse(key, top_depth);
    }
  }

  std::vector<BatchUpdate> batch;
  batch.reserve(hits.size() + free_cells.size());
  std::merge(hits.begin(), hits.end(), free_cells.begin(), free_cells.end(),
             std::back_inserter(batch),
             [](const BatchUpdate& a, const BatchUpdate& b) { return a.code < b.code; });
  m.tree.applyBatch(batch);
  return map;
}

}  // namespace ferroclimb

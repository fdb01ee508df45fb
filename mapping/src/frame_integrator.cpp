#include "frame_integrator.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace ferroclimb::mapping_detail {
namespace {

constexpr uint64_t kEmptyCode = ~0ull;

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

inline uint64_t packKey(const octomap::OcTreeKey& k) {
  return uint64_t(k[0]) | (uint64_t(k[1]) << 16) | (uint64_t(k[2]) << 32);
}
inline octomap::OcTreeKey unpackKey(uint64_t p) {
  return octomap::OcTreeKey(static_cast<octomap::key_type>(p & 0xFFFF),
                            static_cast<octomap::key_type>((p >> 16) & 0xFFFF),
                            static_cast<octomap::key_type>((p >> 32) & 0xFFFF));
}
inline uint32_t hashPacked(uint64_t p, int bits) {
  return static_cast<uint32_t>((p * 0x9E3779B97F4A7C15ull) >> (64 - bits));
}
inline int fastFloor(float v) {
  const int i = static_cast<int>(v);
  return i - (v < static_cast<float>(i));
}

/// A plane of the frame, in the camera and the world frame.
struct FramePlane {
  Eigen::Vector3f n_camera = Eigen::Vector3f::UnitZ();
  float d_camera = 0.f;
  Eigen::Vector3d n_world = Eigen::Vector3d::UnitZ();
  double d_world = 0.0;
  Eigen::Vector3d centroid_world = Eigen::Vector3d::Zero();
  float quality = 0.f;
  std::vector<int> voxels;  ///< accumulators whose majority is this plane
  int map_id = -1;
};

double boxGap(const Eigen::AlignedBox3d& a, const Eigen::AlignedBox3d& b) {
  if (a.isEmpty() || b.isEmpty()) return std::numeric_limits<double>::infinity();
  Eigen::Vector3d gap;
  for (int i = 0; i < 3; ++i)
    gap[i] = std::max({0.0, a.min()[i] - b.max()[i], b.min()[i] - a.max()[i]});
  return gap.norm();
}

}  // namespace

// --- DepthPyramid ---

void DepthPyramid::build(const std::vector<float>& depth, int width, int height) {
  width_ = width;
  height_ = height;
  if (levels_.empty()) levels_.resize(1);
  Level& base = levels_[0];
  base.w = width;
  base.h = height;
  base.min = depth;
  base.max = depth;
  size_t l = 0;
  while (levels_[l].w > 1 || levels_[l].h > 1) {
    if (levels_.size() <= l + 1) levels_.emplace_back();
    const Level& src = levels_[l];
    Level& dst = levels_[l + 1];
    dst.w = (src.w + 1) / 2;
    dst.h = (src.h + 1) / 2;
    dst.min.resize(size_t(dst.w) * dst.h);
    dst.max.resize(size_t(dst.w) * dst.h);
    for (int y = 0; y < dst.h; ++y) {
      const int y0 = 2 * y, y1 = std::min(2 * y + 1, src.h - 1);
      for (int x = 0; x < dst.w; ++x) {
        const int x0 = 2 * x, x1 = std::min(2 * x + 1, src.w - 1);
        const size_t a = size_t(y0) * src.w + x0, b = size_t(y0) * src.w + x1;
        const size_t c = size_t(y1) * src.w + x0, d = size_t(y1) * src.w + x1;
        dst.min[size_t(y) * dst.w + x] =
            std::min(std::min(src.min[a], src.min[b]), std::min(src.min[c], src.min[d]));
        dst.max[size_t(y) * dst.w + x] =
            std::max(std::max(src.max[a], src.max[b]), std::max(src.max[c], src.max[d]));
      }
    }
    ++l;
  }
  levels_.resize(l + 1);
}

float DepthPyramid::levelMax(int level, int x, int y) const {
  const Level& lv = levels_[level];
  return lv.max[size_t(y) * lv.w + x];
}

void DepthPyramid::range(int u0, int v0, int u1, int v1, float& dmin, float& dmax) const {
  size_t l = 0;
  while (l + 1 < levels_.size() && (((u1 >> l) - (u0 >> l)) > 3 || ((v1 >> l) - (v0 >> l)) > 3))
    ++l;
  const Level& lv = levels_[l];
  const int x0 = u0 >> l, x1 = u1 >> l, y0 = v0 >> l, y1 = v1 >> l;
  float lo = std::numeric_limits<float>::infinity(), hi = 0.f;
  for (int y = y0; y <= y1; ++y) {
    const float* mn = lv.min.data() + size_t(y) * lv.w;
    const float* mx = lv.max.data() + size_t(y) * lv.w;
    for (int x = x0; x <= x1; ++x) {
      lo = std::min(lo, mn[x]);
      hi = std::max(hi, mx[x]);
    }
  }
  dmin = lo;
  dmax = hi;
}

// --- FrameIntegrator ---

void FrameIntegrator::clearTable() {
  if (slots_.empty()) {
    slot_bits_ = 16;
    slots_.assign(size_t(1) << slot_bits_, -1);
    accums_.reserve(size_t(1) << 15);
  } else {
    std::fill(slots_.begin(), slots_.end(), -1);
  }
  accums_.clear();
}

FrameIntegrator::Accum& FrameIntegrator::accumFor(uint64_t packed) {
  if (accums_.size() * 2 >= slots_.size()) {
    ++slot_bits_;
    slots_.assign(size_t(1) << slot_bits_, -1);
    const uint32_t mask = (1u << slot_bits_) - 1;
    for (size_t i = 0; i < accums_.size(); ++i) {
      uint32_t h = hashPacked(accums_[i].packed, slot_bits_);
      while (slots_[h] >= 0) h = (h + 1) & mask;
      slots_[h] = static_cast<int32_t>(i);
    }
  }
  const uint32_t mask = (1u << slot_bits_) - 1;
  uint32_t h = hashPacked(packed, slot_bits_);
  while (true) {
    const int32_t s = slots_[h];
    if (s < 0) {
      slots_[h] = static_cast<int32_t>(accums_.size());
      accums_.emplace_back();
      accums_.back().packed = packed;
      return accums_.back();
    }
    if (accums_[s].packed == packed) return accums_[s];
    h = (h + 1) & mask;
  }
}

const CameraInfo* FrameIntegrator::intrinsicsFor(const Cloud& cloud) {
  const int w = static_cast<int>(cloud.width), h = static_cast<int>(cloud.height);
  auto fits = [&](const CameraInfo& c) {
    if (c.width != w || c.height != h) return false;
    int checked = 0;
    const size_t n = cloud.size();
    const size_t stride = std::max<size_t>(1, n / 64);
    for (size_t i = 0; i < n && checked < 32; i += stride) {
      const auto& p = cloud.points[i];
      if (!(p.z > 0.f) || !std::isfinite(p.x) || !std::isfinite(p.y)) continue;
      const double u = c.fx * p.x / p.z + c.cx, v = c.fy * p.y / p.z + c.cy;
      const size_t row = i / w, col = i % w;  // the pixel the point belongs to
      if (std::abs(u - double(col)) > 0.5 || std::abs(v - double(row)) > 0.5) return false;
      ++checked;
    }
    return checked > 0;
  };
  if (fitted_ && fits(*fitted_)) return &*fitted_;
  fitted_ = fitIntrinsics(cloud);
  if (fitted_ && !fits(*fitted_)) fitted_.reset();
  return fitted_ ? &*fitted_ : nullptr;
}

IntegrationStats FrameIntegrator::integrate(MapState& map, const Cloud& cloud,
                                            const Eigen::Isometry3d& T_world_camera,
                                            const PlaneSegmentation& seg,
                                            const std::vector<double>& plane_quality,
                                            const CameraInfo* camera) {
  const auto t_start = Clock::now();
  const SurfaceMapConfig& cfg = map.config;
  IntegrationStats stats;
  const size_t npts = cloud.size();
  stats.points = static_cast<int>(npts);
  const int nplanes = static_cast<int>(seg.planes.size());
  stats.frame_planes = nplanes;
  if (!seg.labels.empty() && seg.labels.size() != npts)
    throw std::invalid_argument("SurfaceMap::integrate: " + std::to_string(seg.labels.size()) +
                                " labels for a cloud of " + std::to_string(npts) + " points");
  for (size_t i = 0; i < plane_quality.size(); ++i)
    if (!(plane_quality[i] >= 0.0 && plane_quality[i] <= 1.0))
      throw std::invalid_argument("SurfaceMap::integrate: plane_quality[" + std::to_string(i) +
                                  "] = " + std::to_string(plane_quality[i]) + " is outside 0..1");
  if (!T_world_camera.matrix().allFinite())
    throw std::invalid_argument("SurfaceMap::integrate: the camera pose is not finite");

  const bool organized = cloud.height > 1 && size_t(cloud.width) * cloud.height == npts;
  const CameraInfo* intrinsics = nullptr;
  if (organized && cfg.carve_free_space) {
    if (camera) {
      if (camera->width != int(cloud.width) || camera->height != int(cloud.height) ||
          !camera->hasIntrinsics())
        throw std::invalid_argument(
            "SurfaceMap::integrate: the camera's size or intrinsics do not match the cloud");
      intrinsics = camera;
    } else {
      intrinsics = intrinsicsFor(cloud);
    }
  }
  const bool carving = intrinsics != nullptr;
  if (carving) depth_.resize(npts);

  const Eigen::Matrix3d R_world_camera = T_world_camera.linear();
  const Eigen::Vector3d t_world_camera = T_world_camera.translation();
  std::vector<FramePlane> fps(nplanes);
  for (int i = 0; i < nplanes; ++i) {
    const PlaneSegment& s = seg.planes[i];
    FramePlane& f = fps[i];
    // Normals face the sensor (d > 0 for the plane n·p + d = 0 seen from the origin); a
    // segmenter that says otherwise is corrected here rather than trusted.
    const double side = s.d < 0.0 ? -1.0 : 1.0;
    f.n_camera = (side * s.normal).cast<float>();
    f.d_camera = static_cast<float>(side * s.d);
    f.n_world = (R_world_camera * (side * s.normal)).normalized();
    f.d_world = side * s.d - f.n_world.dot(t_world_camera);
    f.centroid_world = T_world_camera * s.centroid;
    f.quality =
        i < static_cast<int>(plane_quality.size()) ? static_cast<float>(plane_quality[i]) : 0.f;
  }

  // 1. Aggregate the frame's points per voxel.
  const double res = map.tree.getResolution();
  const float inv_res = static_cast<float>(1.0 / res);
  const float res_f = static_cast<float>(res);
  const float max_range = static_cast<float>(cfg.max_range_m);
  const float label_tol_a = static_cast<float>(cfg.label_tolerance_m);
  const float label_tol_b = static_cast<float>(cfg.label_tolerance_per_m2);
  const float max_range_unlabelled =
      static_cast<float>(std::min(cfg.max_range_m, cfg.max_range_unlabelled_m));
  const Eigen::Matrix3f R = R_world_camera.cast<float>();
  const Eigen::Vector3f t = t_world_camera.cast<float>();
  const bool has_labels = !seg.labels.empty();
  // Every pixel's depth for carving (also pixels the aggregation skips), and its pyramids, which
  // also choose the aggregation's pixel stride.
  int valid = 0;
  for (size_t i = 0; i < npts; ++i) {
    const pcl::PointXYZ& pt = cloud.points[i];
    const bool ok = pt.z > 0.f && std::isfinite(pt.x) && std::isfinite(pt.y) && std::isfinite(pt.z);
    valid += ok;
    if (carving) depth_[i] = ok ? std::min(pt.z, max_range) : 0.f;
  }
  const bool strided = organized && intrinsics && cfg.pixel_stride != 1;
  if (carving || strided) {
    if (!carving) {
      depth_.resize(npts);
      for (size_t i = 0; i < npts; ++i) {
        const pcl::PointXYZ& pt = cloud.points[i];
        depth_[i] = pt.z > 0.f && std::isfinite(pt.z) ? std::min(pt.z, max_range) : 0.f;
      }
    }
    pyramid_.build(depth_, int(cloud.width), int(cloud.height));
  }

  clearTable();
  uint64_t last_packed = kEmptyCode;
  Accum* last = nullptr;
  int inserted = 0;
  // Each sample stands for weight = stride² pixels, so that min_points_per_voxel means pixels.
  uint32_t weight = 1;
  auto aggregate = [&](size_t i) {
    const pcl::PointXYZ& pt = cloud.points[i];
    if (!(pt.z > 0.f) || !std::isfinite(pt.x) || !std::isfinite(pt.y) || !std::isfinite(pt.z))
      return;
    int label = has_labels ? seg.labels[i] : -1;
    Eigen::Vector3f p(pt.x, pt.y, pt.z);
    if (label >= 0) {
      if (label >= nplanes)
        throw std::invalid_argument("SurfaceMap::integrate: label " + std::to_string(label) +
                                    " but only " + std::to_string(nplanes) + " planes");
      // Along the pixel ray onto the plane (the pixel stays where it is in the image), if the
      // plane passes within the sensor's noise of the pixel; a pixel farther from its plane than
      // that (a plane straddling a step, a wrong label) is treated as on no plane.
      const FramePlane& f = fps[label];
      const float dn = f.n_camera.dot(p);
      const float z = p.z();
      const float tolerance = label_tol_a + label_tol_b * z * z;
      const float s = std::abs(dn) > 1e-6f ? -f.d_camera / dn : 0.f;
      if (!(std::abs(s - 1.f) * p.norm() <= tolerance)) {
        label = -1;
      } else if (cfg.snap_to_planes) {
        p *= s;
      }
    }
    if (p.z() > (label >= 0 ? max_range : max_range_unlabelled)) return;
    const Eigen::Vector3f w = R * p + t;
    const int kx = fastFloor(w.x() * inv_res) + kKeyOffset;
    const int ky = fastFloor(w.y() * inv_res) + kKeyOffset;
    const int kz = fastFloor(w.z() * inv_res) + kKeyOffset;
    if ((unsigned(kx) | unsigned(ky) | unsigned(kz)) > 0xFFFFu) return;
    ++inserted;
    const uint64_t packed = uint64_t(kx) | (uint64_t(ky) << 16) | (uint64_t(kz) << 32);
    if (packed != last_packed) {
      last = &accumFor(packed);
      last_packed = packed;
    }
    Accum& a = *last;
    ++a.n;
    a.pixels += weight;
    const float rx = w.x() - (float(kx - kKeyOffset) + 0.5f) * res_f;
    const float ry = w.y() - (float(ky - kKeyOffset) + 0.5f) * res_f;
    const float rz = w.z() - (float(kz - kKeyOffset) + 0.5f) * res_f;
    a.sum[0] += rx;
    a.sum[1] += ry;
    a.sum[2] += rz;
    if (label >= 0) {
      for (int j = 0; j < 3; ++j) {
        if (a.label[j] == label) {
          ++a.label_n[j];
          break;
        }
        if (a.label[j] < 0) {
          a.label[j] = label;
          a.label_n[j] = 1;
          break;
        }
      }
    } else {
      ++a.nu;
      a.usum[0] += rx;
      a.usum[1] += ry;
      a.usum[2] += rz;
      a.uxx += rx * rx;
      a.uxy += rx * ry;
      a.uxz += rx * rz;
      a.uyy += ry * ry;
      a.uyz += ry * rz;
      a.uzz += rz * rz;
    }
  };
  if (strided) {
    // Tiles of 16 × 16 pixels, each sampled every s-th pixel in u and v, s chosen from the tile's
    // deepest point so that samples on a surface facing the camera are at most a quarter voxel
    // apart (half a voxel at 60° incidence): every voxel still gets points, at a fraction of them.
    const int W = int(cloud.width), H = int(cloud.height);
    const double samples_per_voxel = res * intrinsics->fx / 4.0;  // s at 1 m depth
    for (int ty = 0; ty < (H + 15) / 16; ++ty)
      for (int tx = 0; tx < (W + 15) / 16; ++tx) {
        const float zmax = pyramid_.levels() > 4 ? pyramid_.levelMax(4, tx, ty) : max_range;
        if (!(zmax > 0.f)) continue;  // no return in the whole tile
        const int s = cfg.pixel_stride > 1
                          ? cfg.pixel_stride
                          : std::clamp(static_cast<int>(samples_per_voxel / zmax), 1, 4);
        weight = static_cast<uint32_t>(s * s);
        const int v1 = std::min(H, 16 * ty + 16), u1 = std::min(W, 16 * tx + 16);
        for (int v = 16 * ty; v < v1; v += s)
          for (int u = 16 * tx; u < u1; u += s) aggregate(size_t(v) * W + u);
      }
  } else {
    for (size_t i = 0; i < npts; ++i) aggregate(i);
  }
  stats.valid_points = valid;
  stats.inserted_points = inserted;

  // Each voxel's decision: -2 too few points, -1 no plane, else the frame plane.
  std::vector<int>& decision = scratch_decision_;
  decision.assign(accums_.size(), -2);
  point_codes_.clear();
  point_codes_.reserve(accums_.size());
  int updates = 0;
  for (size_t j = 0; j < accums_.size(); ++j) {
    const Accum& a = accums_[j];
    point_codes_.push_back(mortonCode(unpackKey(a.packed)));
    if (a.pixels < static_cast<uint32_t>(std::max(1, cfg.min_points_per_voxel))) continue;
    ++updates;
    int best = -1;
    uint32_t best_n = 0;
    for (int k = 0; k < 3; ++k)
      if (a.label[k] >= 0 && a.label_n[k] > best_n) {
        best = a.label[k];
        best_n = a.label_n[k];
      }
    if (best >= 0 && best_n >= cfg.min_plane_fraction * a.n) {
      decision[j] = best;
      fps[best].voxels.push_back(static_cast<int>(j));
    } else {
      decision[j] = -1;
    }
  }
  std::sort(point_codes_.begin(), point_codes_.end());
  stats.aggregate_ms = msSince(t_start);

  // 2. Associate frame planes with map planes.
  const auto t_assoc = Clock::now();
  const double cos_tol = std::cos(cfg.plane_normal_tolerance_deg * M_PI / 180.0);
  const float occ_log = map.tree.occupancyThresholdLog();
  auto agrees = [&](const MapPlane& m, const FramePlane& f) {
    return m.merged_into < 0 && m.planar && m.n_world.dot(f.n_world) >= cos_tol &&
           std::abs(m.n_world.dot(f.centroid_world) + m.d) <= cfg.plane_offset_tolerance_m;
  };
  auto voxelPoint = [&](const Accum& a) {
    const octomap::OcTreeKey key = unpackKey(a.packed);
    return Eigen::Vector3d(voxelCenter(key, res) +
                           Eigen::Vector3d(a.sum[0], a.sum[1], a.sum[2]) / double(a.n));
  };
  for (FramePlane& f : fps) {
    if (f.voxels.empty()) continue;
    // Votes: the map planes that a sample of this plane's voxels already carry. A surface is one or
    // two voxel layers thick (noise, or lying on a voxel boundary), so a sample without a plane
    // also asks its neighbours along the plane's dominant normal axis.
    std::vector<std::pair<int, int>> votes;  // (map id, votes)
    int axis = 0;
    f.n_world.cwiseAbs().maxCoeff(&axis);
    const size_t stride = std::max<size_t>(1, f.voxels.size() / 128);
    int samples = 0;
    auto planeAt = [&](const octomap::OcTreeKey& key) {
      unsigned depth = 0;
      const SurfaceNode* node = map.tree.findNode(key, &depth);
      if (!node || !node->hasSurface() || node->getLogOdds() < occ_log || node->plane_id < 0)
        return -1;
      return map.resolve(node->plane_id);
    };
    for (size_t k = 0; k < f.voxels.size(); k += stride) {
      ++samples;
      const octomap::OcTreeKey key = unpackKey(accums_[f.voxels[k]].packed);
      int id = planeAt(key);
      for (int step : {-1, 1}) {
        if (id >= 0) break;
        octomap::OcTreeKey next = key;
        next[axis] = static_cast<octomap::key_type>(next[axis] + step);
        id = planeAt(next);
      }
      if (id < 0) continue;
      auto it = std::find_if(votes.begin(), votes.end(), [&](auto& v) { return v.first == id; });
      if (it == votes.end())
        votes.emplace_back(id, 1);
      else
        ++it->second;
    }
    PlaneMoments frame_moments;
    for (int j : f.voxels) frame_moments.add(voxelPoint(accums_[j]));
    // Candidates: map planes on the same plane that this one overlaps (votes) or comes within
    // plane_gap_m of. The frame saw one surface, so they are all the same surface.
    struct Candidate {
      int id;
      int votes;
      double offset;
    };
    std::vector<Candidate> candidates;
    for (const auto& [id, count] : votes)
      if (agrees(map.planes[id], f))
        candidates.push_back(
            {id, count, std::abs(map.planes[id].n_world.dot(f.centroid_world) + map.planes[id].d)});
    for (const MapPlane& m : map.planes) {
      if (!agrees(m, f)) continue;
      if (std::any_of(candidates.begin(), candidates.end(),
                      [&](const Candidate& c) { return c.id == m.id; }))
        continue;
      if (boxGap(map.moments[m.id].bounds, frame_moments.bounds) > cfg.plane_gap_m) continue;
      candidates.push_back({m.id, 0, std::abs(m.n_world.dot(f.centroid_world) + m.d)});
    }
    std::sort(candidates.begin(), candidates.end(), [](const Candidate& a, const Candidate& b) {
      if (a.votes != b.votes) return a.votes > b.votes;
      if (a.offset != b.offset) return a.offset < b.offset;
      return a.id < b.id;
    });
    int chosen = -1;
    if (candidates.empty()) {
      MapPlane& m = map.newPlane();
      m.n_world = f.n_world;
      m.d = f.d_world;
      m.centroid_world = f.centroid_world;
      chosen = m.id;
      ++stats.new_planes;
    } else {
      chosen = candidates.front().id;
      // The older id survives, so that ids the planner holds stay valid.
      for (size_t k = 1; k < candidates.size(); ++k) {
        const int other = map.resolve(candidates[k].id);
        chosen = map.resolve(chosen);
        if (other == chosen) continue;
        map.mergePlanes(std::max(chosen, other), std::min(chosen, other));
        chosen = std::min(chosen, other);
        ++stats.merged_planes;
      }
    }
    f.map_id = chosen;
    MapPlane& m = map.planes[chosen];
    map.moments[chosen].add(frame_moments);
    refitPlane(m, map.moments[chosen], m.frames == 0 ? f.n_world : m.n_world);
    ++m.frames;
  }
  stats.associate_ms = msSince(t_assoc);

  // 3. One observation and one hit update per voxel.
  const auto t_obs = Clock::now();
  observations_.clear();
  observations_.reserve(updates);  // hits_ point into it: no reallocation below
  hits_.clear();
  hits_.reserve(updates);
  const float hit_log = map.tree.getProbHitLog();
  for (size_t j = 0; j < accums_.size(); ++j) {
    if (decision[j] == -2) continue;
    const Accum& a = accums_[j];
    SurfaceObservation obs;
    const float inv_n = 1.f / float(a.n);
    for (int k = 0; k < 3; ++k) obs.offset[k] = a.sum[k] * inv_n;
    if (decision[j] >= 0) {
      const FramePlane& f = fps[decision[j]];
      obs.plane_id = f.map_id;
      obs.has_normal = true;
      for (int k = 0; k < 3; ++k) obs.n_world[k] = static_cast<float>(f.n_world[k]);
      obs.quality = f.quality;
    } else {
      obs.quality = static_cast<float>(cfg.unlabelled_quality);
      if (a.nu >= static_cast<uint32_t>(std::max(3, cfg.min_points_for_local_normal))) {
        const float inv = 1.f / float(a.nu);
        const Eigen::Vector3f mean(a.usum[0] * inv, a.usum[1] * inv, a.usum[2] * inv);
        Eigen::Matrix3f cov;
        cov << a.uxx * inv, a.uxy * inv, a.uxz * inv, a.uxy * inv, a.uyy * inv, a.uyz * inv,
            a.uxz * inv, a.uyz * inv, a.uzz * inv;
        cov -= mean * mean.transpose();
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3f> solver(cov);
        const Eigen::Vector3f& ev = solver.eigenvalues();
        // Only a flat spread of points defines a normal (not a line, not a blob).
        if (ev(1) > 0.f && ev(0) < 0.25f * ev(1)) {
          Eigen::Vector3f n = solver.eigenvectors().col(0);
          const Eigen::Vector3d p = voxelCenter(unpackKey(a.packed), res) + mean.cast<double>();
          if (n.cast<double>().dot(t_world_camera - p) < 0.0) n = -n;  // toward the sensor
          obs.has_normal = true;
          for (int k = 0; k < 3; ++k) obs.n_world[k] = n[k];
        }
      }
    }
    observations_.push_back(obs);
    hits_.push_back({mortonCode(unpackKey(a.packed)), 16, hit_log, &observations_.back()});
  }
  std::sort(hits_.begin(), hits_.end(),
            [](const BatchUpdate& a, const BatchUpdate& b) { return a.code < b.code; });
  stats.surface_updates = static_cast<int>(hits_.size());
  stats.aggregate_ms += msSince(t_obs);

  // 4. Free space.
  free_.clear();
  if (carving) {
    const auto t_carve = Clock::now();
    carve(map, T_world_camera, *intrinsics, stats);
    stats.carved = true;
    stats.carve_ms = msSince(t_carve);
  }
  stats.free_cells = static_cast<int>(free_.size());

  // 5. One descent of the tree for everything.
  const auto t_update = Clock::now();
  batch_.clear();
  batch_.reserve(hits_.size() + free_.size());
  std::merge(hits_.begin(), hits_.end(), free_.begin(), free_.end(), std::back_inserter(batch_),
             [](const BatchUpdate& a, const BatchUpdate& b) { return a.code < b.code; });
  map.tree.applyBatch(batch_);
  stats.update_ms = msSince(t_update);

  map.trajectory.push_back(T_world_camera);
  ++map.frames;
  stats.total_ms = msSince(t_start);
  return stats;
}

void FrameIntegrator::carve(MapState& map, const Eigen::Isometry3d& T_world_camera,
                            const CameraInfo& cam, IntegrationStats& stats) {
  const SurfaceMapConfig& cfg = map.config;
  const int W = cam.width, H = cam.height;  // pyramid_ holds this frame's depths
  const double res = map.tree.getResolution();
  const int finest_levels =
      std::clamp(static_cast<int>(std::lround(std::log2(cfg.carve_min_cell_m / res))), 0, 16);
  const int coarsest_levels = std::clamp(
      static_cast<int>(std::lround(std::log2(cfg.carve_max_cell_m / res))), finest_levels, 16);
  const unsigned finest_depth = 16 - finest_levels;
  const unsigned top_depth = 16 - coarsest_levels;

  // The frustum up to the deepest measured depth.
  float dmin_all = 0.f, dmax_all = 0.f;
  pyramid_.range(0, 0, W - 1, H - 1, dmin_all, dmax_all);
  const double zfar = std::min<double>(dmax_all, cfg.max_range_m);
  if (!(zfar > 0.0)) return;
  Eigen::AlignedBox3d frustum;
  frustum.extend(T_world_camera.translation());
  for (int corner = 0; corner < 4; ++corner) {
    const double u = (corner & 1) ? W - 1 : 0, v = (corner & 2) ? H - 1 : 0;
    const Eigen::Vector3d p_camera((u - cam.cx) / cam.fx * zfar, (v - cam.cy) / cam.fy * zfar,
                                   zfar);
    frustum.extend(T_world_camera * p_camera);
  }

  const Eigen::Isometry3d T_camera_world = T_world_camera.inverse();
  const Eigen::Matrix3d R_cw = T_camera_world.linear();
  struct LevelGeometry {
    Eigen::Vector3d axis[3];  ///< world axes in the camera frame, times the half size
    double zspan = 0.0;
    double size = 0.0;  ///< edge, m
  };
  LevelGeometry geo[17];
  for (unsigned d = 0; d <= 16; ++d) {
    const double half = 0.5 * res * double(1u << (16 - d));
    for (int i = 0; i < 3; ++i) geo[d].axis[i] = R_cw.col(i) * half;
    geo[d].zspan =
        std::abs(geo[d].axis[0].z()) + std::abs(geo[d].axis[1].z()) + std::abs(geo[d].axis[2].z());
    geo[d].size = 2.0 * half;
  }
  const double fx = cam.fx, fy = cam.fy, cx = cam.cx, cy = cam.cy;
  const float margin = static_cast<float>(cfg.carve_margin_m);
  const float miss_log = map.tree.getProbMissLog();
  constexpr double kMinZ = 1e-3;

  enum class Cell { kOutside, kFree, kMixed };
  auto classify = [&](const Eigen::Vector3d& c, unsigned depth) {
    const LevelGeometry& g = geo[depth];
    const double zmin = c.z() - g.zspan, zmax = c.z() + g.zspan;
    if (zmax <= kMinZ) return Cell::kOutside;
    if (zmin <= kMinZ) return Cell::kMixed;  // reaches behind the camera plane
    double umin = std::numeric_limits<double>::infinity(), umax = -umin, vmin = umin, vmax = -umin;
    for (int s = 0; s < 8; ++s) {
      const Eigen::Vector3d p = c + ((s & 1) ? g.axis[0] : -g.axis[0]) +
                                ((s & 2) ? g.axis[1] : -g.axis[1]) +
                                ((s & 4) ? g.axis[2] : -g.axis[2]);
      const double iz = 1.0 / p.z();
      const double u = fx * p.x() * iz + cx, v = fy * p.y() * iz + cy;
      umin = std::min(umin, u);
      umax = std::max(umax, u);
      vmin = std::min(vmin, v);
      vmax = std::max(vmax, v);
    }
    // Pixels whose rays pass through the cell's footprint.
    int u0 = static_cast<int>(std::ceil(umin)), u1 = static_cast<int>(std::floor(umax));
    int v0 = static_cast<int>(std::ceil(vmin)), v1 = static_cast<int>(std::floor(vmax));
    const bool inside = u0 >= 0 && v0 >= 0 && u1 <= W - 1 && v1 <= H - 1;
    u0 = std::max(u0, 0);
    v0 = std::max(v0, 0);
    u1 = std::min(u1, W - 1);
    v1 = std::min(v1, H - 1);
    if (u0 > u1 || v0 > v1) return Cell::kOutside;  // no pixel ray through it: unobserved
    float dmin, dmax;
    pyramid_.range(u0, v0, u1, v1, dmin, dmax);
    if (zmin > dmax + margin) return Cell::kOutside;  // behind every surface (or no return)
    if (inside && zmax < dmin - margin) return Cell::kFree;
    return Cell::kMixed;
  };
  auto containsPoints = [&](uint64_t code, unsigned depth) {
    const uint64_t end = code + (uint64_t(1) << (3 * (16 - depth)));
    auto it = std::lower_bound(point_codes_.begin(), point_codes_.end(), code);
    return it != point_codes_.end() && *it < end;
  };

  // Depth first in child (= Morton) order, so free_ comes out sorted.
  struct Recurse {
    decltype(classify)& classify_fn;
    decltype(containsPoints)& contains_fn;
    const LevelGeometry* geo;
    unsigned finest_depth;
    /// Cells at depth z stop splitting at finest_size_at_1m · z (never finer than finest_depth).
    double finest_size_per_m;
    float miss_log;
    std::vector<BatchUpdate>& out;
    void operator()(const octomap::OcTreeKey& key_min, unsigned depth,
                    const Eigen::Vector3d& c_camera) const {
      const Cell cell = classify_fn(c_camera, depth);
      if (cell == Cell::kOutside) return;
      const uint64_t code = mortonCode(key_min);
      if (cell == Cell::kFree && !contains_fn(code, depth)) {
        out.push_back({code, static_cast<uint8_t>(depth), miss_log, nullptr});
        return;
      }
      if (depth >= finest_depth) return;
      if (geo[depth].size <= finest_size_per_m * c_camera.z()) return;
      const unsigned half_keys = 1u << (16 - depth - 1);
      const LevelGeometry& g = geo[depth + 1];
      for (unsigned i = 0; i < 8; ++i) {
        octomap::OcTreeKey child = key_min;
        Eigen::Vector3d c = c_camera;
        if (i & 1) {
          child[0] += half_keys;
          c += g.axis[0];
        } else {
          c -= g.axis[0];
        }
        if (i & 2) {
          child[1] += half_keys;
          c += g.axis[1];
        } else {
          c -= g.axis[1];
        }
        if (i & 4) {
          child[2] += half_keys;
          c += g.axis[2];
        } else {
          c -= g.axis[2];
        }
        (*this)(child, depth + 1, c);
      }
    }
  };
  const double finest_per_m =
      cfg.carve_fine_depth_m > 0.0 ? cfg.carve_min_cell_m / cfg.carve_fine_depth_m : 0.0;
  Recurse recurse{classify, containsPoints, geo, finest_depth, finest_per_m, miss_log, free_};

  const unsigned cell_keys = 1u << (16 - top_depth);
  const double inv_res = 1.0 / res;
  int kmin[3], kmax[3];
  for (int i = 0; i < 3; ++i) {
    const double lo = std::floor(frustum.min()[i] * inv_res) + kKeyOffset;
    const double hi = std::floor(frustum.max()[i] * inv_res) + kKeyOffset;
    kmin[i] = static_cast<int>(std::clamp(lo, 0.0, 65535.0)) / int(cell_keys) * int(cell_keys);
    kmax[i] = static_cast<int>(std::clamp(hi, 0.0, 65535.0));
  }
  std::vector<std::pair<uint64_t, octomap::OcTreeKey>> tops;
  for (int z = kmin[2]; z <= kmax[2]; z += cell_keys)
    for (int y = kmin[1]; y <= kmax[1]; y += cell_keys)
      for (int x = kmin[0]; x <= kmax[0]; x += cell_keys) {
        const octomap::OcTreeKey key(static_cast<octomap::key_type>(x),
                                     static_cast<octomap::key_type>(y),
                                     static_cast<octomap::key_type>(z));
        tops.emplace_back(mortonCode(key), key);
      }
  std::sort(tops.begin(), tops.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  const double half_top = 0.5 * res * cell_keys;
  for (const auto& [code, key] : tops) {
    const Eigen::Vector3d c_world(keyMin(key[0], res) + half_top, keyMin(key[1], res) + half_top,
                                  keyMin(key[2], res) + half_top);
    recurse(key, top_depth, T_camera_world * c_world);
  }
  (void)stats;
}

}  // namespace ferroclimb::mapping_detail

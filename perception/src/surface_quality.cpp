#include "ferroclimb/perception/surface_quality.h"

#include <algorithm>
#include <cmath>
#include <unordered_map>

#include "moments.h"
#include "segment_geometry.h"

namespace ferroclimb {

using perception_internal::fitPlane;
using perception_internal::Moments;

namespace {

struct Bin {
  Moments moments;
  double noise_var_sum = 0.0;  // Σ σ(z)² of its pixels
  double expected_pixels =
      0.0;  // Σ over its pixels of the pixel count the area predicts: see below
  int pixels = 0;
};

int64_t binKey(int i, int j) { return (int64_t(i) << 32) ^ (int64_t(j) & 0xffffffff); }

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

}  // namespace

std::vector<SegmentQuality> assessSurfaceQuality(const pcl::PointCloud<pcl::PointXYZ>& cloud,
                                                 const PlaneSegmentation& seg,
                                                 const AdhesionModel& adhesion,
                                                 const SurfaceQualityConfig& cfg) {
  const int W = seg.width, H = seg.height;
  const size_t P = seg.planes.size();
  std::vector<SegmentQuality> out(P);
  for (size_t p = 0; p < P; ++p) {
    out[p].plane_id = seg.planes[p].id;
    out[p].flatness_rms_m = seg.planes[p].rms_m;
  }
  const perception_internal::Pinhole pinhole = perception_internal::estimatePinhole(cloud);
  if (!pinhole.valid || P == 0) return out;
  auto sigma = [&](double z) { return cfg.noise_a_m + cfg.noise_b_per_m * z * z; };
  // Square patches of the foot's area.
  const double side = cfg.foot_diameter_m * std::sqrt(3.14159265358979323846) / 2.0;
  const int stride = std::max(1, cfg.pixel_stride);
  // In-plane axes of each plane.
  std::vector<Eigen::Vector3d> e1(P), e2(P);
  for (size_t p = 0; p < P; ++p) {
    const Eigen::Vector3d& n = seg.planes[p].normal;
    e1[p] = (std::abs(n.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY())
                .cross(n)
                .normalized();
    e2[p] = n.cross(e1[p]);
  }
  std::vector<std::unordered_map<int64_t, Bin>> bins(P);
  const double inv_fxfy = 1.0 / (pinhole.fx * pinhole.fy);
  for (int v = 0; v < H; v += stride) {
    for (int u = 0; u < W; u += stride) {
      const size_t idx = size_t(v) * W + u;
      const int l = seg.labels[idx];
      if (l < 0) continue;
      const auto& pt = cloud.points[idx];
      const Eigen::Vector3d q(pt.x, pt.y, pt.z);
      const PlaneSegment& plane = seg.planes[l];
      const Eigen::Vector3d r = q - plane.centroid;
      const int i = static_cast<int>(std::floor(r.dot(e1[l]) / side));
      const int j = static_cast<int>(std::floor(r.dot(e2[l]) / side));
      Bin& b = bins[l][binKey(i, j)];
      b.moments.add(q.x(), q.y(), q.z());
      const double s = sigma(q.z());
      b.noise_var_sum += s * s;
      // One sampled pixel stands for stride² pixels, each covering z²/(fx·fy)/cos(incidence) of
      // surface: the patch's area over that footprint is how many sampled pixels a fully measured
      // patch would hold.
      const double cos_incidence = std::max(0.05, std::abs(plane.normal.dot(q)) / q.norm());
      const double footprint = stride * stride * q.z() * q.z() * inv_fxfy / cos_incidence;
      b.expected_pixels += side * side / footprint;
      ++b.pixels;
    }
  }
  for (size_t p = 0; p < P; ++p) {
    const PlaneSegment& plane = seg.planes[p];
    SegmentQuality& sq = out[p];
    auto good = [&](const Bin& b) {
      // Each pixel's estimate of the expected count; their mean is the patch's expected count.
      const double expected = b.expected_pixels / b.pixels;
      return b.pixels >= 6 && b.pixels >= cfg.min_patch_coverage * expected;
    };
    int interior = 0, holes = 0;
    std::vector<double> roughness, adhesion_inner;
    for (const auto& [key, b] : bins[p]) {
      const int i = static_cast<int>(key >> 32), j = static_cast<int>(int32_t(key & 0xffffffff));
      bool surrounded = true;
      for (int di = -1; di <= 1 && surrounded; ++di) {
        for (int dj = -1; dj <= 1; ++dj) {
          if (di == 0 && dj == 0) continue;
          const auto it = bins[p].find(binKey(i + di, j + dj));
          if (it == bins[p].end() || !good(it->second)) {
            surrounded = false;
            break;
          }
        }
      }
      if (!good(b)) {
        if (surrounded) {
          ++interior;
          ++holes;
        }
        continue;
      }
      if (surrounded) ++interior;
      const auto fit = fitPlane(b.moments);
      PatchQuality pq;
      pq.center = plane.centroid + (i + 0.5) * side * e1[p] + (j + 0.5) * side * e2[p];
      pq.normal = fit.normal;
      const double n = b.pixels;
      const double noise_var = b.noise_var_sum / n;
      const double excess =
          fit.rms * fit.rms - noise_var * (1.0 + cfg.significance * std::sqrt(2.0 / n));
      pq.roughness_m = std::sqrt(std::max(0.0, excess));
      // The local normal's own noise tilts it too: count only the tilt beyond three of its standard
      // errors.
      const double raw_tilt = std::acos(std::clamp(fit.normal.dot(plane.normal), -1.0, 1.0));
      const double tilt_noise = 3.0 * fit.normalSigma(std::sqrt(noise_var));
      pq.tilt_rad = std::sqrt(std::max(0.0, raw_tilt * raw_tilt - tilt_noise * tilt_noise));
      pq.coverage = n / (b.expected_pixels / n);
      pq.at_edge = !surrounded;
      pq.adhesion =
          adhesion.patchFactor(1.0, pq.roughness_m, pq.tilt_rad) * std::min(1.0, pq.coverage);
      roughness.push_back(pq.roughness_m);
      if (!pq.at_edge) adhesion_inner.push_back(pq.adhesion);
      sq.patches.push_back(pq);
    }
    sq.roughness_m = median(roughness);
    sq.hole_fraction = interior > 0 ? double(holes) / interior : 0.0;
    sq.adhesion = median(adhesion_inner);
  }
  return out;
}

}  // namespace ferroclimb

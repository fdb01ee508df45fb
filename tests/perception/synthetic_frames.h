#pragma once
// Organized depth frames of analytic rectangles seen by a pinhole camera, with depth noise that
// grows as Z², for testing perception apart from the scene mesh and camera simulation.

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <Eigen/Geometry>
#include <limits>
#include <random>
#include <vector>

namespace ferroclimb::test {

/// A rectangle centre + u·a + v·b, |u| <= 1, |v| <= 1, in the camera frame.
struct Rect {
  Eigen::Vector3d centre, a, b;
  Eigen::Vector3d normal() const { return a.cross(b).normalized(); }
};

/// A rough spot: surface relief of RMS `rms_m` along the surface normal within `radius_m` of
/// `centre`.
struct RoughSpot {
  Eigen::Vector3d centre;
  double radius_m;
  double rms_m;
};

struct SyntheticCamera {
  int width = 848, height = 480;
  double fx = 447.0, fy = 447.0, cx = 423.5, cy = 239.5;
  double noise_per_m2 = 0.0036;  ///< σ_z = noise_per_m2 · Z²
  unsigned seed = 1;
  std::vector<RoughSpot> rough_spots;
};

/// Renders the nearest rectangle along each pixel's ray; `labels` gets the rectangle index (-1 for
/// none).
inline pcl::PointCloud<pcl::PointXYZ> render(const std::vector<Rect>& rects,
                                             const SyntheticCamera& cam,
                                             std::vector<int>* labels = nullptr) {
  pcl::PointCloud<pcl::PointXYZ> cloud(cam.width, cam.height);
  cloud.is_dense = false;
  std::mt19937 rng(cam.seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  if (labels) labels->assign(size_t(cam.width) * cam.height, -1);
  for (int v = 0; v < cam.height; ++v) {
    for (int u = 0; u < cam.width; ++u) {
      const Eigen::Vector3d ray((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, 1.0);
      double best_t = std::numeric_limits<double>::infinity();
      int best = -1;
      for (size_t i = 0; i < rects.size(); ++i) {
        const Rect& r = rects[i];
        const Eigen::Vector3d n = r.a.cross(r.b);
        const double denom = n.dot(ray);
        if (std::abs(denom) < 1e-12) continue;
        const double t = n.dot(r.centre) / denom;
        if (t <= 0 || t >= best_t) continue;
        const Eigen::Vector3d q = t * ray - r.centre;
        if (std::abs(q.dot(r.a)) > r.a.squaredNorm() || std::abs(q.dot(r.b)) > r.b.squaredNorm())
          continue;
        best_t = t;
        best = static_cast<int>(i);
      }
      auto& p = cloud.at(u, v);
      if (best < 0) {
        p.x = p.y = p.z = nan;
        continue;
      }
      double z = best_t + cam.noise_per_m2 * best_t * best_t * noise(rng);  // ray z component is 1
      for (const auto& spot : cam.rough_spots) {
        if ((best_t * ray - spot.centre).norm() > spot.radius_m) continue;
        // Relief along the normal, seen along the ray: longer by 1/cos(incidence); z is 1/|ray| of
        // that.
        const double cos_incidence = std::abs(rects[best].normal().dot(ray.normalized()));
        z += spot.rms_m * noise(rng) / cos_incidence / ray.norm();
      }
      p.x = static_cast<float>(ray.x() * z);
      p.y = static_cast<float>(ray.y() * z);
      p.z = static_cast<float>(z);
      if (labels) (*labels)[size_t(v) * cam.width + u] = best;
    }
  }
  return cloud;
}

}  // namespace ferroclimb::test

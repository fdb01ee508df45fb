#include "ferroclimb/perception/upcoming_surface.h"

#include <cmath>
#include <limits>

#include "ferroclimb/core/errors.h"
#include "moments.h"

namespace ferroclimb {

UpcomingSurface fitCentralPatch(const pcl::PointCloud<pcl::PointXYZ>& cloud, double fraction) {
  if (cloud.height <= 1) throw InputError("the central-patch surface fit needs an organized cloud");
  if (!(fraction > 0.0 && fraction <= 1.0))
    throw InputError("central patch fraction must be within (0, 1]");
  const int W = static_cast<int>(cloud.width), H = static_cast<int>(cloud.height);
  const int w = std::max(1, static_cast<int>(std::lround(W * fraction)));
  const int h = std::max(1, static_cast<int>(std::lround(H * fraction)));
  const int u0 = (W - w) / 2, v0 = (H - h) / 2;
  perception_internal::Moments m;
  for (int v = v0; v < v0 + h; ++v) {
    for (int u = u0; u < u0 + w; ++u) {
      const auto& p = cloud.points[size_t(v) * W + u];
      if (p.z > 0.0f) m.add(p.x, p.y, p.z);
    }
  }
  UpcomingSurface out;
  out.points = static_cast<int>(m.n);
  if (m.n < 30) return out;
  const auto fit = perception_internal::fitPlane(m);
  out.found = true;
  out.normal = fit.normal;
  out.d = fit.d;
  out.centroid = fit.centroid;
  out.rms_m = fit.rms;
  out.axis_distance_m = std::abs(fit.normal.z()) > 1e-9 ? -fit.d / fit.normal.z()
                                                        : std::numeric_limits<double>::infinity();
  return out;
}

}  // namespace ferroclimb

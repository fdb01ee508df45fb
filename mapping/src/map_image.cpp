#include "ferroclimb/mapping/map_image.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "ferroclimb/core/atomic_file.h"

namespace ferroclimb {
namespace {

cv::Scalar planeColour(int id) {
  if (id < 0) return cv::Scalar(150, 150, 150);
  // Golden-ratio hues keep neighbouring ids apart.
  const double h = std::fmod(0.13 + 0.618033988749895 * id, 1.0) * 180.0;
  cv::Mat hsv(1, 1, CV_8UC3, cv::Scalar(h, 170, 240)), bgr;
  cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
  const cv::Vec3b c = bgr.at<cv::Vec3b>(0, 0);
  return cv::Scalar(c[0], c[1], c[2]);
}

/// Red (0) through yellow (0.5) to green (1), BGR.
cv::Scalar qualityColour(double q) {
  q = std::clamp(q, 0.0, 1.0);
  return cv::Scalar(30, 255 * std::min(1.0, 2.0 * q), 255 * std::min(1.0, 2.0 * (1.0 - q)));
}

struct View {
  Eigen::Vector3d eye, x, y, z;  ///< camera axes in the world (z forward, y down)
  double f = 1.0, cx = 0.0, cy = 0.0;
  bool project(const Eigen::Vector3d& p, double& u, double& v, double& depth) const {
    const Eigen::Vector3d d = p - eye;
    depth = d.dot(z);
    if (depth < 1e-3) return false;
    u = f * d.dot(x) / depth + cx;
    v = f * d.dot(y) / depth + cy;
    return true;
  }
};

}  // namespace

void writeMapImage(const SurfaceMap& map, const std::string& path, const MapImageOptions& options) {
  const int W = std::max(64, options.panel_width), H = std::max(64, options.panel_height);
  const int legend_h = 130;
  cv::Mat image(H + legend_h, 2 * W, CV_8UC3, cv::Scalar(250, 250, 250));
  const std::vector<SurfaceVoxel> voxels = map.allSurfaceVoxels();
  const double res = map.resolution();

  Eigen::AlignedBox3d bounds;
  for (const SurfaceVoxel& v : voxels) bounds.extend(v.center_world);
  for (const Eigen::Isometry3d& T : map.trajectory()) bounds.extend(T.translation());

  const double fov = 50.0 * M_PI / 180.0;
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  // A view of the whole map from direction `dir` (centre to eye), `w` × `h` pixels.
  auto makeView = [&](const Eigen::Vector3d& dir, int w, int h) {
    View v;
    v.f = 0.5 * std::min(w, h) / std::tan(0.5 * fov);
    v.cx = 0.5 * w;
    v.cy = 0.5 * h;
    if (bounds.isEmpty()) return v;
    const Eigen::Vector3d centre = bounds.center();
    const double radius = std::max(0.5 * bounds.diagonal().norm(), 0.1);
    v.eye = centre + dir * (radius / std::sin(0.5 * fov) * 1.05);
    v.z = (centre - v.eye).normalized();
    Eigen::Vector3d right_axis = v.z.cross(up);
    if (right_axis.norm() < 1e-6) right_axis = v.z.unitOrthogonal();
    v.x = right_axis.normalized();
    v.y = v.z.cross(v.x);
    return v;
  };
  Eigen::Vector3d dir = Eigen::Vector3d(-1, -1, 1).normalized();
  if (options.view_direction_world && options.view_direction_world->norm() > 1e-9) {
    dir = options.view_direction_world->normalized();
  } else if (!voxels.empty()) {
    // Of 26 directions around the map (slightly raised), the one whose small z-buffered render
    // shows most surface from its free side (occlusion included: a ceiling seen from above hides
    // the room); views from above preferred where views are alike.
    constexpr int kW = 96, kH = 72;
    double best = -1.0;
    std::vector<float> zb(kW * kH);
    std::vector<float> facing(kW * kH);
    for (int x = -1; x <= 1; ++x)
      for (int y = -1; y <= 1; ++y)
        for (int z = -1; z <= 1; ++z) {
          if (x == 0 && y == 0 && z == 0) continue;
          const Eigen::Vector3d d = Eigen::Vector3d(x, y, z + 0.15).normalized();
          const View v = makeView(d, kW, kH);
          std::fill(zb.begin(), zb.end(), std::numeric_limits<float>::infinity());
          std::fill(facing.begin(), facing.end(), 0.f);
          for (const SurfaceVoxel& s : voxels) {
            double u, w, depth;
            if (!v.project(s.center_world, u, w, depth)) continue;
            const int iu = int(u), iv = int(w);
            if (iu < 0 || iv < 0 || iu >= kW || iv >= kH) continue;
            const size_t k = size_t(iv) * kW + iu;
            if (depth >= zb[k]) continue;
            zb[k] = float(depth);
            // Only surfaces facing into the map count: of a plate's two faces, the inner one.
            const bool inward = s.n_world.dot(bounds.center() - s.center_world) > 0.0;
            facing[k] =
                inward ? float(std::max(0.0, s.n_world.dot((v.eye - s.center_world).normalized())))
                       : 0.f;
          }
          double score = 0.0;
          for (float f : facing) score += f;
          score *= 1.0 + 0.2 * d.z();
          if (score > best + 1e-9) {
            best = score;
            dir = d;
          }
        }
  }
  const View view = makeView(dir, W, H);

  // Both panels share one z-buffer pass: each voxel a square of its projected size.
  cv::Mat zbuf(H, W, CV_32F, cv::Scalar(std::numeric_limits<float>::infinity()));
  cv::Mat left = image(cv::Rect(0, 0, W, H)), right = image(cv::Rect(W, 0, W, H));
  std::map<int, int> plane_voxels;
  for (const SurfaceVoxel& v : voxels) {
    ++plane_voxels[v.plane_id];
    double u, w, depth;
    if (!view.project(v.center_world, u, w, depth)) continue;
    const int half = std::max(1, static_cast<int>(std::ceil(0.5 * view.f * res / depth)));
    const int u0 = std::max(0, int(u) - half), u1 = std::min(W - 1, int(u) + half);
    const int v0 = std::max(0, int(w) - half), v1 = std::min(H - 1, int(w) + half);
    if (u0 > u1 || v0 > v1) continue;
    const Eigen::Vector3d to_eye = (view.eye - v.center_world).normalized();
    const double shade = v.hasNormal() ? 0.25 + 0.75 * std::max(0.0, v.n_world.dot(to_eye)) : 0.6;
    const cv::Scalar pc = planeColour(v.plane_id) * shade;
    const cv::Scalar qc = qualityColour(v.quality) * (0.45 + 0.55 * shade);
    const float z = static_cast<float>(depth);
    for (int y = v0; y <= v1; ++y) {
      float* zr = zbuf.ptr<float>(y);
      cv::Vec3b* lr = left.ptr<cv::Vec3b>(y);
      cv::Vec3b* rr = right.ptr<cv::Vec3b>(y);
      for (int x = u0; x <= u1; ++x) {
        if (z >= zr[x]) continue;
        zr[x] = z;
        lr[x] = cv::Vec3b(cv::saturate_cast<uchar>(pc[0]), cv::saturate_cast<uchar>(pc[1]),
                          cv::saturate_cast<uchar>(pc[2]));
        rr[x] = cv::Vec3b(cv::saturate_cast<uchar>(qc[0]), cv::saturate_cast<uchar>(qc[1]),
                          cv::saturate_cast<uchar>(qc[2]));
      }
    }
  }

  // Camera trajectory, on top.
  std::vector<cv::Point> track;
  for (const Eigen::Isometry3d& T : map.trajectory()) {
    double u, w, depth;
    if (view.project(T.translation(), u, w, depth)) track.emplace_back(int(u), int(w));
  }
  for (cv::Mat panel : {left, right}) {
    if (track.size() >= 2)
      cv::polylines(panel, track, false, cv::Scalar(40, 40, 40), 2, cv::LINE_AA);
    if (!track.empty()) {
      cv::circle(panel, track.front(), 5, cv::Scalar(40, 40, 40), cv::FILLED, cv::LINE_AA);
      cv::circle(panel, track.back(), 5, cv::Scalar(40, 40, 40), 2, cv::LINE_AA);
    }
  }
  const auto font = cv::FONT_HERSHEY_SIMPLEX;
  cv::putText(left, "surface voxels by map plane (shaded by normal)", {10, 22}, font, 0.55,
              cv::Scalar(20, 20, 20), 1, cv::LINE_AA);
  cv::putText(right, "adhesion quality", {10, 22}, font, 0.55, cv::Scalar(20, 20, 20), 1,
              cv::LINE_AA);
  cv::line(image, {W, 0}, {W, H}, cv::Scalar(200, 200, 200), 1);

  // Legend.
  const int y0 = H + 8;
  cv::line(image, {0, H}, {2 * W, H}, cv::Scalar(200, 200, 200), 1);
  const MapStatistics stats = map.statistics();
  char line[256];
  std::snprintf(
      line, sizeof line, "%s%s%zu surface voxels, %zu planes, resolution %.3f m, %d frames%s",
      options.title.c_str(), options.title.empty() ? "" : ": ", voxels.size(), stats.live_planes,
      res, stats.frames, track.empty() ? "" : "; line: camera path (dot = first frame)");
  cv::putText(image, line, {10, y0 + 16}, font, 0.5, cv::Scalar(20, 20, 20), 1, cv::LINE_AA);
  std::vector<std::pair<int, int>> largest;
  largest.reserve(plane_voxels.size());
  for (const auto& [id, count] : plane_voxels) largest.emplace_back(count, id);
  std::sort(largest.rbegin(), largest.rend());
  int x = 10, y = y0 + 40;
  for (size_t i = 0; i < largest.size() && i < 12; ++i) {
    const int id = largest[i].second;
    cv::rectangle(image, cv::Rect(x, y - 11, 14, 14), planeColour(id), cv::FILLED);
    if (id < 0)
      std::snprintf(line, sizeof line, "no plane (%d)", largest[i].first);
    else
      std::snprintf(line, sizeof line, "plane %d (%d)", id, largest[i].first);
    cv::putText(image, line, {x + 18, y}, font, 0.42, cv::Scalar(20, 20, 20), 1, cv::LINE_AA);
    x += 150;
    if (x > 2 * W - 460) {
      x = 10;
      y += 22;
    }
  }
  // Quality colour bar.
  const int bar_x = 2 * W - 330, bar_y = y0 + 30, bar_w = 300, bar_h = 16;
  for (int i = 0; i < bar_w; ++i)
    cv::line(image, {bar_x + i, bar_y}, {bar_x + i, bar_y + bar_h},
             qualityColour(double(i) / (bar_w - 1)), 1);
  cv::rectangle(image, cv::Rect(bar_x, bar_y, bar_w, bar_h), cv::Scalar(60, 60, 60), 1);
  for (int t = 0; t <= 4; ++t) {
    const int px = bar_x + t * (bar_w - 1) / 4;
    std::snprintf(line, sizeof line, "%.2f", t / 4.0);
    cv::putText(image, line, {px - 12, bar_y + bar_h + 16}, font, 0.4, cv::Scalar(20, 20, 20), 1,
                cv::LINE_AA);
  }
  cv::putText(image, "adhesion quality (0 = no hold, 1 = clean steel)", {bar_x, bar_y - 6}, font,
              0.42, cv::Scalar(20, 20, 20), 1, cv::LINE_AA);

  writeFileAtomically(path, [&](const std::string& tmp) {
    // The temporary name has no .png ending: encode explicitly.
    std::vector<uchar> png;
    if (!cv::imencode(".png", image, png)) return false;
    FILE* f = std::fopen(tmp.c_str(), "wb");
    if (!f) return false;
    const bool ok = std::fwrite(png.data(), 1, png.size(), f) == png.size();
    return std::fclose(f) == 0 && ok;
  });
}

}  // namespace ferroclimb

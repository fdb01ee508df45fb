#include "segment_geometry.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

namespace ferroclimb::perception_internal {
namespace {
constexpr double kRad = 180.0 / 3.14159265358979323846;
}

Pinhole estimatePinhole(const pcl::PointCloud<pcl::PointXYZ>& cloud) {
  Pinhole ph;
  const int W = static_cast<int>(cloud.width), H = static_cast<int>(cloud.height);
  const int stride = std::max(1, std::min(W, H) / 60);
  // Normal equations of u = fx·a + cx (a = x/z) and v = fy·b + cy (b = y/z).
  double saa = 0, sa = 0, sau = 0, su = 0, sbb = 0, sb = 0, sbv = 0, sv = 0, n = 0;
  for (int v = 0; v < H; v += stride) {
    for (int u = 0; u < W; u += stride) {
      const auto& p = cloud.points[size_t(v) * W + u];
      if (!std::isfinite(p.z) || p.z <= 0.0f) continue;
      const double a = p.x / p.z, b = p.y / p.z;
      saa += a * a;
      sa += a;
      sau += a * u;
      su += u;
      sbb += b * b;
      sb += b;
      sbv += b * v;
      sv += v;
      n += 1;
    }
  }
  if (n < 50) return ph;
  const double det_a = n * saa - sa * sa, det_b = n * sbb - sb * sb;
  if (std::abs(det_a) < 1e-12 || std::abs(det_b) < 1e-12) return ph;
  ph.fx = (n * sau - sa * su) / det_a;
  ph.cx = (su - ph.fx * sa) / n;
  ph.fy = (n * sbv - sb * sv) / det_b;
  ph.cy = (sv - ph.fy * sb) / n;
  double err = 0;
  int count = 0;
  for (int v = 0; v < H; v += stride) {
    for (int u = 0; u < W; u += stride) {
      const auto& p = cloud.points[size_t(v) * W + u];
      if (!std::isfinite(p.z) || p.z <= 0.0f) continue;
      const double du = ph.fx * p.x / p.z + ph.cx - u, dv = ph.fy * p.y / p.z + ph.cy - v;
      err += du * du + dv * dv;
      ++count;
    }
  }
  ph.rms_px = std::sqrt(err / count);
  ph.valid = ph.fx > 0 && ph.fy > 0 && ph.rms_px < 1.0;
  return ph;
}

void computeBoundaries(PlaneSegmentation& seg, const Pinhole& pinhole) {
  if (seg.planes.empty()) return;
  const int W = seg.width, H = seg.height;
  const int s = std::max(1, W / 212);
  const int Ws = W / s, Hs = H / s;
  cv::Mat labels(Hs, Ws, CV_32S);
  for (int y = 0; y < Hs; ++y) {
    int* row = labels.ptr<int>(y);
    const int v = y * s + s / 2;
    for (int x = 0; x < Ws; ++x) row[x] = seg.labels[size_t(v) * W + x * s + s / 2];
  }
  // Bounding boxes first, so each plane's mask is cut from its own small window.
  std::vector<int> x0(seg.planes.size(), Ws), y0(seg.planes.size(), Hs), x1(seg.planes.size(), -1),
      y1(seg.planes.size(), -1);
  for (int y = 0; y < Hs; ++y) {
    const int* row = labels.ptr<int>(y);
    for (int x = 0; x < Ws; ++x) {
      const int l = row[x];
      if (l < 0) continue;
      x0[l] = std::min(x0[l], x);
      x1[l] = std::max(x1[l], x);
      y0[l] = std::min(y0[l], y);
      y1[l] = std::max(y1[l], y);
    }
  }
  cv::Mat mask;
  std::vector<std::vector<cv::Point>> contours;
  for (auto& plane : seg.planes) {
    const int id = plane.id;
    if (x1[id] < 0) continue;
    // One pixel of margin so contours of planes touching the window edge close properly.
    const cv::Rect roi(std::max(0, x0[id] - 1), std::max(0, y0[id] - 1),
                       std::min(Ws, x1[id] + 2) - std::max(0, x0[id] - 1),
                       std::min(Hs, y1[id] + 2) - std::max(0, y0[id] - 1));
    cv::compare(labels(roi), id, mask, cv::CMP_EQ);
    contours.clear();
    cv::findContours(mask, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE, roi.tl());
    if (contours.empty()) continue;
    const auto largest =
        std::max_element(contours.begin(), contours.end(), [](const auto& a, const auto& b) {
          return std::abs(cv::contourArea(a)) < std::abs(cv::contourArea(b));
        });
    std::vector<cv::Point> poly;
    cv::approxPolyDP(*largest, poly, 1.0, true);
    plane.boundary.clear();
    for (const auto& pt : poly) {
      const Eigen::Vector3d r = pinhole.ray(pt.x * s + 0.5 * s, pt.y * s + 0.5 * s);
      const double denom = plane.normal.dot(r);
      if (std::abs(denom) < 1e-6) continue;
      const double t = -plane.d / denom;
      if (t > 0) plane.boundary.push_back(t * r);
    }
  }
}

void computeCorners(PlaneSegmentation& seg, const pcl::PointCloud<pcl::PointXYZ>& cloud,
                    double min_angle_deg, int adjacency_px) {
  const int W = seg.width, H = seg.height;
  const int P = static_cast<int>(seg.planes.size());
  if (P < 2) return;
  std::vector<std::vector<Eigen::Vector3d>> contacts(size_t(P) * P);
  auto point = [&](int u, int v) {
    const auto& p = cloud.points[size_t(v) * W + u];
    return Eigen::Vector3d(p.x, p.y, p.z);
  };
  const int step = 3;
  for (int v = 0; v < H; v += step) {
    for (int u = 0; u < W; u += step) {
      const int la = seg.labels[size_t(v) * W + u];
      if (la < 0) continue;
      // Look right and down for the first pixel of another plane within adjacency_px.
      for (int dir = 0; dir < 2; ++dir) {
        for (int k = 1; k <= adjacency_px; ++k) {
          const int uu = dir == 0 ? u + k : u, vv = dir == 0 ? v : v + k;
          if (uu >= W || vv >= H) break;
          const int lb = seg.labels[size_t(vv) * W + uu];
          if (lb == la) break;
          if (lb < 0) continue;
          const int a = std::min(la, lb), b = std::max(la, lb);
          contacts[size_t(a) * P + b].push_back(0.5 * (point(u, v) + point(uu, vv)));
          break;
        }
      }
    }
  }
  for (int ia = 0; ia < P; ++ia) {
    for (int ib = ia + 1; ib < P; ++ib) {
      const std::vector<Eigen::Vector3d>& midpoints = contacts[size_t(ia) * P + ib];
      if (midpoints.size() < 10) continue;
      if (auto line = cornerBetween(seg.planes[ia], seg.planes[ib], midpoints, min_angle_deg)) {
        seg.corners.push_back(*line);
      }
    }
  }
}

std::optional<CornerLine> cornerBetween(const PlaneSegment& a, const PlaneSegment& b,
                                        const std::vector<Eigen::Vector3d>& midpoints,
                                        double min_angle_deg) {
  if (midpoints.empty()) return std::nullopt;
  const double c = std::clamp(a.normal.dot(b.normal), -1.0, 1.0);
  if (c > std::cos(min_angle_deg / kRad)) return std::nullopt;
  const double side_b = a.distance(b.centroid), side_a = b.distance(a.centroid);
  CornerLine line;
  if (side_a > 0 && side_b > 0) {
    line.type = CornerType::kConcave;
  } else if (side_a < 0 && side_b < 0) {
    line.type = CornerType::kConvex;
  } else {
    return std::nullopt;
  }
  line.plane_a = a.id;
  line.plane_b = b.id;
  line.direction = a.normal.cross(b.normal).normalized();
  Eigen::Vector3d m = Eigen::Vector3d::Zero();
  for (const auto& p : midpoints) m += p;
  m /= static_cast<double>(midpoints.size());
  // The point on both planes closest to where the segments meet.
  Eigen::Matrix<double, 3, 2> N;
  N << a.normal, b.normal;
  const Eigen::Vector2d dd(a.d, b.d);
  line.point = m - N * (N.transpose() * N).ldlt().solve(N.transpose() * m + dd);
  std::vector<double> t;
  t.reserve(midpoints.size());
  for (const auto& p : midpoints) t.push_back(line.direction.dot(p - line.point));
  std::sort(t.begin(), t.end());
  const double t0 = t[t.size() * 2 / 100], t1 = t[t.size() * 98 / 100];
  line.start = line.point + t0 * line.direction;
  line.end = line.point + t1 * line.direction;
  const double t_closest = std::clamp(-line.direction.dot(line.point), t0, t1);
  line.distance_m = (line.point + t_closest * line.direction).norm();
  line.angle_deg = 180.0 - std::acos(c) * kRad;
  return line;
}

}  // namespace ferroclimb::perception_internal

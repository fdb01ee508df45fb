#include "ferroclimb/perception/segmentation_image.h"

#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "ferroclimb/core/atomic_file.h"
#include "ferroclimb/core/errors.h"
#include "segment_geometry.h"

namespace ferroclimb {
namespace {

cv::Vec3b planeColour(int id) {
  // Well-separated hues by golden-ratio stepping; bright enough to read over grey depth.
  const double h = std::fmod(id * 0.618033988749895, 1.0) * 180.0;
  cv::Mat hsv(1, 1, CV_8UC3, cv::Scalar(h, 200, 255)), bgr;
  cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
  return bgr.at<cv::Vec3b>(0, 0);
}

}  // namespace

namespace {

// An unorganized cloud seen by a virtual 640 × 480 pinhole camera at the sensor origin, nearest
// point per pixel, its labels carried along: the picture of an unorganized segmentation.
void projectUnorganized(const PlaneSegmentation& seg, const pcl::PointCloud<pcl::PointXYZ>& cloud,
                        PlaneSegmentation& image_seg, pcl::PointCloud<pcl::PointXYZ>& image_cloud) {
  const int W = 640, H = 480;
  double max_tan_x = 1e-3, max_tan_y = 1e-3;
  for (const auto& p : cloud.points) {
    if (!(p.z > 0.0f)) continue;
    max_tan_x = std::max(max_tan_x, std::abs(double(p.x) / p.z));
    max_tan_y = std::max(max_tan_y, std::abs(double(p.y) / p.z));
  }
  const double f = std::min((W / 2 - 1) / max_tan_x, (H / 2 - 1) / max_tan_y);
  image_seg = seg;
  image_seg.width = W;
  image_seg.height = H;
  image_seg.labels.assign(size_t(W) * H, -1);
  image_cloud = pcl::PointCloud<pcl::PointXYZ>(W, H, pcl::PointXYZ(NAN, NAN, NAN));
  for (size_t i = 0; i < cloud.size(); ++i) {
    const auto& p = cloud.points[i];
    if (!(p.z > 0.0f)) continue;
    const int u = static_cast<int>(std::lround(f * p.x / p.z + W / 2.0));
    const int v = static_cast<int>(std::lround(f * p.y / p.z + H / 2.0));
    if (u < 0 || v < 0 || u >= W || v >= H) continue;
    auto& q = image_cloud.at(u, v);
    if (std::isfinite(q.z) && q.z <= p.z) continue;
    q = p;
    image_seg.labels[size_t(v) * W + u] = seg.labels[i];
  }
}

}  // namespace

namespace {

// The segmentation over the depth image, its outlines, corners and ids; with a legend of
// legend_w pixels on the right when legend_w > 0.
cv::Mat drawSegmentation(const PlaneSegmentation& input_seg,
                         const pcl::PointCloud<pcl::PointXYZ>& input_cloud, int legend_w) {
  PlaneSegmentation projected_seg;
  pcl::PointCloud<pcl::PointXYZ> projected_cloud;
  const bool organized = input_seg.height > 1;
  if (!organized) projectUnorganized(input_seg, input_cloud, projected_seg, projected_cloud);
  const PlaneSegmentation& seg = organized ? input_seg : projected_seg;
  const pcl::PointCloud<pcl::PointXYZ>& cloud = organized ? input_cloud : projected_cloud;
  const int W = seg.width, H = seg.height;
  cv::Mat img(H, W + legend_w, CV_8UC3, cv::Scalar(30, 30, 30));
  float zmin = 1e9f, zmax = 0.0f;
  for (const auto& p : cloud.points) {
    if (std::isfinite(p.z) && p.z > 0) {
      zmin = std::min(zmin, p.z);
      zmax = std::max(zmax, p.z);
    }
  }
  const float zr = std::max(1e-3f, zmax - zmin);
  // Colours per label, made once: converting per pixel costs more than the segmentation.
  std::vector<cv::Vec3i> palette;
  auto planeColourOf = [](int id) {
    const cv::Vec3b c = planeColour(id);
    return cv::Vec3i(c[0], c[1], c[2]);
  };
  for (int v = 0; v < H; ++v) {
    for (int u = 0; u < W; ++u) {
      const auto& p = cloud.points[size_t(v) * W + u];
      cv::Vec3b& px = img.at<cv::Vec3b>(v, u);
      if (!std::isfinite(p.z) || p.z <= 0) {
        px = cv::Vec3b(0, 0, 0);
        continue;
      }
      const uchar g = static_cast<uchar>(220 - 160 * (p.z - zmin) / zr);
      const int l = seg.labels[size_t(v) * W + u];
      if (l >= static_cast<int>(palette.size())) palette.resize(l + 1, cv::Vec3i(-1, -1, -1));
      if (l >= 0 && palette[l][0] < 0) palette[l] = planeColourOf(l);
      if (l < 0) {
        px = cv::Vec3b(g, g, g);
      } else {
        const cv::Vec3i& c = palette[l];
        for (int k = 0; k < 3; ++k) px[k] = static_cast<uchar>(0.35 * g + 0.65 * c[k]);
      }
    }
  }
  const perception_internal::Pinhole pinhole = perception_internal::estimatePinhole(cloud);
  auto project = [&](const Eigen::Vector3d& p) {
    return cv::Point(static_cast<int>(std::lround(pinhole.fx * p.x() / p.z() + pinhole.cx)),
                     static_cast<int>(std::lround(pinhole.fy * p.y() / p.z() + pinhole.cy)));
  };
  if (pinhole.valid) {
    for (const auto& plane : seg.planes) {
      std::vector<cv::Point> poly;
      for (const auto& b : plane.boundary) {
        if (b.z() > 0) poly.push_back(project(b));
      }
      if (poly.size() >= 2) {
        cv::polylines(img, poly, true, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
      }
      if (plane.centroid.z() > 0) {
        cv::putText(img, std::to_string(plane.id), project(plane.centroid),
                    cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
      }
    }
    for (const auto& c : seg.corners) {
      if (c.start.z() <= 0 || c.end.z() <= 0) continue;
      const cv::Scalar colour =
          c.type == CornerType::kConcave ? cv::Scalar(40, 40, 255) : cv::Scalar(255, 120, 40);
      cv::line(img, project(c.start), project(c.end), colour, 3, cv::LINE_AA);
    }
  }
  if (legend_w <= 0) return img;
  // Legend.
  int y = 20;
  auto text = [&](const std::string& s, cv::Scalar colour = cv::Scalar(230, 230, 230)) {
    cv::putText(img, s, cv::Point(W + 10, y), cv::FONT_HERSHEY_SIMPLEX, 0.42, colour, 1,
                cv::LINE_AA);
    y += 16;
  };
  char buf[160];
  std::snprintf(buf, sizeof(buf), "%zu planes, %zu corners", seg.planes.size(), seg.corners.size());
  text(buf);
  text("red: concave corner, blue: convex", cv::Scalar(180, 180, 255));
  for (const auto& plane : seg.planes) {
    if (y > H - 10) {
      text("...");
      break;
    }
    const cv::Vec3b c = planeColour(plane.id);
    cv::rectangle(img, cv::Rect(W + 10, y - 10, 10, 10), cv::Scalar(c[0], c[1], c[2]), cv::FILLED);
    std::snprintf(buf, sizeof(buf), "   %2d n=(%+.2f %+.2f %+.2f) d=%.2f %.2fm2", plane.id,
                  plane.normal.x(), plane.normal.y(), plane.normal.z(), plane.d, plane.area_m2);
    text(buf);
  }
  return img;
}

}  // namespace

void writeSegmentationImage(const PlaneSegmentation& segmentation,
                            const pcl::PointCloud<pcl::PointXYZ>& cloud,
                            const std::string& png_path) {
  const cv::Mat img = drawSegmentation(segmentation, cloud, 300);
  writeFileAtomically(png_path, [&](const std::string& tmp) { return cv::imwrite(tmp, img); });
}

RgbImage drawSegmentationThumbnail(const PlaneSegmentation& segmentation,
                                   const pcl::PointCloud<pcl::PointXYZ>& cloud, int width) {
  const cv::Mat full = drawSegmentation(segmentation, cloud, 0);
  RgbImage out;
  if (full.empty() || width <= 0) return out;
  cv::Mat small;
  const double scale = std::min(1.0, static_cast<double>(width) / full.cols);
  cv::resize(full, small, cv::Size(), scale, scale, cv::INTER_AREA);
  cv::Mat rgb;
  cv::cvtColor(small, rgb, cv::COLOR_BGR2RGB);
  out.width = rgb.cols;
  out.height = rgb.rows;
  out.rgb.assign(rgb.data, rgb.data + size_t(rgb.total()) * 3);
  return out;
}

void writeImageStrip(const std::vector<RgbImage>& images, const std::vector<std::string>& captions,
                     int per_row, const std::string& title, const std::string& png_path) {
  if (images.empty() || per_row <= 0) throw RunError(png_path + ": no frames to draw");
  int cell_w = 0, cell_h = 0;
  for (const RgbImage& im : images) {
    cell_w = std::max(cell_w, im.width);
    cell_h = std::max(cell_h, im.height);
  }
  const int caption_h = 22, title_h = 30, gap = 6;
  const int n = static_cast<int>(images.size());
  const int cols = std::min(per_row, n), rows = (n + per_row - 1) / per_row;
  cv::Mat strip(title_h + rows * (cell_h + caption_h + gap), cols * (cell_w + gap) + gap, CV_8UC3,
                cv::Scalar(250, 250, 250));
  cv::putText(strip, title, cv::Point(gap, 20), cv::FONT_HERSHEY_SIMPLEX, 0.55,
              cv::Scalar(30, 30, 30), 1, cv::LINE_AA);
  for (int i = 0; i < n; ++i) {
    const RgbImage& im = images[i];
    const int x = gap + (i % per_row) * (cell_w + gap);
    const int y = title_h + (i / per_row) * (cell_h + caption_h + gap);
    if (im.width > 0 && im.height > 0 &&
        im.rgb.size() == size_t(im.width) * size_t(im.height) * 3) {
      const cv::Mat rgb(im.height, im.width, CV_8UC3, const_cast<uint8_t*>(im.rgb.data()));
      cv::Mat bgr;
      cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
      bgr.copyTo(strip(cv::Rect(x, y, im.width, im.height)));
    }
    if (i < static_cast<int>(captions.size())) {
      cv::putText(strip, captions[i], cv::Point(x, y + cell_h + 16), cv::FONT_HERSHEY_SIMPLEX, 0.45,
                  cv::Scalar(30, 30, 30), 1, cv::LINE_AA);
    }
  }
  writeFileAtomically(png_path, [&](const std::string& tmp) { return cv::imwrite(tmp, strip); });
}

}  // namespace ferroclimb

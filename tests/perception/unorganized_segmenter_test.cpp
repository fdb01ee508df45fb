#include "ferroclimb/perception/unorganized_segmenter.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "perception/synthetic_frames.h"

namespace ferroclimb {
namespace {

using test::Rect;

// An unorganized cloud: the organized render with its invalid points dropped and the rest shuffled.
pcl::PointCloud<pcl::PointXYZ> unorganized(const std::vector<Rect>& rects) {
  const auto organized = test::render(rects, test::SyntheticCamera{});
  pcl::PointCloud<pcl::PointXYZ> out;
  for (const auto& p : organized.points) {
    if (std::isfinite(p.z)) out.push_back(p);
  }
  std::mt19937 rng(5);
  std::shuffle(out.points.begin(), out.points.end(), rng);
  out.width = out.size();
  out.height = 1;
  return out;
}

TEST(UnorganizedSegmenter, FindsBothSurfacesOfAConcaveCorner) {
  const std::vector<Rect> rects = {
      {Eigen::Vector3d(0, 0.3, 0.8), Eigen::Vector3d(1.5, 0, 0), Eigen::Vector3d(0, 0, 0.8)},
      {Eigen::Vector3d(0, -0.7, 1.6), Eigen::Vector3d(1.5, 0, 0), Eigen::Vector3d(0, 1.0, 0)},
  };
  const auto cloud = unorganized(rects);
  const PlaneSegmentation seg = segmentUnorganized(cloud);
  ASSERT_EQ(seg.labels.size(), cloud.size());
  // The two largest planes are the floor (normal -y, d 0.3) and the wall (normal -z, d 1.6).
  std::vector<PlaneSegment> planes = seg.planes;
  std::sort(planes.begin(), planes.end(),
            [](const auto& a, const auto& b) { return a.inliers > b.inliers; });
  ASSERT_GE(planes.size(), 2u);
  int found = 0;
  for (int i = 0; i < 2; ++i) {
    const auto& p = planes[i];
    if (p.normal.dot(-Eigen::Vector3d::UnitY()) > std::cos(0.035) && std::abs(p.d - 0.3) < 0.01)
      ++found;
    if (p.normal.dot(-Eigen::Vector3d::UnitZ()) > std::cos(0.035) && std::abs(p.d - 1.6) < 0.01)
      ++found;
  }
  EXPECT_EQ(found, 2);
  size_t labelled = 0;
  for (int l : seg.labels) labelled += l >= 0;
  EXPECT_GT(labelled, 0.9 * cloud.size());
  bool concave_90 = false;
  for (const auto& c : seg.corners) {
    concave_90 |= c.type == CornerType::kConcave && std::abs(c.angle_deg - 90.0) < 3.0;
  }
  EXPECT_TRUE(concave_90);
}

TEST(UnorganizedSegmenter, ReturnsNothingForTooFewPoints) {
  pcl::PointCloud<pcl::PointXYZ> cloud;
  cloud.push_back(pcl::PointXYZ(0, 0, 1));
  EXPECT_TRUE(segmentUnorganized(cloud).planes.empty());
}

}  // namespace
}  // namespace ferroclimb

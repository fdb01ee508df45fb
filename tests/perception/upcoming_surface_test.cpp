#include "ferroclimb/perception/upcoming_surface.h"

#include <gtest/gtest.h>

#include "perception/synthetic_frames.h"

namespace ferroclimb {
namespace {

using test::Rect;

TEST(UpcomingSurface, FitsTheWallAheadInTheCentralPatch) {
  const std::vector<Rect> wall = {
      {Eigen::Vector3d(0, 0, 1.2), Eigen::Vector3d(2, 0, 0), Eigen::Vector3d(0, 2, 0)}};
  const UpcomingSurface s = fitCentralPatch(test::render(wall, test::SyntheticCamera{}));
  ASSERT_TRUE(s.found);
  EXPECT_GT(s.normal.dot(-Eigen::Vector3d::UnitZ()), std::cos(0.5 * 3.14159265358979323846 / 180));
  EXPECT_NEAR(s.axis_distance_m, 1.2, 0.005);
}

TEST(UpcomingSurface, BlendsTwoSurfacesWhenACornerFillsThePatch) {
  // The weakness the segmenter fixes: with a concave corner in the middle of the view, one plane
  // through the patch matches neither surface.
  const std::vector<Rect> corner = {
      {Eigen::Vector3d(0, 0.3, 0.8), Eigen::Vector3d(1.5, 0, 0), Eigen::Vector3d(0, 0, 0.8)},
      {Eigen::Vector3d(0, -0.7, 1.6), Eigen::Vector3d(1.5, 0, 0), Eigen::Vector3d(0, 1.0, 0)},
  };
  test::SyntheticCamera cam;
  cam.cy = 0.5 * cam.height - cam.fy * 0.3 / 1.6;  // aim the corner line at the image centre
  const UpcomingSurface s = fitCentralPatch(test::render(corner, cam), 0.3);
  ASSERT_TRUE(s.found);
  const double to_wall = std::acos(std::abs(s.normal.z())) * 180 / 3.14159265358979323846;
  const double to_floor = std::acos(std::abs(s.normal.y())) * 180 / 3.14159265358979323846;
  EXPECT_GT(to_wall, 10.0);
  EXPECT_GT(to_floor, 10.0);
}

TEST(UpcomingSurface, ReportsNothingWithoutPoints) {
  pcl::PointCloud<pcl::PointXYZ> cloud(64, 48);
  for (auto& p : cloud.points) p.z = std::numeric_limits<float>::quiet_NaN();
  EXPECT_FALSE(fitCentralPatch(cloud).found);
}

}  // namespace
}  // namespace ferroclimb

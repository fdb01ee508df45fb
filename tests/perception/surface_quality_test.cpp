#include "ferroclimb/perception/surface_quality.h"

#include <gtest/gtest.h>

#include "ferroclimb/perception/plane_segmenter.h"
#include "perception/synthetic_frames.h"

namespace ferroclimb {
namespace {

using test::Rect;
using test::render;
using test::SyntheticCamera;

class SurfaceQualityTest : public ::testing::Test {
 protected:
  void SetUp() override {
    robot_ = RobotModel::load(FERROCLIMB_SOURCE_DIR "/config/magnecko.yaml");
  }
  RobotModel robot_;
  // A steel plate 0.8 m ahead facing the camera, 1.2 m × 0.8 m.
  const std::vector<Rect> plate_ = {
      {Eigen::Vector3d(0, 0, 0.8), Eigen::Vector3d(0.6, 0, 0), Eigen::Vector3d(0, 0.4, 0)}};
};

TEST_F(SurfaceQualityTest, ACleanPlateSeenThroughSensorNoiseReadsAsSmoothAndHolds) {
  const auto cloud = render(plate_, SyntheticCamera{});
  PlaneSegmenter segmenter;
  const auto seg = segmenter.segment(cloud);
  ASSERT_EQ(seg.planes.size(), 1u);
  const auto q = assessSurfaceQuality(cloud, seg, robot_.adhesion());
  ASSERT_EQ(q.size(), 1u);
  EXPECT_GT(q[0].patches.size(), 100u);
  EXPECT_LT(q[0].roughness_m, 0.0003);
  EXPECT_GT(q[0].adhesion, 0.9);
  EXPECT_LT(q[0].hole_fraction, 0.02);
  int edge = 0;
  for (const auto& p : q[0].patches) edge += p.at_edge;
  EXPECT_GT(edge, 0) << "patches along the plate's rim are at its edge";
  EXPECT_LT(edge, static_cast<int>(q[0].patches.size()) / 3);
}

TEST_F(SurfaceQualityTest, ARustyPatchShowsUpAsRougherAndWeaker) {
  SyntheticCamera cam;
  const Eigen::Vector3d spot(0.25, 0.1, 0.8);
  cam.rough_spots.push_back({spot, 0.12, 0.002});  // 2 mm relief, as the camera model gives rust
  const auto cloud = render(plate_, cam);
  PlaneSegmenter segmenter;
  const auto seg = segmenter.segment(cloud);
  ASSERT_EQ(seg.planes.size(), 1u);
  const auto q = assessSurfaceQuality(cloud, seg, robot_.adhesion());
  std::vector<double> inside, outside;
  for (const auto& p : q[0].patches) {
    if (p.at_edge) continue;
    const double r = (p.center - spot).norm();
    if (r < 0.07) inside.push_back(p.adhesion);
    if (r > 0.2) outside.push_back(p.adhesion);
  }
  ASSERT_GE(inside.size(), 3u);
  ASSERT_GE(outside.size(), 20u);
  double mean_in = 0, mean_out = 0;
  for (double a : inside) mean_in += a / inside.size();
  for (double a : outside) mean_out += a / outside.size();
  EXPECT_GT(mean_out, 0.9);
  EXPECT_LT(mean_in, 0.75) << "rust costs adhesion";
  EXPECT_LT(mean_in, mean_out - 0.2);
}

TEST_F(SurfaceQualityTest, HolesInASegmentAreCounted) {
  // The plate with a square cut out of its middle (four rectangles around a hole).
  const std::vector<Rect> frame = {
      {Eigen::Vector3d(-0.4, 0, 0.8), Eigen::Vector3d(0.2, 0, 0), Eigen::Vector3d(0, 0.4, 0)},
      {Eigen::Vector3d(0.4, 0, 0.8), Eigen::Vector3d(0.2, 0, 0), Eigen::Vector3d(0, 0.4, 0)},
      {Eigen::Vector3d(0, -0.3, 0.8), Eigen::Vector3d(0.2, 0, 0), Eigen::Vector3d(0, 0.1, 0)},
      {Eigen::Vector3d(0, 0.3, 0.8), Eigen::Vector3d(0.2, 0, 0), Eigen::Vector3d(0, 0.1, 0)},
  };
  const auto cloud = render(frame, SyntheticCamera{});
  PlaneSegmenter segmenter;
  const auto seg = segmenter.segment(cloud);
  ASSERT_EQ(seg.planes.size(), 1u) << "one plate, one plane";
  const auto q = assessSurfaceQuality(cloud, seg, robot_.adhesion());
  int near_hole_edge = 0;
  for (const auto& p : q[0].patches)
    near_hole_edge += p.at_edge && std::abs(p.center.x()) < 0.25 && std::abs(p.center.y()) < 0.25;
  EXPECT_GT(near_hole_edge, 4) << "patches around the hole are edges";
}

}  // namespace
}  // namespace ferroclimb

#include "ferroclimb/perception/plane_segmenter.h"

#include <gtest/gtest.h>
#include <pcl/io/pcd_io.h>

#include <cmath>

#include "ferroclimb/core/errors.h"
#include "perception/synthetic_frames.h"

namespace ferroclimb {
namespace {

using test::Rect;
using test::render;
using test::SyntheticCamera;

constexpr double kDeg = 3.14159265358979323846 / 180.0;

double angleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) / kDeg;
}

// The plane of `seg` closest in normal and offset to the true plane (n toward the sensor), or
// nullptr.
const PlaneSegment* match(const PlaneSegmentation& seg, const Eigen::Vector3d& n, double d) {
  const PlaneSegment* best = nullptr;
  double best_score = 1e9;
  for (const auto& p : seg.planes) {
    const double score = angleDeg(p.normal, n) + 100.0 * std::abs(p.d - d);
    if (score < best_score) {
      best_score = score;
      best = &p;
    }
  }
  return best;
}

// The true plane of a rectangle in the camera frame, normal toward the sensor.
std::pair<Eigen::Vector3d, double> truePlane(const Rect& r) {
  Eigen::Vector3d n = r.normal();
  if (n.dot(r.centre) > 0) n = -n;
  return {n, -n.dot(r.centre)};
}

// Floor 0.3 m below the camera and a wall 1.6 m ahead meeting it in a concave 90° corner (camera
// looking level).
std::vector<Rect> concaveCorner() {
  return {
      {Eigen::Vector3d(0, 0.3, 0.8), Eigen::Vector3d(1.5, 0, 0),
       Eigen::Vector3d(0, 0, 0.8)},  // floor, y down
      {Eigen::Vector3d(0, -0.7, 1.6), Eigen::Vector3d(1.5, 0, 0),
       Eigen::Vector3d(0, 1.0, 0)},  // wall
  };
}

TEST(PlaneSegmenter, FindsBothSurfacesOfAConcaveCornerAtTheRightPlace) {
  const auto rects = concaveCorner();
  const auto cloud = render(rects, SyntheticCamera{});
  PlaneSegmenter segmenter;
  const PlaneSegmentation seg = segmenter.segment(cloud);
  ASSERT_EQ(seg.planes.size(), 2u);
  for (const auto& r : rects) {
    const auto [n, d] = truePlane(r);
    const PlaneSegment* p = match(seg, n, d);
    ASSERT_NE(p, nullptr);
    EXPECT_LT(angleDeg(p->normal, n), 1.0);
    EXPECT_LT(std::abs(p->d - d), 0.01);
    EXPECT_GT(p->area_m2, 0.2);
    EXPECT_GE(p->boundary.size(), 4u);
    for (const auto& b : p->boundary)
      EXPECT_LT(std::abs(p->distance(b)), 1e-6) << "boundary lies on the plane";
  }
  ASSERT_EQ(seg.corners.size(), 1u);
  const CornerLine& c = seg.corners[0];
  EXPECT_EQ(c.type, CornerType::kConcave);
  EXPECT_NEAR(c.angle_deg, 90.0, 2.0);
  EXPECT_LT(angleDeg(c.direction, Eigen::Vector3d::UnitX()) > 90
                ? 180 - angleDeg(c.direction, Eigen::Vector3d::UnitX())
                : angleDeg(c.direction, Eigen::Vector3d::UnitX()),
            2.0);
  // The corner line is y = 0.3, z = 1.6: its closest point to the sensor is (0, 0.3, 1.6).
  EXPECT_NEAR(c.distance_m, std::hypot(0.3, 1.6), 0.02);
  EXPECT_NEAR(c.point.y(), 0.3, 0.02);
  EXPECT_NEAR(c.point.z(), 1.6, 0.02);
}

TEST(PlaneSegmenter, LabelsNearlyEveryPixelOfEachSurface) {
  const auto rects = concaveCorner();
  std::vector<int> truth;
  const auto cloud = render(rects, SyntheticCamera{}, &truth);
  PlaneSegmenter segmenter;
  const PlaneSegmentation seg = segmenter.segment(cloud);
  ASSERT_EQ(seg.planes.size(), 2u);
  // Map each true surface to the plane most of its pixels got, then count agreement.
  for (int t = 0; t < 2; ++t) {
    std::map<int, int> votes;
    int total = 0;
    for (size_t i = 0; i < truth.size(); ++i) {
      if (truth[i] != t) continue;
      ++total;
      if (seg.labels[i] >= 0) ++votes[seg.labels[i]];
    }
    int best = 0;
    for (const auto& [label, count] : votes) best = std::max(best, count);
    EXPECT_GT(best, 0.95 * total) << "surface " << t;
  }
}

TEST(PlaneSegmenter, KeepsParallelSurfacesFifteenCentimetresApartSeparate) {
  // Two walls facing the camera side by side, at 2.00 m and 2.15 m: CAPE merges these into one
  // plane.
  const std::vector<Rect> rects = {
      {Eigen::Vector3d(-0.6, 0, 2.0), Eigen::Vector3d(0.6, 0, 0), Eigen::Vector3d(0, 1.0, 0)},
      {Eigen::Vector3d(0.6, 0, 2.15), Eigen::Vector3d(0.6, 0, 0), Eigen::Vector3d(0, 1.0, 0)},
  };
  PlaneSegmenter segmenter;
  const PlaneSegmentation seg = segmenter.segment(render(rects, SyntheticCamera{}));
  ASSERT_EQ(seg.planes.size(), 2u);
  for (const auto& r : rects) {
    const auto [n, d] = truePlane(r);
    const PlaneSegment* p = match(seg, n, d);
    EXPECT_LT(std::abs(p->d - d), 0.01);
  }
  EXPECT_TRUE(seg.corners.empty()) << "parallel surfaces make no corner";
}

TEST(PlaneSegmenter, FindsAnOccludedPlateOnceOnBothSidesOfWhatHidesIt) {
  // A plate 1.5 m ahead with a bar 0.3 m in front of it across the middle: the plate is seen in two
  // pieces that do not touch in the image, and is one surface.
  const std::vector<Rect> rects = {
      {Eigen::Vector3d(0, 0, 1.5), Eigen::Vector3d(1.5, 0, 0), Eigen::Vector3d(0, 1.0, 0)},
      {Eigen::Vector3d(0, 0, 1.2), Eigen::Vector3d(1.5, 0, 0), Eigen::Vector3d(0, 0.08, 0)},
  };
  PlaneSegmenter segmenter;
  const PlaneSegmentation seg = segmenter.segment(render(rects, SyntheticCamera{}));
  int plate = 0;
  for (const auto& p : seg.planes)
    plate += std::abs(p.d - 1.5) < 0.01 && angleDeg(p.normal, -Eigen::Vector3d::UnitZ()) < 1;
  EXPECT_EQ(plate, 1);
  // Still two parallel surfaces 0.3 m apart, not one.
  int bar = 0;
  for (const auto& p : seg.planes) bar += std::abs(p.d - 1.2) < 0.01;
  EXPECT_EQ(bar, 1);
}

TEST(PlaneSegmenter, FindsAWallFiveMetresAway) {
  // Floor in the foreground, a back wall at 5 m with D435-like noise (σ ≈ 9 cm there): CAPE loses
  // it.
  const std::vector<Rect> rects = {
      {Eigen::Vector3d(0, 0.5, 2.5), Eigen::Vector3d(3.0, 0, 0), Eigen::Vector3d(0, 0, 2.5)},
      {Eigen::Vector3d(0, -1.0, 5.0), Eigen::Vector3d(4.0, 0, 0), Eigen::Vector3d(0, 1.5, 0)},
  };
  PlaneSegmenter segmenter;
  const PlaneSegmentation seg = segmenter.segment(render(rects, SyntheticCamera{}));
  const auto [n, d] = truePlane(rects[1]);
  const PlaneSegment* wall = match(seg, n, d);
  ASSERT_NE(wall, nullptr);
  EXPECT_LT(angleDeg(wall->normal, n), 2.0);
  EXPECT_LT(std::abs(wall->d - d), 0.03);
  int walls = 0;
  for (const auto& p : seg.planes) walls += angleDeg(p.normal, n) < 5.0;
  EXPECT_EQ(walls, 1) << "the far wall is found once";
}

TEST(PlaneSegmenter, ClassifiesAConvexEdgeAsConvex) {
  // The top and front of a box whose edge is 1.5 m ahead, seen by a camera pitched 30° down. In the
  // camera frame the world's up is U and its horizontal forward h.
  const double c = std::cos(30 * kDeg), s = std::sin(30 * kDeg);
  const Eigen::Vector3d U(0, -c, -s), h(0, -s, c), edge(0, 0, 1.5), x(0.8, 0, 0);
  const std::vector<Rect> rects = {
      {edge + 0.25 * h, x, 0.25 * h},  // top, behind the edge
      {edge - 0.25 * U, x, 0.25 * U},  // front, below the edge
  };
  PlaneSegmenter segmenter;
  const PlaneSegmentation seg = segmenter.segment(render(rects, SyntheticCamera{}));
  ASSERT_EQ(seg.planes.size(), 2u);
  ASSERT_EQ(seg.corners.size(), 1u);
  EXPECT_EQ(seg.corners[0].type, CornerType::kConvex);
  EXPECT_NEAR(seg.corners[0].angle_deg, 90.0, 2.0);
}

TEST(PlaneSegmenter, ReturnsNothingForAnAllNanFrame) {
  pcl::PointCloud<pcl::PointXYZ> cloud(640, 480);
  for (auto& p : cloud.points) p.x = p.y = p.z = std::numeric_limits<float>::quiet_NaN();
  PlaneSegmenter segmenter;
  const PlaneSegmentation seg = segmenter.segment(cloud);
  EXPECT_TRUE(seg.planes.empty());
  EXPECT_TRUE(seg.corners.empty());
  EXPECT_EQ(seg.labels.size(), 640u * 480u);
}

TEST(PlaneSegmenter, RejectsAnUnorganizedCloud) {
  pcl::PointCloud<pcl::PointXYZ> cloud;
  cloud.resize(1000);
  cloud.width = 1000;
  cloud.height = 1;
  PlaneSegmenter segmenter;
  EXPECT_THROW(segmenter.segment(cloud), InputError);
}

// Real Kinect captures of one room from a slowly moving camera.
class RealCaptures : public ::testing::Test {
 protected:
  static pcl::PointCloud<pcl::PointXYZ> load(const std::string& name) {
    pcl::PointCloud<pcl::PointXYZ> cloud;
    const std::string path = std::string(FERROCLIMB_SOURCE_DIR) + "/datasets/real/" + name;
    EXPECT_EQ(pcl::io::loadPCDFile(path, cloud), 0) << path;
    return cloud;
  }
};

TEST_F(RealCaptures, FindsTheFloorOfTheGrabberSequenceInEveryFrameAtTheSamePlace) {
  PlaneSegmenter segmenter;
  std::vector<PlaneSegment> floors;
  for (const char* f : {"frame_20121214T142255.814212.pcd", "frame_20121214T142256.068683.pcd",
                        "frame_20121214T142256.332395.pcd"}) {
    const PlaneSegmentation seg = segmenter.segment(load(f));
    ASSERT_FALSE(seg.planes.empty());
    const auto largest =
        std::max_element(seg.planes.begin(), seg.planes.end(),
                         [](const auto& a, const auto& b) { return a.inliers < b.inliers; });
    EXPECT_GT(largest->inliers, 100000) << "the floor fills much of the view";
    EXPECT_LT(largest->rms_m, 0.01);
    floors.push_back(*largest);
  }
  for (size_t i = 1; i < floors.size(); ++i) {
    EXPECT_LT(angleDeg(floors[i].normal, floors[0].normal), 2.0);
    EXPECT_LT(std::abs(floors[i].d - floors[0].d), 0.02);
  }
}

TEST_F(RealCaptures, FindsWallsAndFloorOfTheRoomAtRightAngles) {
  PlaneSegmenter segmenter;
  const auto cloud = load("frame_20121214T142255.814212.pcd");
  const PlaneSegmentation seg = segmenter.segment(cloud);
  ASSERT_FALSE(seg.planes.empty());
  const auto floor =
      std::max_element(seg.planes.begin(), seg.planes.end(),
                       [](const auto& a, const auto& b) { return a.inliers < b.inliers; });
  // The dominant planes (each at least 2 % of the image) that meet the floor: the two walls behind
  // it.
  int walls = 0;
  for (const auto& c : seg.corners) {
    if (c.plane_a != floor->id && c.plane_b != floor->id) continue;
    const auto& other = seg.planes[c.plane_a == floor->id ? c.plane_b : c.plane_a];
    if (other.inliers < 0.02 * cloud.size()) continue;
    EXPECT_EQ(c.type, CornerType::kConcave) << "plane " << other.id;
    EXPECT_NEAR(c.angle_deg, 90.0, 3.0) << "plane " << other.id;
    ++walls;
  }
  EXPECT_GE(walls, 2);
}

TEST_F(RealCaptures, FindsTheSameDominantPlanesInConsecutiveFramesOfTheRoom) {
  // capture0002..0005: one room from a slowly moving camera. The three largest planes of each frame
  // reappear in the next one, turned and shifted by no more than the camera moved between captures.
  PlaneSegmenter segmenter;
  std::vector<std::vector<PlaneSegment>> dominant;
  for (const char* f :
       {"capture0002.pcd", "capture0003.pcd", "capture0004.pcd", "capture0005.pcd"}) {
    std::vector<PlaneSegment> planes = segmenter.segment(load(f)).planes;
    std::sort(planes.begin(), planes.end(),
              [](const auto& a, const auto& b) { return a.inliers > b.inliers; });
    ASSERT_GE(planes.size(), 3u) << f;
    planes.resize(3);
    dominant.push_back(planes);
  }
  for (size_t k = 0; k + 1 < dominant.size(); ++k) {
    for (const auto& p : dominant[k]) {
      bool found = false;
      for (const auto& q : dominant[k + 1]) {
        found |= angleDeg(p.normal, q.normal) < 6.0 && std::abs(p.d - q.d) < 0.15;
      }
      EXPECT_TRUE(found) << "frame " << k << " plane n=" << p.normal.transpose() << " d=" << p.d;
    }
  }
}

}  // namespace
}  // namespace ferroclimb

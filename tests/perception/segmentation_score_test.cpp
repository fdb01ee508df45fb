#include "ferroclimb/perception/segmentation_score.h"

#include <gtest/gtest.h>

namespace ferroclimb {
namespace {

// A 100 × 10 image: truth regions 0 (columns 0-49) and 1 (columns 50-99).
std::vector<int> twoHalves() {
  std::vector<int> t(1000);
  for (int i = 0; i < 1000; ++i) t[i] = (i % 100) < 50 ? 0 : 1;
  return t;
}

PlaneSegmentation segmentation(const std::vector<int>& labels, int planes) {
  PlaneSegmentation seg;
  seg.width = 100;
  seg.height = 10;
  seg.labels = labels;
  for (int i = 0; i < planes; ++i) {
    PlaneSegment p;
    p.id = i;
    p.normal = Eigen::Vector3d(0, 0, -1);
    p.d = 1.0 + 0.01 * i;
    seg.planes.push_back(p);
  }
  return seg;
}

const std::vector<TruthPlane> kTruth = {{0, Eigen::Vector3d(0, 0, -1), 1.0},
                                        {1, Eigen::Vector3d(0, 0, -1), 1.0}};

TEST(SegmentationScore, CountsAPerfectSegmentationAsCorrect) {
  const auto s = scoreSegmentation(segmentation(twoHalves(), 2), twoHalves(), kTruth);
  EXPECT_EQ(s.truth_regions, 2);
  EXPECT_EQ(s.correct, 2);
  EXPECT_EQ(s.noise, 0);
  ASSERT_EQ(s.errors.size(), 2u);
  EXPECT_NEAR(s.errors[1].offset_error_m, 0.01, 1e-12);
  EXPECT_DOUBLE_EQ(s.correctRate(), 1.0);
}

TEST(SegmentationScore, DetectsOverAndUnderSegmentation) {
  // Truth 0 split in two detected halves; truth 1 merged... with nothing else: split only.
  std::vector<int> split(1000);
  for (int i = 0; i < 1000; ++i) split[i] = (i % 100) < 25 ? 0 : (i % 100) < 50 ? 1 : 2;
  const auto s = scoreSegmentation(segmentation(split, 3), twoHalves(), kTruth);
  EXPECT_EQ(s.correct, 1);
  EXPECT_EQ(s.over_segmented, 1);
  const auto merged =
      scoreSegmentation(segmentation(std::vector<int>(1000, 0), 1), twoHalves(), kTruth);
  EXPECT_EQ(merged.correct, 0);
  EXPECT_EQ(merged.under_segmented, 2);
}

TEST(SegmentationScore, CountsMissedRegionsAndNoise) {
  std::vector<int> labels(1000, -1);
  for (int i = 0; i < 1000; ++i) {
    if ((i % 100) >= 50) labels[i] = 0;
  }
  const auto s = scoreSegmentation(segmentation(labels, 1), twoHalves(), kTruth);
  EXPECT_EQ(s.correct, 1);
  EXPECT_EQ(s.missed, 1);
  // A detection where no truth is: noise.
  std::vector<int> truth(1000, -1);
  const auto n = scoreSegmentation(segmentation(labels, 1), truth, kTruth);
  EXPECT_EQ(n.truth_regions, 0);
  EXPECT_EQ(n.noise, 1);
}

}  // namespace
}  // namespace ferroclimb

// SurfaceMap files: save/load keeps every attribute, bad files are InputErrors naming the file,
// .bt opens in OctoMap, the PLY holds every surface voxel, the picture is written.

#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "ferroclimb/core/errors.h"
#include "ferroclimb/mapping/map_image.h"
#include "ferroclimb/mapping/surface_map.h"
#include "mapping/mapping_test_support.h"

namespace ferroclimb {
namespace {

namespace fs = std::filesystem;

class MapFiles : public ::testing::Test {
 protected:
  MapFiles() : mesh_(loadScene(test::sceneFile("wall_to_ceiling"))) {
    dir_ = fs::path(FERROCLIMB_BINARY_DIR) / "test_output" / "mapping" /
           ::testing::UnitTest::GetInstance()->current_test_info()->name();
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  /// Three frames of the corner, so that planes, moments, trajectory and free space all exist.
  void integrateFrames(SurfaceMap& map, int first, int count) {
    for (int i = first; i < first + count; ++i) {
      const auto T = test::lookAt({-0.9 + 0.05 * i, -0.2 + 0.1 * i, 1.6}, {0.0, 0.0, 2.3});
      const auto f = test::renderFrame(mesh_, T, cam_, 0.0036, i + 1);
      std::vector<int> faces;
      const auto seg = test::truthSegmentation(f, mesh_, &faces);
      std::vector<double> q;
      for (size_t k = 0; k < faces.size(); ++k) q.push_back(0.3 + 0.1 * k);
      map.integrate(f.cloud, T, seg, q, cam_);
    }
  }
  std::vector<uint8_t> readBytes(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    return std::vector<uint8_t>((std::istreambuf_iterator<char>(in)),
                                std::istreambuf_iterator<char>());
  }
  void writeBytes(const fs::path& p, const std::vector<uint8_t>& bytes) {
    std::ofstream out(p, std::ios::binary);
    out.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
  }
  void expectSameVoxels(const SurfaceMap& a, const SurfaceMap& b) {
    const auto va = a.allSurfaceVoxels(), vb = b.allSurfaceVoxels();
    ASSERT_EQ(va.size(), vb.size());
    for (size_t i = 0; i < va.size(); ++i) {
      ASSERT_EQ(va[i].center_world, vb[i].center_world);
      EXPECT_EQ(va[i].surface_point_world, vb[i].surface_point_world);
      EXPECT_EQ(va[i].n_world, vb[i].n_world);
      EXPECT_EQ(va[i].quality, vb[i].quality);
      EXPECT_EQ(va[i].plane_id, vb[i].plane_id);
      EXPECT_EQ(va[i].observations, vb[i].observations);
      EXPECT_EQ(va[i].occupancy, vb[i].occupancy);
    }
  }
  SceneMesh mesh_;
  CameraInfo cam_ = test::testCamera(212, 120);
  fs::path dir_;
};

TEST_F(MapFiles, SaveAndLoadKeepEveryAttribute) {
  SurfaceMapConfig config;
  config.resolution_m = 0.025;
  config.max_range_m = 2.5;
  config.unknown_space = UnknownSpace::kFree;
  config.plane_gap_m = 0.07;
  SurfaceMap map(config);
  integrateFrames(map, 0, 3);
  const fs::path file = dir_ / "map.ot";
  map.save(file.string());
  const SurfaceMap loaded = SurfaceMap::load(file.string());

  EXPECT_EQ(loaded.resolution(), 0.025);
  EXPECT_EQ(loaded.config().max_range_m, 2.5);
  EXPECT_EQ(loaded.config().unknown_space, UnknownSpace::kFree);
  EXPECT_EQ(loaded.config().plane_gap_m, 0.07);
  expectSameVoxels(map, loaded);
  ASSERT_EQ(map.planes().size(), loaded.planes().size());
  for (size_t i = 0; i < map.planes().size(); ++i) {
    const MapPlane &a = map.planes()[i], &b = loaded.planes()[i];
    EXPECT_EQ(a.id, b.id);
    EXPECT_EQ(a.n_world, b.n_world);
    EXPECT_EQ(a.d, b.d);
    EXPECT_EQ(a.centroid_world, b.centroid_world);
    EXPECT_EQ(a.frames, b.frames);
    EXPECT_EQ(a.merged_into, b.merged_into);
    EXPECT_EQ(a.planar, b.planar);
  }
  ASSERT_EQ(map.trajectory().size(), 3u);
  ASSERT_EQ(loaded.trajectory().size(), 3u);
  for (size_t i = 0; i < 3; ++i)
    EXPECT_TRUE(map.trajectory()[i].isApprox(loaded.trajectory()[i], 1e-12));
  const MapStatistics sa = map.statistics(), sb = loaded.statistics();
  EXPECT_EQ(sa.nodes, sb.nodes);
  EXPECT_EQ(sa.free_leaves, sb.free_leaves);
  EXPECT_EQ(sa.frames, sb.frames);
  std::mt19937 rng(3);
  for (int i = 0; i < 2000; ++i) {
    const Eigen::Vector3d p(std::uniform_real_distribution<double>(-1.5, 0.3)(rng),
                            std::uniform_real_distribution<double>(-1.0, 1.0)(rng),
                            std::uniform_real_distribution<double>(1.0, 2.8)(rng));
    ASSERT_EQ(map.occupancy(p), loaded.occupancy(p));
  }
  // The loaded map carries on exactly as the original: plane moments and ids came along.
  SurfaceMap reloaded = SurfaceMap::load(file.string());
  integrateFrames(map, 3, 2);
  integrateFrames(reloaded, 3, 2);
  expectSameVoxels(map, reloaded);
  EXPECT_EQ(map.planes().size(), reloaded.planes().size());
  EXPECT_EQ(map.planes().back().n_world, reloaded.planes().back().n_world);
}

TEST_F(MapFiles, EveryConfigurationKeyRoundTrips) {
  // Every key away from its default, so that a field written or read out of order shows.
  SurfaceMapConfig c;
  c.resolution_m = 0.03;
  c.prob_hit = 0.71;
  c.prob_miss = 0.41;
  c.occupancy_threshold = 0.52;
  c.clamp_min = 0.13;
  c.clamp_max = 0.96;
  c.max_range_m = 2.9;
  c.max_range_unlabelled_m = 1.9;
  c.label_tolerance_m = 0.006;
  c.label_tolerance_per_m2 = 0.013;
  c.pixel_stride = 2;
  c.min_points_per_voxel = 3;
  c.snap_to_planes = false;
  c.min_plane_fraction = 0.55;
  c.min_points_for_local_normal = 7;
  c.unlabelled_quality = 0.05;
  c.carve_free_space = false;
  c.carve_margin_m = 0.011;
  c.carve_min_cell_m = 0.05;
  c.carve_max_cell_m = 0.6;
  c.carve_fine_depth_m = 1.1;
  c.plane_normal_tolerance_deg = 4.5;
  c.plane_offset_tolerance_m = 0.025;
  c.plane_gap_m = 0.12;
  c.unknown_space = UnknownSpace::kFree;
  SurfaceMap(c).save((dir_ / "config.ot").string());
  const SurfaceMapConfig r = SurfaceMap::load((dir_ / "config.ot").string()).config();
  EXPECT_EQ(r.resolution_m, c.resolution_m);
  EXPECT_EQ(r.prob_hit, c.prob_hit);
  EXPECT_EQ(r.prob_miss, c.prob_miss);
  EXPECT_EQ(r.occupancy_threshold, c.occupancy_threshold);
  EXPECT_EQ(r.clamp_min, c.clamp_min);
  EXPECT_EQ(r.clamp_max, c.clamp_max);
  EXPECT_EQ(r.max_range_m, c.max_range_m);
  EXPECT_EQ(r.max_range_unlabelled_m, c.max_range_unlabelled_m);
  EXPECT_EQ(r.label_tolerance_m, c.label_tolerance_m);
  EXPECT_EQ(r.label_tolerance_per_m2, c.label_tolerance_per_m2);
  EXPECT_EQ(r.pixel_stride, c.pixel_stride);
  EXPECT_EQ(r.min_points_per_voxel, c.min_points_per_voxel);
  EXPECT_EQ(r.snap_to_planes, c.snap_to_planes);
  EXPECT_EQ(r.min_plane_fraction, c.min_plane_fraction);
  EXPECT_EQ(r.min_points_for_local_normal, c.min_points_for_local_normal);
  EXPECT_EQ(r.unlabelled_quality, c.unlabelled_quality);
  EXPECT_EQ(r.carve_free_space, c.carve_free_space);
  EXPECT_EQ(r.carve_margin_m, c.carve_margin_m);
  EXPECT_EQ(r.carve_min_cell_m, c.carve_min_cell_m);
  EXPECT_EQ(r.carve_max_cell_m, c.carve_max_cell_m);
  EXPECT_EQ(r.carve_fine_depth_m, c.carve_fine_depth_m);
  EXPECT_EQ(r.plane_normal_tolerance_deg, c.plane_normal_tolerance_deg);
  EXPECT_EQ(r.plane_offset_tolerance_m, c.plane_offset_tolerance_m);
  EXPECT_EQ(r.plane_gap_m, c.plane_gap_m);
  EXPECT_EQ(r.unknown_space, c.unknown_space);
}

TEST_F(MapFiles, SceneMapsRoundTripToo) {
  const SurfaceMap map = SurfaceMap::fromScene(mesh_, test::robot().adhesion(), 0.04);
  map.save((dir_ / "scene.ot").string());
  const SurfaceMap loaded = SurfaceMap::load((dir_ / "scene.ot").string());
  expectSameVoxels(map, loaded);
  EXPECT_FALSE(loaded.planes().empty());
  EXPECT_EQ(loaded.planes().size(), mesh_.faces().size());
  EXPECT_TRUE(loaded.trajectory().empty());
}

TEST_F(MapFiles, TruncatedCorruptAndForeignFilesAreInputErrorsNamingTheFile) {
  SurfaceMap map;
  integrateFrames(map, 0, 1);
  const fs::path good = dir_ / "good.ot";
  map.save(good.string());
  const std::vector<uint8_t> bytes = readBytes(good);
  ASSERT_GT(bytes.size(), 1000u);
  auto expectInputError = [&](const fs::path& p, const std::string& why) {
    try {
      SurfaceMap::load(p.string());
      ADD_FAILURE() << why << ": loaded";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(p.string()), std::string::npos) << e.what();
    }
  };
  for (size_t length :
       {size_t(0), size_t(5), size_t(20), size_t(40), bytes.size() / 2, bytes.size() - 1}) {
    const fs::path p = dir_ / ("truncated_" + std::to_string(length) + ".ot");
    writeBytes(p, std::vector<uint8_t>(bytes.begin(), bytes.begin() + length));
    expectInputError(p, "truncated to " + std::to_string(length));
  }
  for (size_t at : {size_t(40), bytes.size() / 3, bytes.size() - 1}) {
    std::vector<uint8_t> bad = bytes;
    bad[at] ^= 0x5A;
    const fs::path p = dir_ / ("corrupt_" + std::to_string(at) + ".ot");
    writeBytes(p, bad);
    expectInputError(p, "byte " + std::to_string(at) + " flipped");
  }
  {
    std::vector<uint8_t> bad = bytes;
    bad[8] = 99;  // version
    writeBytes(dir_ / "version.ot", bad);
    try {
      SurfaceMap::load((dir_ / "version.ot").string());
      ADD_FAILURE();
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("version 99"), std::string::npos) << e.what();
    }
  }
  {
    std::vector<uint8_t> longer = bytes;
    longer.push_back(0);
    writeBytes(dir_ / "longer.ot", longer);
    expectInputError(dir_ / "longer.ot", "trailing byte");
  }
  map.exportBt((dir_ / "octomap.bt").string());
  expectInputError(dir_ / "octomap.bt", "an OctoMap file");
  expectInputError(dir_ / "missing.ot", "a missing file");
}

TEST_F(MapFiles, BtExportOpensInOctoMapWithTheSameOccupancy) {
  SurfaceMap map;
  integrateFrames(map, 0, 2);
  const fs::path bt = dir_ / "map.bt";
  map.exportBt(bt.string());
  octomap::OcTree tree(0.1);
  ASSERT_TRUE(tree.readBinary(bt.string()));
  EXPECT_DOUBLE_EQ(tree.getResolution(), map.resolution());
  size_t occupied = 0;
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it)
    if (tree.isNodeOccupied(*it)) {
      const size_t side = size_t(std::lround(it.getSize() / tree.getResolution()));
      occupied += side * side * side;
    }
  EXPECT_EQ(occupied, map.statistics().surface_voxels);
  for (const SurfaceVoxel& v : map.allSurfaceVoxels()) {
    const auto* node = tree.search(v.center_world.x(), v.center_world.y(), v.center_world.z());
    ASSERT_TRUE(node);
    ASSERT_TRUE(tree.isNodeOccupied(node));
  }
  const auto* free_node = tree.search(-0.3, 0.0, 2.0);
  ASSERT_TRUE(free_node);
  EXPECT_FALSE(tree.isNodeOccupied(free_node));
  EXPECT_EQ(tree.search(0.3, 0.0, 2.0), nullptr);  // behind the wall: unknown
}

TEST_F(MapFiles, PlyHoldsEverySurfaceVoxelWithItsAttributes) {
  SurfaceMap map;
  integrateFrames(map, 0, 2);
  const fs::path ply = dir_ / "map.ply";
  map.exportPly(ply.string());
  const std::vector<uint8_t> bytes = readBytes(ply);
  const std::string text(bytes.begin(), bytes.end());
  const size_t end = text.find("end_header\n");
  ASSERT_NE(end, std::string::npos);
  const auto voxels = map.allSurfaceVoxels();
  EXPECT_NE(text.find("element vertex " + std::to_string(voxels.size()) + "\n"), std::string::npos);
  EXPECT_NE(text.find("format binary_little_endian 1.0"), std::string::npos);
  const size_t record = 6 * 4 + 3 + 4 + 4 + 4;
  ASSERT_EQ(bytes.size() - (end + 11), voxels.size() * record);
  for (size_t i : {size_t(0), voxels.size() / 2, voxels.size() - 1}) {
    const uint8_t* r = bytes.data() + end + 11 + i * record;
    float xyz[3], n[3], q;
    int32_t id;
    std::memcpy(xyz, r, 12);
    std::memcpy(n, r + 12, 12);
    std::memcpy(&q, r + 27, 4);
    std::memcpy(&id, r + 31, 4);
    EXPECT_NEAR(xyz[0], voxels[i].surface_point_world.x(), 1e-5);
    EXPECT_NEAR(n[2], voxels[i].n_world.z(), 1e-6);
    EXPECT_NEAR(q, voxels[i].quality, 1e-6);
    EXPECT_EQ(id, voxels[i].plane_id);
    // Colour: red falls and green rises with quality.
    const uint8_t red = r[24], green = r[25];
    EXPECT_EQ(red, uint8_t(std::lround(255 * std::min(1.0, 2 * (1 - voxels[i].quality)))));
    EXPECT_EQ(green, uint8_t(std::lround(255 * std::min(1.0, 2 * voxels[i].quality))));
  }
}

TEST_F(MapFiles, PictureIsWritten) {
  SurfaceMap map;
  integrateFrames(map, 0, 2);
  const fs::path png = dir_ / "map.png";
  MapImageOptions options;
  options.title = "test";
  writeMapImage(map, png.string(), options);
  const cv::Mat image = cv::imread(png.string());
  ASSERT_FALSE(image.empty());
  EXPECT_EQ(image.cols, 2 * options.panel_width);
  EXPECT_GT(image.rows, options.panel_height);
  // Something was drawn in both views (the background is near-white).
  const cv::Mat left = image(cv::Rect(0, 0, options.panel_width, options.panel_height));
  const cv::Mat right =
      image(cv::Rect(options.panel_width, 0, options.panel_width, options.panel_height));
  auto drawn = [](const cv::Mat& panel) {
    cv::Mat grey, mask;
    cv::cvtColor(panel, grey, cv::COLOR_BGR2GRAY);
    cv::threshold(grey, mask, 240, 255, cv::THRESH_BINARY_INV);
    return cv::countNonZero(mask) / double(panel.total());
  };
  EXPECT_GT(drawn(left), 0.05);
  EXPECT_GT(drawn(right), 0.05);
  // The two views colour the same voxels differently (planes against quality).
  cv::Mat diff;
  cv::absdiff(left, right, diff);
  EXPECT_GT(cv::mean(diff)[0] + cv::mean(diff)[1] + cv::mean(diff)[2], 5.0);
  // An empty map still makes a picture.
  writeMapImage(SurfaceMap(), (dir_ / "empty.png").string());
  EXPECT_FALSE(cv::imread((dir_ / "empty.png").string()).empty());
}

}  // namespace
}  // namespace ferroclimb

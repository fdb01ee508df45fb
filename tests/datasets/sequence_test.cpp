// Sequences: the folder writer and reader round trip, every single-file reader (.pcd organized and
// not, .ply, 16-bit .png with intrinsics), the real captures, and what each bad input is told
// (InputError naming the file) — including corrupted files, which must be read or rejected but
// never crash.

#include "ferroclimb/datasets/sequence.h"

#include <gtest/gtest.h>

#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/io/png_io.h>
#include "common/temp_dir.h"

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>
#include <sstream>

#include "ferroclimb/core/errors.h"

namespace ferroclimb {
namespace {

namespace fs = std::filesystem;
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

using ferroclimb::test::TempDir;

CameraInfo smallCamera() {
  CameraInfo camera;
  camera.width = 8;
  camera.height = 6;
  camera.fx = 10.0;
  camera.fy = 11.0;
  camera.cx = 3.5;
  camera.cy = 2.5;
  camera.depth_scale = 0.001;
  camera.min_range_m = 0.1;
  camera.max_range_m = 5.0;
  return camera;
}

/// An organized cloud that is the exact pinhole image of a tilted plane, with a few holes.
Cloud organizedCloud(const CameraInfo& camera, double offset = 0.0) {
  Cloud cloud(camera.width, camera.height);
  cloud.is_dense = false;
  for (int v = 0; v < camera.height; ++v) {
    for (int u = 0; u < camera.width; ++u) {
      pcl::PointXYZ& p = cloud.at(u, v);
      if ((u + 2 * v) % 7 == 3) {
        p.x = p.y = p.z = kNaN;
        continue;
      }
      const double z = 1.0 + 0.05 * u + 0.02 * v + offset;
      p.x = static_cast<float>((u - camera.cx) * z / camera.fx);
      p.y = static_cast<float>((v - camera.cy) * z / camera.fy);
      p.z = static_cast<float>(z);
    }
  }
  return cloud;
}

bool sameCloud(const Cloud& a, const Cloud& b) {
  if (a.width != b.width || a.height != b.height) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    const bool va = std::isfinite(a[i].z), vb = std::isfinite(b[i].z);
    if (va != vb) return false;
    if (va && (a[i].x != b[i].x || a[i].y != b[i].y || a[i].z != b[i].z)) return false;
  }
  return true;
}

void writeText(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

std::string readText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

/// Expects `f` to throw InputError whose message contains every piece of `parts`.
template <typename F>
void expectInputError(F f, const std::vector<std::string>& parts) {
  try {
    f();
    ADD_FAILURE() << "no InputError (expected one mentioning " << parts.front() << ")";
  } catch (const InputError& e) {
    for (const auto& part : parts)
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
  }
}

std::vector<TruthFace> someTruth() {
  TruthFace plane;
  plane.id = 0;
  plane.solid_name = "wall";
  plane.face.solid = 0;
  plane.face.face = 1;
  plane.face.planar = true;
  plane.face.normal_world = Eigen::Vector3d(-1, 0, 0);
  plane.face.d = 0.25;
  plane.face.area_m2 = 7.5;
  TruthFace pipe;
  pipe.id = 1;
  pipe.solid_name = "pipe";
  pipe.face.solid = 1;
  pipe.face.face = 0;
  pipe.face.planar = false;
  pipe.face.axis_point_world = Eigen::Vector3d(1, 2, 3);
  pipe.face.axis_world = Eigen::Vector3d(0, 1, 0);
  pipe.face.radius_m = 0.25;
  pipe.face.area_m2 = 3.14;
  return {plane, pipe};
}

SequenceMeta generatorMeta() {
  SequenceMeta meta;
  meta.source_type = "generator";
  meta.source_name = "test";
  meta.settings = {{"path", "straight"}, {"seed", "7"}};
  meta.scene_file = "/somewhere/wall.yaml";
  meta.frame_rate_hz = 30.0;
  return meta;
}

/// Writes a 3-frame sequence folder with poses, labels and truth.
std::string writeSequence(const TempDir& tmp, SequenceWriter::Options options = {}) {
  const std::string dir = tmp / "seq";
  const CameraInfo camera = smallCamera();
  SequenceWriter writer(dir, camera, generatorMeta(), options);
  writer.setTruthFaces(someTruth());
  for (int i = 0; i < 3; ++i) {
    StampedPose pose;
    pose.t_s = i / 30.0;
    pose.T_world_camera = Eigen::Translation3d(0.1 * i, -0.2, 1.5) *
                          Eigen::AngleAxisd(0.3 * i + 0.1, Eigen::Vector3d(1, 2, 3).normalized());
    std::vector<int> labels(camera.width * camera.height, -1);
    for (size_t k = 0; k < labels.size(); ++k) labels[k] = (k + i) % 3 == 0 ? -1 : int(k % 2);
    writer.addFrame(organizedCloud(camera, 0.1 * i), pose, &labels);
  }
  writer.commit();
  return dir;
}

TEST(SequenceWriter, FolderRoundTripsFramesPosesLabelsAndTruth) {
  TempDir tmp;
  const std::string dir = writeSequence(tmp);
  for (const char* file : {"meta.yaml", "camera.yaml", "poses.csv", "frames/000000.pcd",
                           "frames/000002.pcd", "truth/planes.yaml", "truth/labels/000002.png"}) {
    EXPECT_TRUE(fs::exists(fs::path(dir) / file)) << file;
  }
  const Sequence sequence = Sequence::open(dir);
  EXPECT_EQ(sequence.kind(), Sequence::Kind::kFolder);
  EXPECT_EQ(sequence.name(), "seq");
  ASSERT_EQ(sequence.size(), 3u);
  const CameraInfo& camera = sequence.camera();
  EXPECT_EQ(camera.width, 8);
  EXPECT_EQ(camera.height, 6);
  EXPECT_DOUBLE_EQ(camera.fx, 10.0);
  EXPECT_DOUBLE_EQ(camera.cy, 2.5);
  EXPECT_DOUBLE_EQ(camera.max_range_m, 5.0);
  EXPECT_EQ(sequence.meta().source_type, "generator");
  EXPECT_EQ(sequence.meta().settings.at("seed"), "7");
  EXPECT_EQ(sequence.meta().scene_file, "/somewhere/wall.yaml");
  EXPECT_EQ(sequence.meta().frame_count, 3);
  for (int i = 0; i < 3; ++i) {
    const Frame frame = sequence.frame(i);
    EXPECT_TRUE(sameCloud(*frame.cloud_camera, organizedCloud(smallCamera(), 0.1 * i))) << i;
    ASSERT_TRUE(frame.T_world_camera);
    const Eigen::Isometry3d expected(
        Eigen::Translation3d(0.1 * i, -0.2, 1.5) *
        Eigen::AngleAxisd(0.3 * i + 0.1, Eigen::Vector3d(1, 2, 3).normalized()));
    EXPECT_TRUE(frame.T_world_camera->isApprox(expected, 1e-8)) << i;
    ASSERT_TRUE(frame.timestamp_s);
    EXPECT_NEAR(*frame.timestamp_s, i / 30.0, 1e-9);
    const auto labels = sequence.truthLabels(i);
    ASSERT_TRUE(labels);
    for (size_t k = 0; k < labels->size(); ++k)
      EXPECT_EQ((*labels)[k], (k + i) % 3 == 0 ? -1 : int(k % 2));
  }
  ASSERT_TRUE(sequence.hasTruth());
  ASSERT_EQ(sequence.truthFaces().size(), 2u);
  const TruthFace& plane = sequence.truthFaces()[0];
  EXPECT_EQ(plane.solid_name, "wall");
  EXPECT_TRUE(plane.face.planar);
  EXPECT_TRUE(plane.face.normal_world.isApprox(Eigen::Vector3d(-1, 0, 0)));
  EXPECT_DOUBLE_EQ(plane.face.d, 0.25);
  const TruthFace& pipe = sequence.truthFaces()[1];
  EXPECT_FALSE(pipe.face.planar);
  EXPECT_DOUBLE_EQ(pipe.face.radius_m, 0.25);
  EXPECT_TRUE(pipe.face.axis_point_world.isApprox(Eigen::Vector3d(1, 2, 3)));
  EXPECT_THROW(sequence.frame(3), std::out_of_range);
}

TEST(SequenceWriter, DepthPngFramesKeepDepthToTheDepthScale) {
  TempDir tmp;
  SequenceWriter::Options options;
  options.encoding = SequenceWriter::Options::FrameEncoding::kDepthPng;
  const std::string dir = writeSequence(tmp, options);
  EXPECT_TRUE(fs::exists(fs::path(dir) / "frames/000000.png"));
  const Sequence sequence = Sequence::open(dir);
  const Cloud expected = organizedCloud(smallCamera(), 0.1);
  const Frame frame = sequence.frame(1);
  const Cloud& read = *frame.cloud_camera;
  ASSERT_EQ(read.width, 8u);
  for (size_t i = 0; i < read.size(); ++i) {
    ASSERT_EQ(std::isfinite(read[i].z), std::isfinite(expected[i].z)) << i;
    if (!std::isfinite(read[i].z)) continue;
    EXPECT_NEAR(read[i].z, expected[i].z, 0.0005 + 1e-6);
    EXPECT_NEAR(read[i].x, expected[i].x, 0.001);
  }
}

TEST(SequenceWriter, LeavesNothingBehindWithoutCommit) {
  TempDir tmp;
  {
    SequenceWriter writer(tmp / "seq", smallCamera(), generatorMeta());
    writer.addFrame(organizedCloud(smallCamera()), StampedPose{});
    EXPECT_TRUE(fs::exists(writer.currentDir()));
    EXPECT_NE(writer.currentDir().find("seq.partial-"), std::string::npos);
  }
  EXPECT_TRUE(fs::is_empty(tmp.path())) << "a partial folder was left behind";
}

TEST(SequenceWriter, ReplacesASequenceButNeverAnotherFolder) {
  TempDir tmp;
  writeSequence(tmp);
  writeSequence(tmp);  // replaces the first
  EXPECT_EQ(Sequence::open(tmp / "seq").size(), 3u);
  size_t entries = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(tmp.path())) ++entries;
  EXPECT_EQ(entries, 1u);  // no .partial- or .old- folders left

  fs::create_directories(tmp / "precious");
  writeText(tmp / "precious/notes.txt", "keep me");
  expectInputError([&] { SequenceWriter(tmp / "precious", smallCamera(), generatorMeta()); },
                   {tmp / "precious", "not a sequence folder"});
  EXPECT_EQ(readText(tmp / "precious/notes.txt"), "keep me");
}

TEST(Sequence, ReadsOrganizedPcdAndFitsItsIntrinsics) {
  TempDir tmp;
  CameraInfo camera = smallCamera();
  camera.width = 64;
  camera.height = 48;
  camera.fx = 52.5;
  camera.fy = 52.5;
  camera.cx = 31.5;
  camera.cy = 23.5;
  const Cloud cloud = organizedCloud(camera);
  for (const char* encoding : {"ascii", "binary", "binary_compressed"}) {
    const std::string path = tmp / (std::string("cloud_") + encoding + ".pcd");
    pcl::PCDWriter writer;
    if (std::string(encoding) == "ascii") writer.writeASCII(path, cloud, 8);
    if (std::string(encoding) == "binary") writer.writeBinary(path, cloud);
    if (std::string(encoding) == "binary_compressed") writer.writeBinaryCompressed(path, cloud);
    const Sequence sequence = Sequence::open(path);
    EXPECT_EQ(sequence.kind(), Sequence::Kind::kPcd);
    ASSERT_EQ(sequence.size(), 1u);
    const Frame frame = sequence.frame(0);
    EXPECT_FALSE(frame.T_world_camera);
    EXPECT_EQ(frame.cloud_camera->width, 64u);
    EXPECT_EQ(frame.cloud_camera->height, 48u);
    EXPECT_TRUE(sameCloud(*frame.cloud_camera, cloud) || std::string(encoding) == "ascii")
        << encoding;
    EXPECT_EQ(sequence.camera().intrinsics_source, "fitted");
    EXPECT_NEAR(sequence.camera().fx, 52.5, 0.01) << encoding;
    EXPECT_NEAR(sequence.camera().cx, 31.5, 0.01) << encoding;
    EXPECT_NEAR(sequence.camera().cy, 23.5, 0.01) << encoding;
  }
}

TEST(Sequence, ReadsUnorganizedPcdAndPlyOfAnyPointType) {
  TempDir tmp;
  pcl::PointCloud<pcl::PointXYZRGBA> cloud;
  for (int i = 0; i < 500; ++i) {
    pcl::PointXYZRGBA p;
    p.x = 0.001f * i;
    p.y = -0.002f * i;
    p.z = 1.0f + 0.003f * i;
    p.r = 200;
    cloud.push_back(p);
  }
  pcl::io::savePCDFileBinary(tmp / "rgba.pcd", cloud);
  pcl::io::savePLYFileBinary(tmp / "rgba.ply", cloud);
  pcl::io::savePLYFileASCII(tmp / "ascii.ply", cloud);
  for (const char* name : {"rgba.pcd", "rgba.ply", "ascii.ply"}) {
    const Sequence sequence = Sequence::open(tmp / name);
    const Frame frame = sequence.frame(0);
    ASSERT_EQ(frame.cloud_camera->size(), 500u) << name;
    EXPECT_EQ(frame.cloud_camera->height, 1u);
    EXPECT_FALSE(sequence.camera().organized());
    EXPECT_FALSE(sequence.camera().hasIntrinsics());
    EXPECT_NEAR((*frame.cloud_camera)[123].z, 1.0f + 0.003f * 123, 1e-5) << name;
    EXPECT_NEAR((*frame.cloud_camera)[123].y, -0.002f * 123, 1e-5) << name;
  }
  EXPECT_EQ(Sequence::open(tmp / "rgba.ply").kind(), Sequence::Kind::kPly);
}

TEST(Sequence, UnorganizedCloudsProjectIntoAPinholeView) {
  Cloud cloud;
  for (int i = -20; i <= 20; ++i) {
    for (int j = -10; j <= 10; ++j) cloud.push_back(pcl::PointXYZ(0.05f * i, 0.05f * j, 2.0f));
  }
  const CameraInfo view = defaultIntrinsicsFor(cloud);
  EXPECT_EQ(view.width, 640);
  const Cloud::Ptr image = projectToImage(cloud, view);
  EXPECT_EQ(image->width, 640u);
  EXPECT_EQ(image->height, 480u);
  size_t valid = 0;
  for (const auto& p : image->points) valid += std::isfinite(p.z) ? 1 : 0;
  EXPECT_EQ(valid, cloud.size());  // every point lands in the view, none on top of another
}

TEST(Sequence, ReadsDepthPngWithIntrinsics) {
  TempDir tmp;
  std::vector<unsigned short> depth(8 * 6);
  for (size_t i = 0; i < depth.size(); ++i)
    depth[i] = i % 5 == 0 ? 0 : static_cast<unsigned short>(1000 + 10 * i);
  pcl::io::saveShortPNGFile(tmp / "depth.png", depth.data(), 8, 6, 1);
  writeText(tmp / "k.yaml", "fx: 10\nfy: 11\ncx: 3.5\ncy: 2.5\ndepth_scale: 0.001\n");
  const Sequence sequence = Sequence::open(tmp / "depth.png", tmp / "k.yaml");
  EXPECT_EQ(sequence.kind(), Sequence::Kind::kPng);
  const Frame frame = sequence.frame(0);
  const Cloud& cloud = *frame.cloud_camera;
  ASSERT_EQ(cloud.width, 8u);
  ASSERT_EQ(cloud.height, 6u);
  for (int v = 0; v < 6; ++v) {
    for (int u = 0; u < 8; ++u) {
      const size_t i = v * 8 + u;
      if (depth[i] == 0) {
        EXPECT_FALSE(std::isfinite(cloud.at(u, v).z));
        continue;
      }
      const double z = depth[i] * 0.001;
      EXPECT_NEAR(cloud.at(u, v).z, z, 1e-6);
      EXPECT_NEAR(cloud.at(u, v).x, (u - 3.5) * z / 10, 1e-6);
      EXPECT_NEAR(cloud.at(u, v).y, (v - 2.5) * z / 11, 1e-6);
    }
  }
  // width/height, when given, are checked against the image.
  writeText(tmp / "k_wrong.yaml",
            "width: 640\nheight: 480\nfx: 10\nfy: 11\ncx: 3.5\ncy: 2.5\ndepth_scale: 0.001\n");
  expectInputError([&] { Sequence::open(tmp / "depth.png", tmp / "k_wrong.yaml"); },
                   {tmp / "depth.png", "640"});
  // No intrinsics: an error that says what is missing.
  expectInputError([&] { Sequence::open(tmp / "depth.png"); }, {tmp / "depth.png", "intrinsics"});
  // An 8-bit PNG is not depth.
  std::vector<unsigned char> grey(8 * 6, 100);
  pcl::io::saveCharPNGFile(tmp / "grey.png", grey.data(), 8, 6, 1);
  expectInputError([&] { Sequence::open(tmp / "grey.png", tmp / "k.yaml"); },
                   {tmp / "grey.png", "16-bit"});
  // Intrinsics files are strict too.
  writeText(tmp / "k_bad.yaml", "fx: 10\nfy: 11\ncx: 3.5\ncy: 2.5\ndepth_scale: 0.001\nfocal: 3\n");
  expectInputError([&] { Sequence::open(tmp / "depth.png", tmp / "k_bad.yaml"); },
                   {tmp / "k_bad.yaml", "focal"});
  writeText(tmp / "k_neg.yaml", "fx: -10\nfy: 11\ncx: 3.5\ncy: 2.5\ndepth_scale: 0.001\n");
  expectInputError([&] { Sequence::open(tmp / "depth.png", tmp / "k_neg.yaml"); },
                   {tmp / "k_neg.yaml", "fx"});
}

TEST(Sequence, BadFilesAreInputErrorsNamingTheFile) {
  TempDir tmp;
  expectInputError([&] { Sequence::open(tmp / "missing.pcd"); }, {tmp / "missing.pcd", "no such"});
  writeText(tmp / "cloud.xyz", "1 2 3\n");
  expectInputError([&] { Sequence::open(tmp / "cloud.xyz"); }, {tmp / "cloud.xyz", "extension"});
  const std::string header =
      "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH %W\nHEIGHT "
      "1\nVIEWPOINT 0 0 0 1 0 0 0\n"
      "POINTS %P\nDATA ascii\n";
  auto pcd = [&](const std::string& w, const std::string& p, const std::string& body) {
    std::string h = header;
    h.replace(h.find("%W"), 2, w);
    h.replace(h.find("%P"), 2, p);
    return h + body;
  };
  writeText(tmp / "empty.pcd", pcd("0", "0", ""));
  expectInputError([&] { Sequence::open(tmp / "empty.pcd"); }, {tmp / "empty.pcd", "no points"});
  writeText(tmp / "mismatch.pcd", pcd("3", "4", "1 2 3\n4 5 6\n7 8 9\n"));
  expectInputError([&] { Sequence::open(tmp / "mismatch.pcd"); }, {tmp / "mismatch.pcd", "POINTS"});
  writeText(tmp / "garbage.pcd", "this is not a point cloud\n");
  expectInputError([&] { Sequence::open(tmp / "garbage.pcd"); }, {tmp / "garbage.pcd"});
  std::string no_x = pcd("1", "1", "1 2 3\n");
  no_x.replace(no_x.find("FIELDS x y z"), 12, "FIELDS a y z");
  writeText(tmp / "no_x.pcd", no_x);
  expectInputError([&] { Sequence::open(tmp / "no_x.pcd"); }, {tmp / "no_x.pcd", "'x'"});
  // A binary PCD cut short.
  pcl::io::savePCDFileBinary(tmp / "full.pcd", organizedCloud(smallCamera()));
  const std::string bytes = readText(tmp / "full.pcd");
  writeText(tmp / "truncated.pcd", bytes.substr(0, bytes.size() - 20));
  expectInputError([&] { Sequence::open(tmp / "truncated.pcd"); },
                   {tmp / "truncated.pcd", "truncated"});
  // A PNG that is not one.
  writeText(tmp / "broken.png", "\x89PNG\r\n\x1a\n not really");
  writeText(tmp / "k.yaml", "fx: 10\nfy: 11\ncx: 3.5\ncy: 2.5\ndepth_scale: 0.001\n");
  expectInputError([&] { Sequence::open(tmp / "broken.png", tmp / "k.yaml"); },
                   {tmp / "broken.png", "PNG"});
  expectInputError([&] { Sequence::open(tmp / "missing.png", tmp / "k.yaml"); },
                   {tmp / "missing.png", "no such"});
  expectInputError([&] { Sequence::open(tmp / "full.pcd", tmp / "missing.yaml"); },
                   {tmp / "missing.yaml"});
  // A folder that is not a sequence.
  fs::create_directories(tmp / "not_a_sequence");
  expectInputError([&] { Sequence::open(tmp / "not_a_sequence"); },
                   {tmp / "not_a_sequence", "meta.yaml"});
}

class BrokenFolder : public testing::Test {
 protected:
  void SetUp() override { dir_ = writeSequence(tmp_); }
  std::string file(const std::string& name) const { return (fs::path(dir_) / name).string(); }
  void replace(const std::string& name, const std::string& from, const std::string& to) {
    std::string text = readText(file(name));
    const auto at = text.find(from);
    ASSERT_NE(at, std::string::npos) << from << " not in " << name;
    text.replace(at, from.size(), to);
    writeText(file(name), text);
  }
  TempDir tmp_;
  std::string dir_;
};

TEST_F(BrokenFolder, CameraYamlMissingKey) {
  replace("camera.yaml", "fx:", "focal:");
  expectInputError([&] { Sequence::open(dir_); }, {file("camera.yaml")});
}

TEST_F(BrokenFolder, CameraYamlNotANumber) {
  replace("camera.yaml", "fy: 11", "fy: eleven");
  expectInputError([&] { Sequence::open(dir_); }, {file("camera.yaml"), "fy"});
}

TEST_F(BrokenFolder, MetaYamlFrameCountMismatch) {
  replace("meta.yaml", "frame_count: 3", "frame_count: 4");
  expectInputError([&] { Sequence::open(dir_); }, {file("meta.yaml"), "frame_count", "3"});
}

TEST_F(BrokenFolder, MetaYamlUnknownKeyAndFormat) {
  replace("meta.yaml", "frame_count: 3", "frame_count: 3\nfps: 30");
  expectInputError([&] { Sequence::open(dir_); }, {file("meta.yaml"), "fps"});
  replace("meta.yaml", "format: 1", "format: 2");
  expectInputError([&] { Sequence::open(dir_); }, {file("meta.yaml"), "format"});
}

TEST_F(BrokenFolder, MissingFrame) {
  fs::remove(file("frames/000001.pcd"));
  expectInputError([&] { Sequence::open(dir_); }, {"000001.pcd", "missing"});
}

TEST_F(BrokenFolder, FrameOfTheWrongSize) {
  CameraInfo other = smallCamera();
  other.width = 5;
  pcl::io::savePCDFileBinary(file("frames/000001.pcd"), organizedCloud(other));
  const Sequence sequence = Sequence::open(dir_);  // frames are read lazily
  expectInputError([&] { sequence.frame(1); }, {file("frames/000001.pcd"), "5×6"});
}

TEST_F(BrokenFolder, PosesWrongColumnCount) {
  replace("poses.csv", "\n0.0333", "\n0.0333,7");
  expectInputError([&] { Sequence::open(dir_); }, {file("poses.csv"), "line 3", "columns"});
}

TEST_F(BrokenFolder, PosesNotANumber) {
  replace("poses.csv", ",-0.2,", ",-0.2x,");
  expectInputError([&] { Sequence::open(dir_); }, {file("poses.csv"), "line 2", "not a number"});
}

TEST_F(BrokenFolder, PosesZeroQuaternion) {
  std::string text = readText(file("poses.csv"));
  const auto end_of_line3 = text.find('\n', text.find('\n', text.find('\n') + 1) + 1);
  text = text.substr(0, end_of_line3 + 1) + "0.0666,0,0,0,0,0,0,0\n";
  writeText(file("poses.csv"), text);
  expectInputError([&] { Sequence::open(dir_); }, {file("poses.csv"), "line 4", "quaternion"});
}

TEST_F(BrokenFolder, PosesNearlyUnitQuaternionIsNormalised) {
  std::string text = readText(file("poses.csv"));
  const auto end_of_line3 = text.find('\n', text.find('\n', text.find('\n') + 1) + 1);
  text = text.substr(0, end_of_line3 + 1) + "0.0666,0,0,0,1.004,0,0,0\n";
  writeText(file("poses.csv"), text);
  const Sequence sequence = Sequence::open(dir_);
  EXPECT_TRUE(
      sequence.frame(2).T_world_camera->linear().isApprox(Eigen::Matrix3d::Identity(), 1e-12));
}

TEST_F(BrokenFolder, PosesCountMismatch) {
  std::string text = readText(file("poses.csv"));
  text = text.substr(0, text.rfind('\n', text.size() - 2) + 1);
  writeText(file("poses.csv"), text);
  expectInputError([&] { Sequence::open(dir_); }, {file("poses.csv"), "2 poses for 3 frames"});
}

TEST_F(BrokenFolder, PosesBadHeader) {
  replace("poses.csv", "t,px,py,pz,qw,qx,qy,qz", "t,x,y,z,qx,qy,qz,qw");
  expectInputError([&] { Sequence::open(dir_); }, {file("poses.csv"), "header"});
}

/// Corrupts `bytes` with a seeded mix of truncations and bit flips.
std::string corrupt(const std::string& bytes, std::mt19937& rng) {
  std::string out = bytes;
  const int mode = std::uniform_int_distribution<int>(0, 2)(rng);
  if (mode == 0 || mode == 2) {
    out.resize(std::uniform_int_distribution<size_t>(0, out.size() - 1)(rng));
  }
  if ((mode == 1 || mode == 2) && !out.empty()) {
    const int flips = std::uniform_int_distribution<int>(1, 16)(rng);
    for (int k = 0; k < flips; ++k) {
      // Half the flips hit the header, where sizes and counts live.
      const size_t limit = k % 2 == 0 ? std::min<size_t>(out.size(), 300) : out.size();
      const size_t at = std::uniform_int_distribution<size_t>(0, limit - 1)(rng);
      out[at] = static_cast<char>(out[at] ^ (1 << std::uniform_int_distribution<int>(0, 7)(rng)));
    }
  }
  return out;
}

TEST(CorruptFiles, PcdAndPngAreReadOrRejectedNeverCrash) {
  TempDir tmp;
  CameraInfo camera = smallCamera();
  camera.width = 40;
  camera.height = 30;
  camera.fx = camera.fy = 30;
  camera.cx = 19.5;
  camera.cy = 14.5;
  const Cloud cloud = organizedCloud(camera);
  pcl::PCDWriter writer;
  writer.writeBinaryCompressed(tmp / "c.pcd", cloud);
  writer.writeBinary(tmp / "b.pcd", cloud);
  writer.writeASCII(tmp / "a.pcd", cloud);
  std::vector<unsigned short> depth(40 * 30);
  for (size_t i = 0; i < depth.size(); ++i) depth[i] = static_cast<unsigned short>(500 + 37 * i);
  pcl::io::saveShortPNGFile(tmp / "d.png", depth.data(), 40, 30, 1);
  writeText(tmp / "k.yaml", "fx: 30\nfy: 30\ncx: 19.5\ncy: 14.5\ndepth_scale: 0.001\n");
  const std::vector<std::string> originals = {readText(tmp / "c.pcd"), readText(tmp / "b.pcd"),
                                              readText(tmp / "a.pcd"), readText(tmp / "d.png")};
  std::mt19937 rng(20240611);
  int read = 0, rejected = 0;
  // FERROCLIMB_CORRUPT_TRIALS=100000 runs a longer search by hand.
  const char* trials_env = std::getenv("FERROCLIMB_CORRUPT_TRIALS");
  const int trials = trials_env ? std::atoi(trials_env) : 1200;
  for (int trial = 0; trial < trials; ++trial) {
    const size_t which = trial % originals.size();
    const std::string path = tmp / (which == 3 ? "x.png" : "x.pcd");
    writeText(path, corrupt(originals[which], rng));
    try {
      const Sequence sequence =
          which == 3 ? Sequence::open(path, tmp / "k.yaml") : Sequence::open(path);
      const Frame frame = sequence.frame(0);
      // What is read is a sane cloud: the size it says, every point finite or all-NaN.
      ASSERT_GT(frame.cloud_camera->size(), 0u);
      ASSERT_EQ(frame.cloud_camera->size(),
                size_t{frame.cloud_camera->width} * frame.cloud_camera->height);
      for (const auto& p : frame.cloud_camera->points) {
        ASSERT_EQ(std::isfinite(p.x), std::isfinite(p.z));
        ASSERT_EQ(std::isfinite(p.y), std::isfinite(p.z));
      }
      ++read;
    } catch (const InputError& e) {
      ASSERT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
      ++rejected;
    }
  }
  // Both outcomes occur: flips inside the point data leave a readable (wrong) file, the rest is
  // rejected.
  EXPECT_GT(rejected, 600);
  EXPECT_GT(read, 20);
  std::cout << "corrupted files: " << read << " read, " << rejected << " rejected\n";
}

TEST(RealCaptures, EachIsAnOrganized640x480CloudWithMostPixelsValid) {
  const fs::path dir = fs::path(FERROCLIMB_SOURCE_DIR) / "datasets" / "real";
  int files = 0;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.path().extension() != ".pcd") continue;
    ++files;
    const Sequence sequence = Sequence::open(entry.path().string());
    const Frame frame = sequence.frame(0);
    const Cloud& cloud = *frame.cloud_camera;
    EXPECT_EQ(cloud.width, 640u) << entry.path();
    EXPECT_EQ(cloud.height, 480u) << entry.path();
    size_t valid = 0;
    for (const auto& p : cloud.points) {
      if (!std::isfinite(p.z)) continue;
      ++valid;
      EXPECT_GT(p.z, 0.2f);
      EXPECT_LT(p.z, 12.0f);
    }
    const double fraction = static_cast<double>(valid) / cloud.size();
    EXPECT_GT(fraction, 0.4) << entry.path();
    EXPECT_LT(fraction, 1.0) << entry.path();  // real sensors always lose some pixels
    // Each is an exact pinhole image, so intrinsics fit its pixel grid: Kinect-class optics (about
    // 525 px) for most, a longer lens for the stereo capture.
    ASSERT_TRUE(sequence.camera().hasIntrinsics()) << entry.path();
    EXPECT_GT(sequence.camera().fx, 400) << entry.path();
    EXPECT_LT(sequence.camera().fx, 1100) << entry.path();
    EXPECT_NEAR(sequence.camera().cx, 319.5, 20) << entry.path();
  }
  EXPECT_EQ(files, 9);
}

}  // namespace
}  // namespace ferroclimb

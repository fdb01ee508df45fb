#include "ferroclimb/sim/dataset_generator.h"

#include <gtest/gtest.h>

#include "common/temp_dir.h"

#include <cmath>
#include <filesystem>
#include <fstream>

#include "ferroclimb/core/errors.h"
#include "ferroclimb/core/robot_model.h"

namespace ferroclimb {
namespace {

namespace fs = std::filesystem;

const std::string kSource = FERROCLIMB_SOURCE_DIR;

using ferroclimb::test::TempDir;

DepthCamera d435() { return DepthCamera::load(kSource + "/config/d435.yaml"); }

TEST(StraightCameraPath, WalksFromTheFirstStanceToTheFirstGoal) {
  const Scene scene = loadScene(kSource + "/datasets/scenes/wall_to_ceiling.yaml");
  const RobotModel robot = RobotModel::load(kSource + "/config/magnecko.yaml");
  const Eigen::Isometry3d& T_base_camera = robot.T_base_camera();
  const std::vector<StampedPose> poses = straightCameraPath(scene, T_base_camera, 7, 30.0);
  ASSERT_EQ(poses.size(), 7u);
  const SceneStance& start = scene.stances.front();
  const SceneGoal& goal = scene.goals.front();
  const Eigen::Isometry3d T_world_base_0 = poses.front().T_world_camera * T_base_camera.inverse();
  EXPECT_TRUE(T_world_base_0.translation().isApprox(start.base_position_world, 1e-9));
  EXPECT_TRUE(T_world_base_0.rotation().isApprox(start.R_world_base.toRotationMatrix(), 1e-9));
  const Eigen::Isometry3d T_world_base_end = poses.back().T_world_camera * T_base_camera.inverse();
  EXPECT_TRUE(T_world_base_end.translation().isApprox(goal.base_position_world, 1e-9));
  EXPECT_TRUE((T_world_base_end.rotation() * Eigen::Vector3d::UnitZ())
                  .isApprox(goal.base_normal_world, 1e-9));
  for (size_t i = 0; i < poses.size(); ++i) {
    EXPECT_NEAR(poses[i].t_s, i / 30.0, 1e-12);
    const Eigen::Vector3d p_base =
        (poses[i].T_world_camera * T_base_camera.inverse()).translation();
    const Eigen::Vector3d expected =
        start.base_position_world +
        (goal.base_position_world - start.base_position_world) * (i / 6.0);
    EXPECT_TRUE(p_base.isApprox(expected, 1e-9)) << i;
  }
}

TEST(StraightCameraPath, NeedsAGoal) {
  Scene scene = loadScene(kSource + "/datasets/scenes/wall_to_ceiling.yaml");
  scene.goals.clear();
  try {
    straightCameraPath(scene, Eigen::Isometry3d::Identity(), 5, 30);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("wall_to_ceiling.yaml"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("goal"), std::string::npos) << e.what();
  }
}

TEST(OrbitCameraPath, CirclesTheSceneLookingAtItsCentre) {
  const SceneMesh mesh(loadScene(kSource + "/datasets/scenes/wall_to_ceiling.yaml"));
  const DepthCamera camera = d435();
  const std::vector<StampedPose> poses = orbitCameraPath(mesh, camera.config(), 12, 30.0);
  ASSERT_EQ(poses.size(), 12u);
  Eigen::Vector3d lo = mesh.vertices().front(), hi = lo;
  for (const auto& p : mesh.vertices()) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  const Eigen::Vector3d centre = 0.5 * (lo + hi);
  const double distance = (poses[0].T_world_camera.translation() - centre).norm();
  EXPECT_GT(distance, 0.5 * (hi - lo).norm());  // outside the bounding sphere: never inside a solid
  EXPECT_LE(distance, 0.9 * camera.config().max_range_m + 1e-9);
  for (const auto& pose : poses) {
    const Eigen::Vector3d eye = pose.T_world_camera.translation();
    EXPECT_NEAR((eye - centre).norm(), distance, 1e-9);
    EXPECT_GT(eye.z(), centre.z());  // above the centre
    const Eigen::Vector3d z_camera = pose.T_world_camera.rotation().col(2);
    EXPECT_TRUE(z_camera.isApprox((centre - eye).normalized(), 1e-9));
    // Upright: the image's x axis is horizontal, its y axis points down.
    EXPECT_NEAR(pose.T_world_camera.rotation().col(0).z(), 0.0, 1e-9);
    EXPECT_LT(pose.T_world_camera.rotation().col(1).z(), 0.0);
    EXPECT_FALSE(mesh.inside(eye));
  }
  // It starts on the side the first stance faces (the wall's -x side).
  EXPECT_LT(poses[0].T_world_camera.translation().x(), centre.x());
}

TEST(CameraPath, ReadsAPosesFileAndTakesTheFirstFrames) {
  TempDir tmp;
  std::vector<StampedPose> written(5);
  for (int i = 0; i < 5; ++i) {
    written[i].t_s = 0.5 * i;
    written[i].T_world_camera.translation() = Eigen::Vector3d(i, 0, 1);
  }
  writePosesCsv(tmp / "poses.csv", written);
  const SceneMesh mesh(loadScene(kSource + "/datasets/scenes/wall.yaml"));
  const DepthCamera camera = d435();
  EXPECT_EQ(cameraPath(tmp / "poses.csv", mesh, camera, Eigen::Isometry3d::Identity(), 0).size(),
            5u);
  const auto three = cameraPath(tmp / "poses.csv", mesh, camera, Eigen::Isometry3d::Identity(), 3);
  ASSERT_EQ(three.size(), 3u);
  EXPECT_DOUBLE_EQ(three[2].t_s, 1.0);
  EXPECT_THROW(cameraPath(tmp / "poses.csv", mesh, camera, Eigen::Isometry3d::Identity(), 9),
               InputError);
  EXPECT_THROW(cameraPath(tmp / "missing.csv", mesh, camera, Eigen::Isometry3d::Identity(), 0),
               InputError);
}

TEST(GenerateSequence, WritesAFolderWhoseLabelsNameThePlanesThePointsLieOn) {
  TempDir tmp;
  const SceneMesh mesh(loadScene(kSource + "/datasets/scenes/wall_to_ceiling.yaml"));
  const RobotModel robot = RobotModel::load(kSource + "/config/magnecko.yaml");
  const DepthCamera camera = d435();
  const auto poses = straightCameraPath(mesh.scene(), robot.T_base_camera(), 3, 30.0);
  GenerateOptions options;
  options.seed = 5;
  options.scene_file = "wall_to_ceiling.yaml";
  options.settings["path"] = "straight";
  std::ostringstream progress;
  const GenerateReport report =
      generateSequence(mesh, camera, poses, tmp / "seq", options, &progress);
  EXPECT_EQ(report.frames, 3);
  EXPECT_GT(report.mean_valid_fraction, 0.5);
  EXPECT_NE(progress.str().find("\r frame 3/3"), std::string::npos);
  EXPECT_EQ(progress.str().back(), '\n');

  const Sequence sequence = Sequence::open(tmp / "seq");
  ASSERT_EQ(sequence.size(), 3u);
  EXPECT_EQ(sequence.camera().width, 848);
  EXPECT_DOUBLE_EQ(sequence.camera().fx, camera.info().fx);
  EXPECT_EQ(sequence.meta().source_type, "generator");
  EXPECT_EQ(sequence.meta().settings.at("seed"), "5");
  ASSERT_EQ(sequence.truthFaces().size(), mesh.faces().size());
  std::set<int> seen;
  for (size_t i = 0; i < sequence.size(); ++i) {
    const Frame frame = sequence.frame(i);
    ASSERT_TRUE(frame.T_world_camera);
    EXPECT_TRUE(frame.T_world_camera->isApprox(poses[i].T_world_camera, 1e-8));
    const auto labels = sequence.truthLabels(i);
    ASSERT_TRUE(labels);
    int checked = 0;
    for (size_t k = 0; k < labels->size(); ++k) {
      const pcl::PointXYZ& p = (*frame.cloud_camera)[k];
      ASSERT_EQ(std::isfinite(p.z), (*labels)[k] >= 0) << k;
      if ((*labels)[k] < 0) continue;
      const TruthFace& face = sequence.truthFaces().at((*labels)[k]);
      ASSERT_TRUE(face.face.planar);
      const Eigen::Vector3d p_world = *frame.T_world_camera * Eigen::Vector3d(p.x, p.y, p.z);
      // Within 6 σ of the depth noise at that depth (the offset along the ray bounds the offset
      // from the plane).
      const double tolerance =
          6 * camera.depthSigma_m(p.z) * std::sqrt(1 + (p.x * p.x + p.y * p.y) / (p.z * p.z)) +
          0.002;
      ASSERT_LT(std::abs(face.face.normal_world.dot(p_world) + face.face.d), tolerance)
          << "frame " << i << " pixel " << k;
      seen.insert((*labels)[k]);
      ++checked;
    }
    EXPECT_GT(checked, 100000);
  }
  // The walk sees the wall's face and the ceiling's underside.
  EXPECT_TRUE(seen.count(mesh.faceId(0, 1))) << "wall -x face";
  EXPECT_TRUE(seen.count(mesh.faceId(1, 5))) << "ceiling -z face";
}

TEST(GenerateSequence, IsReproducibleAndLeavesNothingOnFailure) {
  TempDir tmp;
  const SceneMesh mesh(loadScene(kSource + "/datasets/scenes/wall.yaml"));
  const DepthCamera camera = d435();
  const auto poses = orbitCameraPath(mesh, camera.config(), 2, 30.0);
  GenerateOptions options;
  options.seed = 9;
  generateSequence(mesh, camera, poses, tmp / "a", options);
  generateSequence(mesh, camera, poses, tmp / "b", options);
  for (const char* file :
       {"frames/000000.pcd", "frames/000001.pcd", "truth/labels/000001.png", "poses.csv"}) {
    std::ifstream a(tmp / "a/" + file, std::ios::binary), b(tmp / "b/" + file, std::ios::binary);
    const std::string bytes_a((std::istreambuf_iterator<char>(a)), {}),
        bytes_b((std::istreambuf_iterator<char>(b)), {});
    EXPECT_FALSE(bytes_a.empty()) << file;
    EXPECT_EQ(bytes_a, bytes_b) << file;
  }
  // The target is a plain file: refused before anything is rendered, and nothing appears beside it.
  std::ofstream(tmp / "plain") << "not a folder";
  EXPECT_THROW(generateSequence(mesh, camera, poses, tmp / "plain", options), InputError);
  size_t entries = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(tmp.path())) ++entries;
  EXPECT_EQ(entries, 3u);  // a, b, plain
}

}  // namespace
}  // namespace ferroclimb

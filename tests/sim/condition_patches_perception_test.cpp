// End to end from a scene to perception: the simulated camera sees a rusty wall, and the perceived
// surface quality is lower on the scene's rust patches than on the clean steel around them.

#include <gtest/gtest.h>

#include "ferroclimb/core/robot_model.h"
#include "ferroclimb/datasets/scene.h"
#include "ferroclimb/datasets/scene_mesh.h"
#include "ferroclimb/perception/frame_perceiver.h"
#include "ferroclimb/sim/depth_camera.h"

namespace ferroclimb {
namespace {

TEST(ConditionPatches, RustSeenByTheCameraLowersPerceivedAdhesion) {
  const RobotModel robot = RobotModel::load(FERROCLIMB_SOURCE_DIR "/config/magnecko.yaml");
  const Scene scene = loadScene(FERROCLIMB_SOURCE_DIR "/datasets/scenes/rusty_patches.yaml");
  const SceneMesh mesh(scene);
  const DepthCamera camera = DepthCamera::load(robot.cameraConfigPath());
  // Camera 0.5 m in front of the wall (face x = 0, normal -x), looking straight at the rust patch
  // at z = 2.6 m.
  Eigen::Isometry3d T_world_camera = Eigen::Isometry3d::Identity();
  Eigen::Matrix3d R;
  R.col(2) = Eigen::Vector3d::UnitX();  // optical z toward the wall
  R.col(0) = Eigen::Vector3d::UnitY();  // image x along world +y
  R.col(1) = R.col(2).cross(R.col(0));  // image y down (world -z)
  T_world_camera.linear() = R;
  T_world_camera.translation() = Eigen::Vector3d(-0.5, 0.05, 2.6);
  const DepthImage image = camera.render(mesh, T_world_camera, 7);

  FramePerceiverConfig config;
  // The sensor's own noise, for the roughness estimate: σ_d / (fx · B).
  config.quality.noise_b_per_m =
      camera.config().disparity_sigma_px / (camera.info().fx * camera.config().baseline_m);
  FramePerceiver perceiver(config, robot.adhesion());
  const FramePerception p = perceiver.perceive(image.cloud_camera);
  ASSERT_FALSE(p.segmentation.planes.empty());
  const auto wall =
      std::max_element(p.segmentation.planes.begin(), p.segmentation.planes.end(),
                       [](const auto& a, const auto& b) { return a.inliers < b.inliers; });
  const SegmentQuality& q = p.quality[wall->id];
  const Eigen::Vector3d rust_camera = T_world_camera.inverse() * Eigen::Vector3d(0.0, 0.05, 2.6);
  double on_rust = 0, clean = 0;
  int n_rust = 0, n_clean = 0;
  for (const auto& patch : q.patches) {
    if (patch.at_edge) continue;
    const double r = (patch.center - rust_camera).norm();
    const Eigen::Vector3d world = T_world_camera * patch.center;
    const auto surface = mesh.closestPoint(world);
    if (r < 0.12) {
      on_rust += patch.adhesion;
      ++n_rust;
    } else if (!surface.condition) {
      clean += patch.adhesion;
      ++n_clean;
    }
  }
  ASSERT_GE(n_rust, 3);
  ASSERT_GE(n_clean, 20);
  on_rust /= n_rust;
  clean /= n_clean;
  EXPECT_GT(clean, 0.85) << "clean steel seen through sensor noise still holds";
  EXPECT_LT(on_rust, clean - 0.2) << "rust: mean predicted adhesion " << on_rust << " vs clean "
                                  << clean;
}

}  // namespace
}  // namespace ferroclimb

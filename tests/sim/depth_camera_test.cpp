#include "ferroclimb/sim/depth_camera.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "ferroclimb/core/errors.h"

namespace ferroclimb {
namespace {

constexpr double kPi = 3.14159265358979323846;

Solid box(const std::string& name, const Eigen::Vector3d& center, const Eigen::Vector3d& size,
          double yaw_deg = 0) {
  Solid solid;
  solid.name = name;
  solid.shape = SolidShape::kBox;
  solid.T_world_solid = Eigen::Isometry3d::Identity();
  solid.T_world_solid.linear() =
      Eigen::AngleAxisd(yaw_deg * kPi / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  solid.T_world_solid.translation() = center;
  solid.size_m = size;
  return solid;
}

Scene sceneOf(std::vector<Solid> solids) {
  Scene scene;
  scene.name = "test";
  scene.description = "built in code";
  scene.source_file = "test scene";
  scene.solids = std::move(solids);
  SceneStance stance;
  stance.name = "start";
  scene.stances.push_back(stance);
  return scene;
}

/// A wide steel wall whose -x face is at x = distance (the face a camera at the origin looks at).
Scene wallAt(double distance_m, double yaw_deg = 0) {
  const Eigen::Vector3d normal(std::cos(yaw_deg * kPi / 180), std::sin(yaw_deg * kPi / 180), 0);
  return sceneOf({box("wall", distance_m * Eigen::Vector3d::UnitX() + 0.01 * normal,
                      {0.02, 40.0, 40.0}, yaw_deg)});
}

/// Camera at `eye` looking along world +x, upright (optical y = world -z).
Eigen::Isometry3d lookingAlongX(const Eigen::Vector3d& eye = Eigen::Vector3d::Zero()) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() << 0, 0, 1,  //
      -1, 0, 0,           //
      0, -1, 0;
  T.translation() = eye;
  return T;
}

DepthCameraConfig d435() {
  return DepthCameraConfig::load(std::string(FERROCLIMB_SOURCE_DIR) + "/config/d435.yaml");
}

/// Depth RMS of the returned pixels against the noise-free depth, over the central half of the
/// image.
double depthRms(const DepthImage& image, int* count = nullptr) {
  double sum = 0;
  int n = 0;
  for (int v = image.height / 4; v < 3 * image.height / 4; ++v) {
    for (int u = image.width / 4; u < 3 * image.width / 4; ++u) {
      const float z = image.cloud_camera.at(u, v).z;
      if (!std::isfinite(z)) continue;
      const double e = z - image.trueDepth(u, v);
      sum += e * e;
      ++n;
    }
  }
  if (count) *count = n;
  return std::sqrt(sum / std::max(n, 1));
}

double validFraction(const DepthImage& image) {
  int valid = 0;
  for (const auto& p : image.cloud_camera.points) valid += std::isfinite(p.z) ? 1 : 0;
  return static_cast<double>(valid) / image.cloud_camera.size();
}

TEST(DepthCameraConfig, LoadsTheShippedD435Model) {
  const DepthCameraConfig config = d435();
  EXPECT_EQ(config.width, 848);
  EXPECT_EQ(config.height, 480);
  EXPECT_DOUBLE_EQ(config.min_range_m, 0.17);
  EXPECT_DOUBLE_EQ(config.baseline_m, 0.05);
  EXPECT_DOUBLE_EQ(config.disparity_sigma_px, 0.08);
  EXPECT_GT(config.roughness_m.at(Condition::kRust), 0.0);
  // docs/ROBOT.md: about 4 mm at 1 m and 15 mm at 2 m.
  const DepthCamera camera(config);
  EXPECT_NEAR(camera.depthSigma_m(1.0), 0.0036, 0.0002);
  EXPECT_NEAR(camera.depthSigma_m(2.0), 0.0143, 0.0005);
}

TEST(DepthCameraConfig, RejectsUnknownKeysAndBadValuesNamingTheFile) {
  const std::string dir = testing::TempDir();
  std::ifstream in(std::string(FERROCLIMB_SOURCE_DIR) + "/config/d435.yaml");
  const std::string good((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto expectError = [&](const std::string& text, const std::string& key) {
    const std::string path = dir + "/camera_bad.yaml";
    std::ofstream(path) << text;
    try {
      DepthCameraConfig::load(path);
      ADD_FAILURE() << "no error for " << key;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  };
  expectError(good + "shutter_s: 0.01\n", "shutter_s");
  std::string bad = good;
  bad.replace(bad.find("baseline_m: 0.05"), 16, "baseline_m: -0.05");
  expectError(bad, "stereo.baseline_m");
  bad = good;
  bad.replace(bad.find("rust: 0.002"), 11, "rusty: 0.002");
  expectError(bad, "roughness_m.rusty");
}

TEST(DepthCamera, IntrinsicsFollowTheFieldOfView) {
  const DepthCamera camera(d435());
  const CameraInfo& info = camera.info();
  EXPECT_NEAR(info.fx, 424.0 / std::tan(43.5 * kPi / 180), 1e-9);
  EXPECT_NEAR(info.fy, 240.0 / std::tan(29.0 * kPi / 180), 1e-9);
  EXPECT_NEAR(info.fx, 446.8, 0.1);
  EXPECT_DOUBLE_EQ(info.cx, 423.5);
  EXPECT_DOUBLE_EQ(info.cy, 239.5);
  // The outer edge of the first pixel (u = -0.5) lies at half the field of view.
  EXPECT_NEAR(std::atan((info.cx + 0.5) / info.fx) * 180 / kPi, 43.5, 1e-9);
  EXPECT_NEAR(std::atan((info.cy + 0.5) / info.fy) * 180 / kPi, 29.0, 1e-9);
}

class DepthNoise : public testing::TestWithParam<double> {};

TEST_P(DepthNoise, RmsMatchesTheStereoModelOnAFlatWall) {
  const double z = GetParam();
  const DepthCamera camera(d435());
  const SceneMesh mesh(wallAt(z));
  const DepthImage image = camera.render(mesh, lookingAlongX(), 11);
  int n = 0;
  const double rms = depthRms(image, &n);
  ASSERT_GT(n, 90000);
  const double model = camera.depthSigma_m(z);  // Z²·σ/(f·B)
  EXPECT_NEAR(rms, model, 0.2 * model)
      << "at " << z << " m: measured " << rms << ", model " << model;
  // A head-on wall is one depth everywhere; noise is the only error, so the mean stays on the
  // truth.
  double mean = 0;
  int count = 0;
  for (int v = 0; v < image.height; ++v) {
    for (int u = 0; u < image.width; ++u) {
      if (!std::isfinite(image.cloud_camera.at(u, v).z)) continue;
      EXPECT_NEAR(image.trueDepth(u, v), z, 1e-6);
      mean += image.cloud_camera.at(u, v).z;
      ++count;
    }
  }
  EXPECT_NEAR(mean / count, z, 0.1 * model);
}

INSTANTIATE_TEST_SUITE_P(AtOneAndTwoMetres, DepthNoise, testing::Values(1.0, 2.0));

TEST(DepthCamera, QuantisesDepthToTheDepthScale) {
  const DepthCamera camera(d435());
  const DepthImage image = camera.render(SceneMesh(wallAt(1.3)), lookingAlongX(), 3);
  int checked = 0;
  for (const auto& p : image.cloud_camera.points) {
    if (!std::isfinite(p.z)) continue;
    EXPECT_NEAR(p.z * 1000.0, std::round(p.z * 1000.0), 1e-3);
    ++checked;
  }
  EXPECT_GT(checked, 1000);
}

TEST(DepthCamera, RespectsMinimumAndMaximumRange) {
  const DepthCamera camera(d435());
  // Closer than 0.17 m or beyond 6 m: nothing. Inside: returns, each within the limits.
  EXPECT_EQ(validFraction(camera.render(SceneMesh(wallAt(0.15)), lookingAlongX(), 1)), 0.0);
  EXPECT_EQ(validFraction(camera.render(SceneMesh(wallAt(6.5)), lookingAlongX(), 1)), 0.0);
  for (double z : {0.2, 5.0}) {
    const DepthImage image = camera.render(SceneMesh(wallAt(z)), lookingAlongX(), 1);
    EXPECT_GT(validFraction(image), 0.9) << z;
    for (const auto& p : image.cloud_camera.points) {
      if (!std::isfinite(p.z)) continue;
      EXPECT_GE(p.z, 0.17);
      EXPECT_LE(p.z, 6.0);
    }
  }
  // A wall at 6 m head-on is at 6 m only on the optical axis; the noise-free image keeps exactly
  // the pixels in range.
  const DepthCamera exact(d435().noiseFree());
  const DepthImage far = exact.render(SceneMesh(wallAt(5.99)), lookingAlongX(), 1);
  EXPECT_GT(validFraction(far), 0.99);
}

TEST(DepthCamera, DropsPixelsAtGrazingIncidenceButNotHeadOn) {
  // A narrow view, so that every pixel sees the wall at nearly the same incidence angle as the
  // wall's yaw.
  DepthCameraConfig config = d435();
  config.width = 64;
  config.height = 48;
  config.hfov_deg = 1.0;
  config.vfov_deg = 0.75;
  config.disparity_sigma_px = 0.0;
  const DepthCamera camera(config);
  auto fraction = [&](double yaw_deg) {
    return validFraction(camera.render(SceneMesh(wallAt(1.0, yaw_deg)), lookingAlongX(), 5));
  };
  EXPECT_EQ(fraction(0), 1.0);
  EXPECT_EQ(fraction(45), 1.0);
  EXPECT_EQ(fraction(68), 1.0);      // below grazing_start_deg = 70
  const double at75 = fraction(75);  // half way from 70° to 80°: half the pixels
  EXPECT_GT(at75, 0.40);
  EXPECT_LT(at75, 0.60);
  EXPECT_LT(fraction(78), at75);
  EXPECT_EQ(fraction(82), 0.0);  // beyond grazing_full_deg = 80
}

TEST(DepthCamera, DropsPixelsAtDepthDiscontinuities) {
  // A box 1 m away in front of a wall 3 m away: the silhouette pixels drop with edge_probability,
  // the rest never (no disparity noise and no grazing in this view, so edges are the only cause).
  DepthCameraConfig config = d435();
  config.disparity_sigma_px = 0.0;
  config.edge_probability = 0.6;
  const DepthCamera camera(config);
  const SceneMesh mesh(sceneOf(
      {box("wall", {3.01, 0, 0}, {0.02, 20, 20}), box("block", {1.1, 0, 0}, {0.2, 0.6, 0.4})}));
  const DepthImage image = camera.render(mesh, lookingAlongX(), 9);
  int edge = 0, edge_dropped = 0, interior = 0, interior_dropped = 0;
  for (int v = 1; v + 1 < image.height; ++v) {
    for (int u = 1; u + 1 < image.width; ++u) {
      const float z = image.trueDepth(u, v);
      ASSERT_TRUE(std::isfinite(z));
      bool at_edge = false;
      for (auto [du, dv] : {std::pair{1, 0}, {-1, 0}, {0, 1}, {0, -1}}) {
        at_edge |= std::abs(image.trueDepth(u + du, v + dv) - z) > 0.05 * z;
      }
      const bool dropped = !std::isfinite(image.cloud_camera.at(u, v).z);
      (at_edge ? edge : interior) += 1;
      (at_edge ? edge_dropped : interior_dropped) += dropped ? 1 : 0;
    }
  }
  ASSERT_GT(edge, 1000);
  EXPECT_NEAR(static_cast<double>(edge_dropped) / edge, 0.6, 0.06);
  EXPECT_EQ(interior_dropped, 0);
}

TEST(DepthCamera, LabelsAndDepthsMatchTheSurfaceHit) {
  // Floor (top face z = 0) and a wall (face x = 2) seen from 0.5 m above the floor, looking along
  // +x: the face each pixel sees and its depth follow from the ray alone.
  const Scene scene = sceneOf(
      {box("floor", {0, 0, -0.01}, {10, 10, 0.02}), box("wall", {2.01, 0, 1}, {0.02, 10, 4})});
  const SceneMesh mesh(scene);
  const DepthCamera camera(d435().noiseFree());
  const Eigen::Isometry3d T_world_camera = lookingAlongX({0, 0, 0.5});
  const DepthImage image = camera.render(mesh, T_world_camera, 1);
  const CameraInfo& k = camera.info();
  const int floor_top = mesh.faceId(0, 4), wall_front = mesh.faceId(1, 1);
  int floor_pixels = 0, wall_pixels = 0, checked = 0;
  for (int v = 0; v < image.height; ++v) {
    for (int u = 0; u < image.width; ++u) {
      const Eigen::Vector3d d_world =
          T_world_camera.rotation() * Eigen::Vector3d((u - k.cx) / k.fx, (v - k.cy) / k.fy, 1);
      const double t_wall = 2.0 / d_world.x();  // d_camera has z = 1, so t is the depth
      const double t_floor = d_world.z() < 0 ? 0.5 / -d_world.z() : 1e9;
      const bool floor = t_floor < t_wall;
      if (std::abs(t_floor - t_wall) < 0.02) continue;  // the corner line itself
      ASSERT_TRUE(std::isfinite(image.cloud_camera.at(u, v).z)) << u << "," << v;
      EXPECT_EQ(image.faceId(u, v), floor ? floor_top : wall_front) << u << "," << v;
      EXPECT_NEAR(image.cloud_camera.at(u, v).z, std::min(t_floor, t_wall), 1e-5);
      (floor ? floor_pixels : wall_pixels) += 1;
      ++checked;
    }
  }
  EXPECT_GT(floor_pixels, 10000);
  EXPECT_GT(wall_pixels, 10000);
  // And the cloud is the organized, non-dense, camera-frame cloud the readers produce.
  EXPECT_EQ(image.cloud_camera.width, 848u);
  EXPECT_EQ(image.cloud_camera.height, 480u);
  EXPECT_FALSE(image.cloud_camera.is_dense);
}

TEST(DepthCamera, NoReturnMeansNaNAndNoLabel) {
  const DepthCamera camera(d435());
  // A small plate: most rays miss it.
  const DepthImage image = camera.render(
      SceneMesh(sceneOf({box("plate", {1.01, 0, 0}, {0.02, 0.3, 0.3})})), lookingAlongX(), 2);
  int missing = 0;
  for (int v = 0; v < image.height; ++v) {
    for (int u = 0; u < image.width; ++u) {
      const pcl::PointXYZ& p = image.cloud_camera.at(u, v);
      const bool valid = std::isfinite(p.z);
      EXPECT_EQ(valid, image.faceId(u, v) >= 0);
      EXPECT_EQ(std::isfinite(p.x), valid);
      if (!valid) ++missing;
    }
  }
  EXPECT_GT(missing, 300000);
}

TEST(DepthCamera, ConditionPatchesLookRougher) {
  Scene scene = wallAt(1.0);
  ConditionPatch rust;
  rust.center_world = {1.0, 0.0, 0.0};
  rust.radius_m = 0.15;
  rust.condition = Condition::kRust;
  scene.solids[0].patches.push_back(rust);
  const DepthCamera camera(d435());
  const DepthImage image = camera.render(SceneMesh(scene), lookingAlongX(), 4);
  const CameraInfo& k = camera.info();
  double in_sum = 0, out_sum = 0;
  int in_n = 0, out_n = 0;
  for (int v = 0; v < image.height; ++v) {
    for (int u = 0; u < image.width; ++u) {
      const pcl::PointXYZ& p = image.cloud_camera.at(u, v);
      if (!std::isfinite(p.z)) continue;
      // Where on the wall (world y, z) this pixel looks, from the ray.
      const double wy = -(u - k.cx) / k.fx, wz = -(v - k.cy) / k.fy;
      const double r = std::hypot(wy, wz);
      const double e2 = std::pow(p.z - image.trueDepth(u, v), 2);
      if (r < 0.12) in_sum += e2, ++in_n;
      if (r > 0.2 && r < 0.5) out_sum += e2, ++out_n;
    }
  }
  ASSERT_GT(in_n, 1000);
  const double in_rms = std::sqrt(in_sum / in_n), out_rms = std::sqrt(out_sum / out_n);
  const double expected_in =
      std::hypot(camera.depthSigma_m(1.0), 0.002);  // disparity noise ⊕ rust roughness
  EXPECT_NEAR(in_rms, expected_in, 0.2 * expected_in);
  EXPECT_NEAR(out_rms, camera.depthSigma_m(1.0), 0.2 * camera.depthSigma_m(1.0));
}

bool sameBits(const DepthImage& a, const DepthImage& b) {
  return a.face_ids == b.face_ids &&
         std::memcmp(a.cloud_camera.points.data(), b.cloud_camera.points.data(),
                     a.cloud_camera.size() * sizeof(pcl::PointXYZ)) == 0;
}

TEST(DepthCamera, SameSeedGivesTheSameImageWithAnyThreadCount) {
  const DepthCamera camera(d435());
  const SceneMesh mesh(sceneOf({box("wall", {2.01, 0, 0}, {0.02, 20, 20}),
                                box("block", {1.1, 0.2, 0}, {0.2, 0.6, 0.4}, 30)}));
  const Eigen::Isometry3d T = lookingAlongX();
  const DepthImage a = camera.render(mesh, T, 42, 2);
  const DepthImage b = camera.render(mesh, T, 42, 2);
  const DepthImage c = camera.render(mesh, T, 42, 1);
  const DepthImage d = camera.render(mesh, T, 42, 3);
  const DepthImage other = camera.render(mesh, T, 43, 2);
  EXPECT_TRUE(sameBits(a, b));
  EXPECT_TRUE(sameBits(a, c));
  EXPECT_TRUE(sameBits(a, d));
  EXPECT_FALSE(sameBits(a, other));
}

}  // namespace
}  // namespace ferroclimb

#pragma once
// Posed depth frames of stored scenes for the mapping tests: one ray per pixel into a SceneMesh
// (exact surfaces, optional Z² depth noise), and a ground-truth segmentation of each frame built
// from the faces the rays hit, so that the map can be tested apart from perception.

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "ferroclimb/core/robot_model.h"
#include "ferroclimb/datasets/scene.h"
#include "ferroclimb/datasets/scene_mesh.h"
#include "ferroclimb/datasets/sequence.h"
#include "ferroclimb/perception/planes.h"

namespace ferroclimb::test {

inline std::string sceneFile(const std::string& name) {
  return std::string(FERROCLIMB_SOURCE_DIR) + "/datasets/scenes/" + name + ".yaml";
}

inline const RobotModel& robot() {
  static const RobotModel model =
      RobotModel::load(std::string(FERROCLIMB_SOURCE_DIR) + "/config/magnecko.yaml");
  return model;
}

/// A pinhole camera like a D435 at a quarter of its pixels.
inline CameraInfo testCamera(int width = 424, int height = 240) {
  CameraInfo c;
  c.width = width;
  c.height = height;
  c.fx = c.fy = 0.5 * width / std::tan(0.5 * 87.0 * M_PI / 180.0);
  c.cx = 0.5 * (width - 1);
  c.cy = 0.5 * (height - 1);
  c.min_range_m = 0.1;
  c.max_range_m = 6.0;
  c.intrinsics_source = "file";
  return c;
}

/// Camera pose at `eye` looking at `target`, optical frame (z forward, x right, y down), with the
/// image's up as close to `up` as possible.
inline Eigen::Isometry3d lookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
                                const Eigen::Vector3d& up = Eigen::Vector3d::UnitZ()) {
  const Eigen::Vector3d z = (target - eye).normalized();
  Eigen::Vector3d x = z.cross(up);
  if (x.norm() < 1e-9) x = z.unitOrthogonal();
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear().col(0) = x;
  T.linear().col(1) = y;
  T.linear().col(2) = z;
  T.translation() = eye;
  return T;
}

struct RenderedFrame {
  Cloud cloud;
  std::vector<int> face_ids;  ///< per pixel, -1 no return
  Eigen::Isometry3d T_world_camera = Eigen::Isometry3d::Identity();
  CameraInfo camera;
};

/// Noise σ = noise_per_m2 · z² along the ray (0: exact).
inline RenderedFrame renderFrame(const SceneMesh& mesh, const Eigen::Isometry3d& T_world_camera,
                                 const CameraInfo& cam, double noise_per_m2 = 0.0,
                                 unsigned seed = 1) {
  RenderedFrame f;
  f.T_world_camera = T_world_camera;
  f.camera = cam;
  f.cloud = Cloud(cam.width, cam.height);
  f.cloud.is_dense = false;
  f.face_ids.assign(size_t(cam.width) * cam.height, -1);
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const Eigen::Matrix3d R = T_world_camera.linear();
  for (int v = 0; v < cam.height; ++v)
    for (int u = 0; u < cam.width; ++u) {
      const Eigen::Vector3d ray((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, 1.0);
      auto& p = f.cloud.at(u, v);
      p.x = p.y = p.z = nan;
      const auto hit = mesh.castRay(T_world_camera.translation(), R * ray, 8.0);
      if (!hit) continue;
      double z = hit->distance_m / ray.norm();
      if (z < cam.min_range_m || z > cam.max_range_m) continue;
      if (noise_per_m2 > 0.0) z += noise_per_m2 * z * z * normal(rng);
      p.x = static_cast<float>(ray.x() * z);
      p.y = static_cast<float>(ray.y() * z);
      p.z = static_cast<float>(z);
      f.face_ids[size_t(v) * cam.width + u] = mesh.faceId(hit->surface.solid, hit->surface.face);
    }
  return f;
}

/// The true segmentation of a frame: one plane per planar face seen by at least `min_pixels`
/// pixels, with the face's exact plane in the camera frame. `reverse` lists them in reverse order
/// (frame plane indices are not map ids). `face_of_plane` gets the face id of each plane.
inline PlaneSegmentation truthSegmentation(const RenderedFrame& f, const SceneMesh& mesh,
                                           std::vector<int>* face_of_plane = nullptr,
                                           bool reverse = false, int min_pixels = 50) {
  PlaneSegmentation seg;
  seg.width = f.camera.width;
  seg.height = f.camera.height;
  std::map<int, int> count;
  for (int id : f.face_ids)
    if (id >= 0) ++count[id];
  std::vector<int> faces;
  for (const auto& [id, n] : count)
    if (n >= min_pixels && mesh.faces()[id].planar) faces.push_back(id);
  if (reverse) std::reverse(faces.begin(), faces.end());
  const Eigen::Isometry3d T_camera_world = f.T_world_camera.inverse();
  std::map<int, int> plane_of_face;
  for (int face : faces) {
    const SceneFace& sf = mesh.faces()[face];
    PlaneSegment plane;
    plane.id = static_cast<int>(seg.planes.size());
    plane.normal = T_camera_world.linear() * sf.normal_world;
    plane.d = sf.d + sf.normal_world.dot(f.T_world_camera.translation());
    plane_of_face[face] = plane.id;
    seg.planes.push_back(plane);
  }
  seg.labels.assign(f.face_ids.size(), -1);
  std::vector<Eigen::Vector3d> sums(seg.planes.size(), Eigen::Vector3d::Zero());
  for (size_t i = 0; i < f.face_ids.size(); ++i) {
    auto it = plane_of_face.find(f.face_ids[i]);
    if (it == plane_of_face.end()) continue;
    seg.labels[i] = it->second;
    const auto& p = f.cloud.points[i];
    sums[it->second] += Eigen::Vector3d(p.x, p.y, p.z);
    ++seg.planes[it->second].inliers;
  }
  for (PlaneSegment& plane : seg.planes)
    if (plane.inliers > 0) plane.centroid = sums[plane.id] / plane.inliers;
  if (face_of_plane) *face_of_plane = faces;
  return seg;
}

}  // namespace ferroclimb::test

#pragma once
// A simulated stereo depth camera (Intel RealSense D435-like): one ray per pixel into a SceneMesh,
// with the sensor's characteristic errors — disparity noise (depth RMS growing with Z²),
// quantisation, dropouts at depth discontinuities and at grazing incidence, range limits, and extra
// roughness on rusty, dirty or cracked patches. Rendering is deterministic for a given seed,
// whatever the number of threads.

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <Eigen/Geometry>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "ferroclimb/core/surface.h"
#include "ferroclimb/datasets/scene_mesh.h"
#include "ferroclimb/datasets/sequence.h"

namespace ferroclimb {

/// Parameters of the camera model (config/d435.yaml).
struct DepthCameraConfig {
  std::string name = "d435";
  int width = 848;
  int height = 480;
  double hfov_deg = 87.0;
  double vfov_deg = 58.0;
  double min_range_m = 0.17;   ///< depth (z), not ray length
  double max_range_m = 6.0;    ///< depth (z), not ray length
  double depth_scale = 0.001;  ///< m per unit of the 16-bit depth stream
  double frame_rate_hz = 30.0;
  double baseline_m = 0.05;
  double disparity_sigma_px = 0.08;
  bool quantise = true;
  double edge_relative_threshold = 0.05;
  double edge_probability = 0.6;
  double grazing_start_deg = 70.0;
  double grazing_full_deg = 80.0;
  /// Extra RMS roughness (m, along the surface normal) per condition patch; conditions not listed
  /// add none.
  std::map<Condition, double> roughness_m;

  /// Loads and validates a camera file; InputError "FILE: key: problem" on any problem.
  static DepthCameraConfig load(const std::string& path);
  /// A copy without any noise or dropouts (range limits kept): ground-truth rendering.
  DepthCameraConfig noiseFree() const;
};

/// One rendered frame.
struct DepthImage {
  /// Organized width × height cloud in the camera frame (optical: z forward, x right, y down), NaN
  /// where there is no return; is_dense = false.
  pcl::PointCloud<pcl::PointXYZ> cloud_camera;
  /// Global face id (SceneMesh::faceId) of the surface each returned pixel sees; -1 where there is
  /// no return.
  std::vector<int> face_ids;
  /// Noise-free depth (z, m) of the surface each pixel's ray hits within range, also where the
  /// sensor dropped the pixel; NaN where the ray hits nothing in range.
  std::vector<float> true_depth_m;
  int width = 0;
  int height = 0;

  int faceId(int u, int v) const { return face_ids[static_cast<size_t>(v) * width + u]; }
  float trueDepth(int u, int v) const { return true_depth_m[static_cast<size_t>(v) * width + u]; }
};

class DepthCamera {
 public:
  explicit DepthCamera(const DepthCameraConfig& config);
  static DepthCamera load(const std::string& path) {
    return DepthCamera(DepthCameraConfig::load(path));
  }

  const DepthCameraConfig& config() const { return config_; }
  /// Pinhole intrinsics from the field of view: fx = (width/2)/tan(hfov/2), fy =
  /// (height/2)/tan(vfov/2), principal point at the image centre ((width-1)/2, (height-1)/2), with
  /// depth_scale and the range limits.
  const CameraInfo& info() const { return info_; }

  /// Model depth noise (RMS, m) at depth z_m: z² · σ_d / (fx · B).
  double depthSigma_m(double z_m) const;

  /// Renders the view from T_world_camera. `seed` fixes every random draw: the same seed gives the
  /// same image, bit for bit, with any `threads` (>= 1).
  DepthImage render(const SceneMesh& mesh, const Eigen::Isometry3d& T_world_camera,
                    std::uint64_t seed, int threads = 2) const;

 private:
  DepthCameraConfig config_;
  CameraInfo info_;
};

}  // namespace ferroclimb

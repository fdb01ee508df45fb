#pragma once
// Synthetic recorded sequences: camera poses along a path through a scene, rendered with the
// simulated depth camera and written as a sequence folder (docs/FORMATS.md) with ground truth
// (world-frame faces and per-pixel face labels).

#include <Eigen/Geometry>
#include <cstdint>
#include <map>
#include <ostream>
#include <string>
#include <vector>

#include "ferroclimb/datasets/scene.h"
#include "ferroclimb/datasets/scene_mesh.h"
#include "ferroclimb/datasets/sequence.h"
#include "ferroclimb/sim/depth_camera.h"

namespace ferroclimb {

/// The robot walks in a straight line from the scene's first stance to its first goal: the base
/// position is interpolated linearly, its orientation slerped from the stance's to the goal
/// orientation (the stance's rotated by the smallest rotation that takes its z axis onto the goal's
/// base_normal). Camera = T_world_base · T_base_camera. Frame i is at time i / frame_rate_hz.
/// Throws InputError if the scene has no goal.
std::vector<StampedPose> straightCameraPath(const Scene& scene,
                                            const Eigen::Isometry3d& T_base_camera, int frames,
                                            double frame_rate_hz);

/// The camera circles the centre of the scene's bounding box once, 15° above it (up = -gravity),
/// far enough for the bounding sphere to fill the vertical field of view (capped at 90 % of max
/// range), always looking at the centre. It starts on the side the first stance's base normal
/// faces.
std::vector<StampedPose> orbitCameraPath(const SceneMesh& mesh, const DepthCameraConfig& camera,
                                         int frames, double frame_rate_hz);

/// `path` is "straight", "orbit" or a poses.csv file of camera poses. For a file, `frames` <= 0
/// takes every row; otherwise the first `frames` rows (InputError if the file has fewer).
std::vector<StampedPose> cameraPath(const std::string& path, const SceneMesh& mesh,
                                    const DepthCamera& camera,
                                    const Eigen::Isometry3d& T_base_camera, int frames);

struct GenerateOptions {
  std::uint64_t seed = 1;
  int threads = 2;
  /// Recorded in meta.yaml: the scene file and the generator's settings (path, seed, config files,
  /// …).
  std::string scene_file;
  std::map<std::string, std::string> settings;
};

struct GenerateReport {
  int frames = 0;
  double mean_render_ms = 0.0;
  double mean_valid_fraction = 0.0;   ///< fraction of pixels with a return
  std::vector<std::string> warnings;  ///< e.g. a pose inside a solid
};

/// Renders the camera at every pose and writes the sequence folder `out_dir` atomically (nothing of
/// it exists until every frame is written). Frame i uses a seed derived from options.seed and i.
/// Progress ("\r frame 12/30 …", then a newline) goes to `progress` if given.
GenerateReport generateSequence(const SceneMesh& mesh, const DepthCamera& camera,
                                const std::vector<StampedPose>& poses, const std::string& out_dir,
                                const GenerateOptions& options, std::ostream* progress = nullptr);

}  // namespace ferroclimb

#include "ferroclimb/sim/dataset_generator.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <sstream>

#include "ferroclimb/core/errors.h"

namespace ferroclimb {
namespace {

constexpr double kPi = 3.14159265358979323846;

/// Camera looking from `eye` at `target`, optical axes: z forward, x right, y down, with `up` as
/// the world's up.
Eigen::Isometry3d lookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
                         const Eigen::Vector3d& up) {
  const Eigen::Vector3d z = (target - eye).normalized();
  Eigen::Vector3d x = z.cross(up);
  if (x.norm() < 1e-9) x = z.unitOrthogonal();  // looking straight up or down
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear().col(0) = x;
  T.linear().col(1) = y;
  T.linear().col(2) = z;
  T.translation() = eye;
  return T;
}

double timeOf(int i, double frame_rate_hz) { return frame_rate_hz > 0 ? i / frame_rate_hz : 0.0; }

}  // namespace

std::vector<StampedPose> straightCameraPath(const Scene& scene,
                                            const Eigen::Isometry3d& T_base_camera, int frames,
                                            double frame_rate_hz) {
  if (frames < 1) throw InputError("--frames: must be at least 1");
  if (scene.stances.empty())
    throw InputError(scene.source_file + ": the scene has no stance to start from");
  if (scene.goals.empty()) {
    throw InputError(scene.source_file +
                     ": the scene has no goal, so there is no straight path (try --path orbit)");
  }
  const SceneStance& start = scene.stances.front();
  const SceneGoal& goal = scene.goals.front();
  const Eigen::Quaterniond R_start = start.R_world_base.normalized();
  const Eigen::Vector3d z_start = R_start * Eigen::Vector3d::UnitZ();
  const Eigen::Quaterniond R_goal =
      (Eigen::Quaterniond::FromTwoVectors(z_start, goal.base_normal_world.normalized()) * R_start)
          .normalized();
  std::vector<StampedPose> poses;
  for (int i = 0; i < frames; ++i) {
    const double s = frames == 1 ? 0.0 : static_cast<double>(i) / (frames - 1);
    Eigen::Isometry3d T_world_base = Eigen::Isometry3d::Identity();
    T_world_base.linear() = R_start.slerp(s, R_goal).toRotationMatrix();
    T_world_base.translation() = (1 - s) * start.base_position_world + s * goal.base_position_world;
    poses.push_back({timeOf(i, frame_rate_hz), T_world_base * T_base_camera});
  }
  return poses;
}

std::vector<StampedPose> orbitCameraPath(const SceneMesh& mesh, const DepthCameraConfig& camera,
                                         int frames, double frame_rate_hz) {
  if (frames < 1) throw InputError("--frames: must be at least 1");
  const auto& vertices = mesh.vertices();
  if (vertices.empty())
    throw InputError(mesh.scene().source_file + ": the scene has no solids to orbit");
  Eigen::Vector3d lo = vertices.front(), hi = vertices.front();
  for (const auto& p : vertices) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const Eigen::Vector3d centre = 0.5 * (lo + hi);
  const Eigen::Vector3d gravity = mesh.scene().gravity_world;
  const Eigen::Vector3d up =
      gravity.norm() > 1e-9 ? Eigen::Vector3d(-gravity.normalized()) : Eigen::Vector3d::UnitZ();
  // A horizontal basis (e1, e2) around `up`; the orbit starts where the first stance looks from.
  Eigen::Vector3d e1 = up.unitOrthogonal();
  if (!mesh.scene().stances.empty()) {
    const Eigen::Vector3d n = mesh.scene().stances.front().R_world_base * Eigen::Vector3d::UnitZ();
    const Eigen::Vector3d horizontal = n - n.dot(up) * up;
    if (horizontal.norm() > 1e-6) e1 = horizontal.normalized();
  }
  const Eigen::Vector3d e2 = up.cross(e1);
  // Close enough that the structure fills the view (its horizontal extent across the wide field of
  // view, its height across the narrow one), since depth noise grows with Z²; then pushed out until
  // no pose lies inside a solid.
  Eigen::Vector3d half = 0.5 * (hi - lo);
  const double half_height = std::abs(half.dot(up));
  const double half_width =
      std::sqrt(std::max(0.0, half.squaredNorm() - half_height * half_height));
  const double fit_distance =
      std::max(half_width / std::tan(0.5 * camera.hfov_deg * kPi / 180.0),
               half_height / std::tan(0.5 * camera.vfov_deg * kPi / 180.0)) +
      0.2;
  const double max_distance = std::max(camera.min_range_m + 0.3, 0.9 * camera.max_range_m);
  const double elevation = 25.0 * kPi / 180.0;
  auto eyeAt = [&](int i, double distance) {
    const double azimuth = 2.0 * kPi * i / frames;
    return Eigen::Vector3d(centre + distance * (std::cos(elevation) * (std::cos(azimuth) * e1 +
                                                                       std::sin(azimuth) * e2) +
                                                std::sin(elevation) * up));
  };
  double distance = std::clamp(fit_distance, camera.min_range_m + 0.3, max_distance);
  auto anyInside = [&](double d) {
    for (int i = 0; i < frames; ++i) {
      if (mesh.inside(eyeAt(i, d))) return true;
    }
    return false;
  };
  while (distance < max_distance && anyInside(distance))
    distance = std::min(max_distance, distance * 1.1);
  std::vector<StampedPose> poses;
  poses.reserve(frames);
  for (int i = 0; i < frames; ++i) {
    poses.push_back({timeOf(i, frame_rate_hz), lookAt(eyeAt(i, distance), centre, up)});
  }
  return poses;
}

std::vector<StampedPose> cameraPath(const std::string& path, const SceneMesh& mesh,
                                    const DepthCamera& camera,
                                    const Eigen::Isometry3d& T_base_camera, int frames) {
  const double rate = camera.config().frame_rate_hz;
  if (path == "straight") return straightCameraPath(mesh.scene(), T_base_camera, frames, rate);
  if (path == "orbit") return orbitCameraPath(mesh, camera.config(), frames, rate);
  if (!std::filesystem::exists(path)) {
    throw InputError(path + ": not a camera path (straight, orbit) and no such poses file");
  }
  std::vector<StampedPose> poses = readPosesCsv(path);
  if (frames > 0) {
    if (static_cast<size_t>(frames) > poses.size()) {
      throw InputError(path + ": has " + std::to_string(poses.size()) + " poses, fewer than the " +
                       std::to_string(frames) + " frames asked for");
    }
    poses.resize(static_cast<size_t>(frames));
  }
  return poses;
}

GenerateReport generateSequence(const SceneMesh& mesh, const DepthCamera& camera,
                                const std::vector<StampedPose>& poses, const std::string& out_dir,
                                const GenerateOptions& options, std::ostream* progress) {
  if (poses.empty()) throw InputError(out_dir + ": no camera poses to render");
  SequenceMeta meta;
  meta.source_type = "generator";
  meta.source_name = "ferroclimb dataset generate";
  meta.settings = options.settings;
  meta.settings["seed"] = std::to_string(options.seed);
  meta.settings["camera_model"] = camera.config().name;
  meta.scene_file = options.scene_file;
  meta.frame_rate_hz = camera.config().frame_rate_hz;

  GenerateReport report;
  for (size_t i = 0; i < poses.size(); ++i) {
    const Eigen::Vector3d p = poses[i].T_world_camera.translation();
    if (mesh.inside(p)) {
      report.warnings.push_back("frame " + std::to_string(i) + ": the camera is inside a solid");
    }
  }

  SequenceWriter writer(out_dir, camera.info(), meta);
  writer.setTruthFaces(truthFacesOf(mesh));
  double total_ms = 0.0, total_valid = 0.0;
  const size_t pixels = static_cast<size_t>(camera.info().width) * camera.info().height;
  for (size_t i = 0; i < poses.size(); ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    // Each frame's noise depends only on the seed and the frame number.
    const std::uint64_t frame_seed = options.seed * 0x9e3779b97f4a7c15ull + i;
    const DepthImage image =
        camera.render(mesh, poses[i].T_world_camera, frame_seed, options.threads);
    total_ms +=
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    const auto valid =
        std::count_if(image.face_ids.begin(), image.face_ids.end(), [](int id) { return id >= 0; });
    total_valid += static_cast<double>(valid) / pixels;
    writer.addFrame(image.cloud_camera, poses[i], &image.face_ids);
    if (progress) {
      std::ostringstream line;  // a local stream, so the caller's stream keeps its formatting
      line << "\r frame " << (i + 1) << "/" << poses.size() << "  " << std::fixed
           << std::setprecision(0) << total_ms / (i + 1) << " ms/frame render, "
           << 100.0 * valid / pixels << " % valid   ";
      *progress << line.str() << std::flush;
    }
  }
  if (progress) *progress << "\n";
  writer.commit();
  report.frames = static_cast<int>(poses.size());
  report.mean_render_ms = total_ms / poses.size();
  report.mean_valid_fraction = total_valid / poses.size();
  return report;
}

}  // namespace ferroclimb

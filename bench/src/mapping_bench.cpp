// ferroclimb bench mapping: SurfaceMap::integrate against plain OctoMap OcTree::insertPointCloud on
// the same posed frames, in one process: frames per second and their ratio, then the surface
// coverage, precision and normal error of both maps against the scene's true surfaces. The frames
// are rendered by the simulated D435 (noise, dropouts) along the scene's straight path (or an
// orbit) and segmented by PlaneSegmenter; segmentation is timed separately, it is not part of
// either integration figure. The plain OctoMap has no normals: they are fitted to its occupied
// voxels (PCA over the 5×5×5 neighbourhood), the usual way to get normals out of an occupancy map.

#include <octomap/OcTree.h>

#include <CLI/CLI.hpp>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <random>
#include <sstream>

#include "ferroclimb/bench/benchmarks.h"
#include "ferroclimb/core/errors.h"
#include "ferroclimb/core/robot_model.h"
#include "ferroclimb/datasets/scene.h"
#include "ferroclimb/datasets/scene_mesh.h"
#include "ferroclimb/mapping/map_evaluation.h"
#include "ferroclimb/mapping/surface_map.h"
#include "ferroclimb/perception/plane_segmenter.h"
#include "ferroclimb/perception/surface_quality.h"
#include "ferroclimb/sim/dataset_generator.h"
#include "ferroclimb/sim/depth_camera.h"

namespace ferroclimb::bench {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double secondsSince(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

std::string resolveScene(const std::string& scene, const std::string& data_dir) {
  if (fs::exists(scene)) return scene;
  const fs::path stored = fs::path(data_dir) / "datasets" / "scenes" / (scene + ".yaml");
  if (scene.find('/') == std::string::npos && fs::exists(stored)) return stored.string();
  throw InputError(scene + ": no such scene file, and no stored scene of that name");
}

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

struct Options {
  std::string data_dir = FERROCLIMB_SOURCE_DIR;  ///< holds config/ and datasets/scenes/
  std::string scene = "wall_to_ceiling";
  int frames = 30;
  int baseline_frames = -1;  ///< -1: all
  double resolution = 0.02;
  std::string path = "straight";
  std::uint64_t seed = 1;
  std::string robot;
  double max_range = 3.0;
  int pixel_stride = 0;
};

/// Surface voxels of a plain OcTree: its occupied leaves, with PCA normals of their neighbours.
std::vector<SurfaceVoxel> plainOctreeVoxels(const octomap::OcTree& tree) {
  std::vector<SurfaceVoxel> out;
  const double res = tree.getResolution();
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    if (!tree.isNodeOccupied(*it)) continue;
    const int size = static_cast<int>(std::lround(it.getSize() / res));
    const octomap::OcTreeKey k0 = it.getIndexKey();
    for (int z = 0; z < size; ++z)
      for (int y = 0; y < size; ++y)
        for (int x = 0; x < size; ++x) {
          const octomap::OcTreeKey key(k0[0] + x, k0[1] + y, k0[2] + z);
          const octomap::point3d c = tree.keyToCoord(key);
          SurfaceVoxel v;
          v.center_world = Eigen::Vector3d(c.x(), c.y(), c.z());
          v.surface_point_world = v.center_world;
          v.occupancy = it->getOccupancy();
          Eigen::Vector3d sum = Eigen::Vector3d::Zero();
          Eigen::Matrix3d outer = Eigen::Matrix3d::Zero();
          int n = 0;
          for (int dz = -2; dz <= 2; ++dz)
            for (int dy = -2; dy <= 2; ++dy)
              for (int dx = -2; dx <= 2; ++dx) {
                const octomap::OcTreeKey nk(key[0] + dx, key[1] + dy, key[2] + dz);
                const octomap::OcTreeNode* node = tree.search(nk);
                if (!node || !tree.isNodeOccupied(node)) continue;
                const Eigen::Vector3d p(dx, dy, dz);
                sum += p;
                outer += p * p.transpose();
                ++n;
              }
          if (n >= 5) {
            const Eigen::Vector3d mean = sum / n;
            Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(outer / n -
                                                                  mean * mean.transpose());
            if (solver.eigenvalues()(1) > 2.0 * solver.eigenvalues()(0))
              v.n_world = solver.eigenvectors().col(0);
          }
          out.push_back(v);
        }
  }
  return out;
}

void printAccuracy(const char* name, const SurfaceAccuracy& a) {
  std::printf("  %-26s %9zu %9.1f %% %9.1f %% %8.2f %8.2f %8.2f\n", name, a.voxels,
              100.0 * a.coverage, 100.0 * a.precision, a.normal_error_median_deg,
              a.normal_error_mean_deg, a.normal_error_p95_deg);
}

int run(const Options& opt) {
  const std::string scene_path = resolveScene(opt.scene, opt.data_dir);
  const Scene scene = loadScene(scene_path);
  const std::string robot_path =
      opt.robot.empty() ? opt.data_dir + "/config/magnecko.yaml" : opt.robot;
  const RobotModel robot = RobotModel::load(robot_path);
  const DepthCamera camera = DepthCamera::load(robot.cameraConfigPath());
  const SceneMesh mesh(scene);
  if (opt.frames < 1) throw InputError("--frames: must be at least 1");
  const std::vector<StampedPose> poses =
      cameraPath(opt.path, mesh, camera, robot.T_base_camera(), opt.frames);
  const CameraInfo& info = camera.info();
  const int baseline_frames = opt.baseline_frames < 0
                                  ? static_cast<int>(poses.size())
                                  : std::min<int>(opt.baseline_frames, poses.size());

  std::printf(
      "ferroclimb bench mapping: scene %s, %zu frames %dx%d (%s path), resolution %.3f m, "
      "max range %.1f m\n",
      scene.name.c_str(), poses.size(), info.width, info.height, opt.path.c_str(), opt.resolution,
      opt.max_range);

  // Render and segment every frame first: neither is part of the integration figures.
  std::vector<Cloud> clouds(poses.size());
  std::vector<PlaneSegmentation> segs(poses.size());
  std::vector<std::vector<double>> qualities(poses.size());
  std::vector<Eigen::Vector3d> truth_points;
  PlaneSegmenter segmenter;
  std::vector<double> segment_ms, quality_ms;
  for (size_t i = 0; i < poses.size(); ++i) {
    const DepthImage image = camera.render(mesh, poses[i].T_world_camera, opt.seed + i, 2);
    clouds[i] = image.cloud_camera;
    auto t0 = Clock::now();
    segs[i] = segmenter.segment(clouds[i]);
    segment_ms.push_back(1e3 * secondsSince(t0));
    t0 = Clock::now();
    const auto q = assessSurfaceQuality(clouds[i], segs[i], robot.adhesion());
    quality_ms.push_back(1e3 * secondsSince(t0));
    for (const SegmentQuality& s : q) qualities[i].push_back(std::clamp(s.adhesion, 0.0, 1.0));
    // The true surface this frame saw (pixels with a return), within both maps' range crop.
    for (int v = 0; v < image.height; v += 2)
      for (int u = 0; u < image.width; u += 2) {
        if (!std::isfinite(image.cloud_camera.at(u, v).z)) continue;
        const float z = image.trueDepth(u, v);
        if (!(z > 0.f) || z > opt.max_range) continue;
        const Eigen::Vector3d p_camera((u - info.cx) / info.fx * z, (v - info.cy) / info.fy * z, z);
        truth_points.push_back(poses[i].T_world_camera * p_camera);
      }
    std::fprintf(stderr, "\r  rendering and segmenting frame %zu/%zu", i + 1, poses.size());
  }
  std::fprintf(stderr, "\n");

  // Ours.
  SurfaceMapConfig config;
  config.resolution_m = opt.resolution;
  config.max_range_m = opt.max_range;
  config.pixel_stride = opt.pixel_stride;
  SurfaceMap map(config);
  std::vector<double> ours_ms;
  IntegrationStats sum;
  const auto t_ours = Clock::now();
  for (size_t i = 0; i < poses.size(); ++i) {
    const IntegrationStats s =
        map.integrate(clouds[i], poses[i].T_world_camera, segs[i], qualities[i], info);
    ours_ms.push_back(s.total_ms);
    sum.aggregate_ms += s.aggregate_ms;
    sum.associate_ms += s.associate_ms;
    sum.carve_ms += s.carve_ms;
    sum.update_ms += s.update_ms;
    sum.surface_updates += s.surface_updates;
    sum.free_cells += s.free_cells;
  }
  const double ours_s = secondsSince(t_ours);
  const double n = static_cast<double>(poses.size());

  // Plain OctoMap on the same frames (points transformed to the world, NaNs dropped).
  octomap::OcTree plain(opt.resolution);
  std::vector<double> plain_ms;
  const auto t_plain = Clock::now();
  for (int i = 0; i < baseline_frames; ++i) {
    const auto t0 = Clock::now();
    const Eigen::Isometry3d& T = poses[i].T_world_camera;
    octomap::Pointcloud pc;
    pc.reserve(clouds[i].size());
    for (const auto& p : clouds[i].points) {
      if (!(p.z > 0.f) || !std::isfinite(p.x) || !std::isfinite(p.y)) continue;
      const Eigen::Vector3d w = T * Eigen::Vector3d(p.x, p.y, p.z);
      pc.push_back(static_cast<float>(w.x()), static_cast<float>(w.y()), static_cast<float>(w.z()));
    }
    const Eigen::Vector3d o = T.translation();
    plain.insertPointCloud(pc, octomap::point3d(o.x(), o.y(), o.z()), opt.max_range);
    plain_ms.push_back(1e3 * secondsSince(t0));
    std::fprintf(stderr, "\r  plain insertPointCloud frame %d/%d: %.0f ms", i + 1, baseline_frames,
                 plain_ms.back());
  }
  std::fprintf(stderr, "\n");
  const double plain_s = secondsSince(t_plain);

  const double ours_fps = n / ours_s;
  const double plain_fps = baseline_frames / plain_s;
  std::printf("\nIntegration (one core, frames already segmented)\n");
  std::printf("  %-26s %8s %12s %10s %10s\n", "method", "frames", "median ms", "frames/s", "ratio");
  std::printf("  %-26s %8zu %12.1f %10.1f %9.1fx\n", "SurfaceMap::integrate", poses.size(),
              median(ours_ms), ours_fps, ours_fps / plain_fps);
  std::printf("  %-26s %8d %12.1f %10.2f %9.1fx\n", "OcTree::insertPointCloud", baseline_frames,
              median(plain_ms), plain_fps, 1.0);
  std::printf(
      "  ours per frame: aggregate %.1f ms, associate %.2f ms, carve %.1f ms, tree update "
      "%.1f ms; %.0f voxel hits and %.0f free cells per frame\n",
      sum.aggregate_ms / n, sum.associate_ms / n, sum.carve_ms / n, sum.update_ms / n,
      sum.surface_updates / n, sum.free_cells / n);
  std::printf(
      "  perception (not in the figures above): segmentation median %.1f ms, surface "
      "quality median %.1f ms per frame\n",
      median(segment_ms), median(quality_ms));

  // Accuracy against the scene's true surfaces.
  const std::vector<SurfaceVoxel> ours_voxels = map.allSurfaceVoxels();
  const std::vector<SurfaceVoxel> plain_voxels = plainOctreeVoxels(plain);
  const SurfaceAccuracy ours_acc =
      evaluateSurfaceAccuracy(ours_voxels, opt.resolution, mesh, truth_points, false);
  const SurfaceAccuracy ours_oriented =
      evaluateSurfaceAccuracy(ours_voxels, opt.resolution, mesh, {}, true);
  std::vector<Eigen::Vector3d> plain_truth = truth_points;
  if (baseline_frames < static_cast<int>(poses.size()))
    std::printf("  (plain OctoMap saw only the first %d frames: its coverage is against all)\n",
                baseline_frames);
  const SurfaceAccuracy plain_acc =
      evaluateSurfaceAccuracy(plain_voxels, opt.resolution, mesh, plain_truth, false);
  std::printf("\nSurface against the scene (%zu observed true surface voxels)\n",
              ours_acc.truth_voxels);
  std::printf("  %-26s %9s %11s %11s %8s %8s %8s\n", "map", "voxels", "coverage", "precision",
              "n med°", "n mean°", "n p95°");
  printAccuracy("SurfaceMap", ours_acc);
  printAccuracy("plain OcTree + PCA normals", plain_acc);
  std::printf("  SurfaceMap normals oriented: median %.2f°, p95 %.2f°, %.2f %% into the steel\n",
              ours_oriented.normal_error_median_deg, ours_oriented.normal_error_p95_deg,
              100.0 * ours_oriented.wrong_side_fraction);
  {
    // Where the imprecise voxels come from: points on a plane are snapped onto it, the others
    // keep the sensor's noise.
    size_t off_labelled = 0, off_unlabelled = 0, labelled = 0;
    for (const SurfaceVoxel& v : ours_voxels) {
      labelled += v.plane_id >= 0;
      if (mesh.distance(v.center_world) > opt.resolution)
        (v.plane_id >= 0 ? off_labelled : off_unlabelled)++;
    }
    std::printf(
        "  SurfaceMap: %.1f %% of voxels on a map plane; more than a voxel off the surface: "
        "%zu on a plane, %zu without\n",
        100.0 * labelled / std::max<size_t>(1, ours_voxels.size()), off_labelled, off_unlabelled);
  }
  const MapStatistics stats = map.statistics();
  std::printf("  SurfaceMap: %zu nodes, %.1f MB, %zu planes; plain OcTree: %zu nodes, %.1f MB\n",
              stats.nodes, stats.memory_bytes / 1e6, stats.live_planes, plain.size(),
              plain.memoryUsage() / 1e6);

  // The planner's queries, on this map and on the scene's true-surface map.
  const auto t_scene = Clock::now();
  const SurfaceMap truth_map = SurfaceMap::fromScene(mesh, robot.adhesion(), opt.resolution);
  const double scene_s = secondsSince(t_scene);
  std::printf(
      "\nQueries (µs per call; foothold box 0.15 m, nearest within 0.05 m, 0.3 m leg "
      "segment, 0.4 x 0.3 x 0.12 m body box)\n");
  std::printf("  %-34s %9s %9s %9s %9s %9s\n", "map", "region", "nearest", "segment", "box",
              "voxels");
  for (const auto& [name, m] :
       {std::pair<const char*, const SurfaceMap*>{"SurfaceMap from the frames", &map},
        std::pair<const char*, const SurfaceMap*>{"SurfaceMap::fromScene", &truth_map}}) {
    const std::vector<SurfaceVoxel> all = m->allSurfaceVoxels();
    if (all.empty()) continue;
    std::mt19937 rng(5);
    std::uniform_int_distribution<size_t> pick(0, all.size() - 1);
    std::uniform_real_distribution<double> off(-1.0, 1.0);
    auto randomVector = [&] { return Eigen::Vector3d(off(rng), off(rng), off(rng)); };
    // A point `lift` out from a random surface voxel along its normal, jittered by `jitter`.
    auto nearSurface = [&](double lift, double jitter) {
      const SurfaceVoxel& v = all[pick(rng)];
      const Eigen::Vector3d n = v.hasNormal() ? v.n_world : Eigen::Vector3d::Zero();
      return Eigen::Vector3d(v.center_world + lift * n + jitter * randomVector());
    };
    constexpr int kCalls = 4000;
    std::vector<SurfaceVoxel> buffer;
    size_t found = 0, returned = 0;
    auto t0 = Clock::now();
    for (int i = 0; i < kCalls; ++i) {
      const Eigen::Vector3d c = nearSurface(0.0, 0.05);
      m->surfaceVoxels(Eigen::AlignedBox3d(c - Eigen::Vector3d::Constant(0.075),
                                           c + Eigen::Vector3d::Constant(0.075)),
                       buffer);
      returned += buffer.size();
    }
    const double region_us = 1e6 * secondsSince(t0) / kCalls;
    t0 = Clock::now();
    for (int i = 0; i < kCalls; ++i)
      found += m->nearestSurface(nearSurface(0.03, 0.02), 0.05).has_value();
    const double nearest_us = 1e6 * secondsSince(t0) / kCalls;
    t0 = Clock::now();
    for (int i = 0; i < kCalls; ++i) {
      const Eigen::Vector3d a = nearSurface(0.1, 0.02);
      found += m->segmentFree(a, a + 0.3 * randomVector().normalized());
    }
    const double segment_us = 1e6 * secondsSince(t0) / kCalls;
    t0 = Clock::now();
    for (int i = 0; i < kCalls; ++i) {
      Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
      T.linear() =
          Eigen::Quaterniond(
              Eigen::Vector4d(randomVector().x(), off(rng), off(rng), off(rng)).normalized())
              .toRotationMatrix();
      T.translation() = nearSurface(0.12, 0.02);
      found += m->boxFree(T, Eigen::Vector3d(0.4, 0.3, 0.12));
    }
    const double box_us = 1e6 * secondsSince(t0) / kCalls;
    std::printf("  %-34s %9.1f %9.1f %9.1f %9.1f %9.0f\n", name, region_us, nearest_us, segment_us,
                box_us, double(returned) / kCalls);
    (void)found;
  }
  std::printf("  (fromScene built the true-surface map in %.2f s)\n", scene_s);
  return 0;
}

}  // namespace

int runMappingBench(const std::vector<std::string>& args) {
  CLI::App app{"ferroclimb bench mapping: SurfaceMap integration against plain OctoMap"};
  app.name("ferroclimb bench mapping");
  Options opt;
  app.add_option("--data", opt.data_dir, "folder with config/ and datasets/scenes/")
      ->capture_default_str();
  app.add_option("--scene", opt.scene, "scene file or stored scene name")->capture_default_str();
  app.add_option("--frames", opt.frames, "frames rendered along the path")->capture_default_str();
  app.add_option("--baseline-frames", opt.baseline_frames,
                 "frames given to plain insertPointCloud (default: all)");
  app.add_option("--resolution", opt.resolution, "voxel size, m")->capture_default_str();
  app.add_option("--max-range", opt.max_range, "range crop for both maps, m")
      ->capture_default_str();
  app.add_option("--pixel-stride", opt.pixel_stride,
                 "SurfaceMap pixel stride (0 adaptive, 1 every pixel)")
      ->capture_default_str();
  app.add_option("--path", opt.path, "straight | orbit | poses.csv")->capture_default_str();
  app.add_option("--seed", opt.seed, "camera noise seed")->capture_default_str();
  app.add_option("--robot", opt.robot, "robot configuration (default config/magnecko.yaml)");
  try {
    std::vector<std::string> reversed(args.rbegin(), args.rend());  // CLI11 parses from the back
    app.parse(reversed);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : 2;
  }
  try {
    return run(opt);
  } catch (const InputError& e) {
    std::cerr << "ferroclimb bench mapping: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "ferroclimb bench mapping: failed: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace ferroclimb::bench

// ferroclimb bench perception: our organized plane segmentation beside PCL's
// OrganizedMultiPlaneSegmentation with IntegralImageNormalEstimation (the pipeline of PCL's
// organized segmentation demo), on the same frames in one run: the real Kinect captures of
// datasets/real and simulated D435 frames of the stored scenes. Reports time per frame (median,
// p95, ratio) and, on simulated frames, SegComp-style accuracy against the renderer's face labels.

#include <pcl/features/integral_image_normal.h>
#include <pcl/segmentation/organized_multi_plane_segmentation.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <map>
#include <sstream>

#include "ferroclimb/bench/benchmarks.h"
#include "ferroclimb/core/atomic_file.h"
#include "ferroclimb/core/errors.h"
#include "ferroclimb/core/robot_model.h"
#include "ferroclimb/datasets/scene.h"
#include "ferroclimb/datasets/scene_mesh.h"
#include "ferroclimb/datasets/sequence.h"
#include "ferroclimb/perception/plane_segmenter.h"
#include "ferroclimb/perception/segmentation_score.h"
#include "ferroclimb/sim/dataset_generator.h"
#include "ferroclimb/sim/depth_camera.h"

namespace ferroclimb::bench {
namespace {

using Clock = std::chrono::steady_clock;

struct BenchFrame {
  std::string group;  // "real 640x480" | "sim 848x480"
  std::string name;
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud;
  std::vector<int> truth_labels;  // simulated only
  std::vector<TruthPlane> truth;  // simulated only, camera frame
};

struct Stats {
  std::vector<double> ours_ms, pcl_ms;
  std::vector<SegmentationScore> ours_score, pcl_score;
};

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1) + 0.5))];
}

// PCL's organized multi-plane segmentation, configured as in its organized segmentation demo.
struct PclPipeline {
  pcl::IntegralImageNormalEstimation<pcl::PointXYZ, pcl::Normal> normals;
  pcl::OrganizedMultiPlaneSegmentation<pcl::PointXYZ, pcl::Normal, pcl::Label> mps;
  PclPipeline() {
    normals.setNormalEstimationMethod(normals.COVARIANCE_MATRIX);
    normals.setMaxDepthChangeFactor(0.02f);
    normals.setNormalSmoothingSize(20.0f);
    mps.setMinInliers(800);
    mps.setAngularThreshold(3.0 * 3.14159265358979323846 / 180.0);
    mps.setDistanceThreshold(0.02);
  }
  // Returns the segmentation as labels per pixel, planes with normals toward the sensor.
  PlaneSegmentation run(const pcl::PointCloud<pcl::PointXYZ>::Ptr& cloud) {
    pcl::PointCloud<pcl::Normal>::Ptr n(new pcl::PointCloud<pcl::Normal>);
    normals.setInputCloud(cloud);
    normals.compute(*n);
    mps.setInputNormals(n);
    mps.setInputCloud(cloud);
    std::vector<pcl::PlanarRegion<pcl::PointXYZ>,
                Eigen::aligned_allocator<pcl::PlanarRegion<pcl::PointXYZ>>>
        regions;
    std::vector<pcl::ModelCoefficients> coefficients;
    std::vector<pcl::PointIndices> inliers, label_indices, boundary_indices;
    pcl::PointCloud<pcl::Label>::Ptr labels(new pcl::PointCloud<pcl::Label>);
    mps.segmentAndRefine(regions, coefficients, inliers, labels, label_indices, boundary_indices);
    PlaneSegmentation seg;
    seg.width = static_cast<int>(cloud->width);
    seg.height = static_cast<int>(cloud->height);
    seg.labels.assign(cloud->size(), -1);
    for (size_t r = 0; r < inliers.size() && r < coefficients.size(); ++r) {
      PlaneSegment p;
      p.id = static_cast<int>(r);
      const auto& c = coefficients[r].values;
      Eigen::Vector3d normal(c[0], c[1], c[2]);
      double d = c[3];
      const double len = normal.norm();
      normal /= len;
      d /= len;
      if (d < 0) {  // face the sensor: d = -n·p > 0 for points in front
        normal = -normal;
        d = -d;
      }
      p.normal = normal;
      p.d = d;
      p.inliers = static_cast<int>(inliers[r].indices.size());
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      for (int i : inliers[r].indices) {
        seg.labels[i] = p.id;
        sum += cloud->points[i].getVector3fMap().cast<double>();
      }
      p.centroid = sum / std::max(1, p.inliers);
      p.mean_depth_m = p.centroid.z();
      seg.planes.push_back(p);
    }
    return seg;
  }
};

std::vector<BenchFrame> realFrames(const std::string& data_dir) {
  std::vector<BenchFrame> frames;
  const std::filesystem::path dir = std::filesystem::path(data_dir) / "datasets" / "real";
  std::vector<std::string> files;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    if (e.path().extension() == ".pcd") files.push_back(e.path().string());
  }
  std::sort(files.begin(), files.end());
  for (const auto& f : files) {
    BenchFrame b;
    b.group = "real Kinect 640x480";
    b.name = std::filesystem::path(f).filename().string();
    b.cloud = readCloudFile(f);
    if (b.cloud->height > 1) frames.push_back(b);
  }
  return frames;
}

std::vector<BenchFrame> simulatedFrames(const std::string& data_dir,
                                        const std::vector<std::string>& scenes, int per_scene) {
  std::vector<BenchFrame> frames;
  const RobotModel robot = RobotModel::load(data_dir + "/config/magnecko.yaml");
  const DepthCamera camera = DepthCamera::load(robot.cameraConfigPath());
  for (const auto& name : scenes) {
    const Scene scene = loadScene(data_dir + "/datasets/scenes/" + name + ".yaml");
    const SceneMesh mesh(scene);
    const auto poses =
        straightCameraPath(scene, robot.T_base_camera(), per_scene, camera.config().frame_rate_hz);
    for (size_t i = 0; i < poses.size(); ++i) {
      const Eigen::Isometry3d& T_wc = poses[i].T_world_camera;
      DepthImage image = camera.render(mesh, T_wc, 1000 + i);
      BenchFrame b;
      b.group = "sim D435 848x480";
      b.name = name + "#" + std::to_string(i);
      b.cloud.reset(new pcl::PointCloud<pcl::PointXYZ>(std::move(image.cloud_camera)));
      std::vector<TruthPlane> planes_world;
      for (size_t f = 0; f < mesh.faces().size(); ++f) {
        const SceneFace& face = mesh.faces()[f];
        if (face.planar) planes_world.push_back({static_cast<int>(f), face.normal_world, face.d});
      }
      b.truth_labels = image.face_ids;
      b.truth = truthInCameraFrame(planes_world, T_wc, b.truth_labels);
      frames.push_back(std::move(b));
    }
  }
  return frames;
}

void printScores(const std::string& label, const std::vector<SegmentationScore>& scores) {
  const ScoreTotals t = addUp(scores);
  const SegmentationScore& s = t.sum;
  std::cout << "  " << std::left << std::setw(8) << label << std::right
            << " truth planes (>=2% of image) " << s.truth_regions << ", correct " << s.correct
            << " (" << std::fixed << std::setprecision(1) << 100.0 * s.correctRate() << " %), over "
            << s.over_segmented << ", under " << s.under_segmented << ", missed " << s.missed
            << ", noise " << s.noise << "; normal error mean " << std::setprecision(2)
            << t.mean_normal_error_deg << " deg max " << t.max_normal_error_deg
            << " deg; offset error max (within 2 m) " << std::setprecision(1)
            << 1000.0 * t.max_offset_error_m << " mm\n";
}

}  // namespace

int runPerceptionBench(const std::vector<std::string>& args) {
  std::string data_dir = FERROCLIMB_SOURCE_DIR;
  int runs = 15, pcl_runs = 2, per_scene = 4;
  bool verbose = false;
  std::vector<std::string> scenes = {"ground_to_wall", "wall_to_ceiling", "ceiling_to_wall",
                                     "wall_to_ground", "i_beam",          "ship_hull_ribs",
                                     "rusty_patches",  "non_steel_gap"};
  for (size_t i = 0; i < args.size(); ++i) {
    auto value = [&]() -> std::string {
      if (i + 1 >= args.size()) throw InputError("bench perception: " + args[i] + " needs a value");
      return args[++i];
    };
    if (args[i] == "--data") {
      data_dir = value();
    } else if (args[i] == "--runs") {
      runs = std::stoi(value());
    } else if (args[i] == "--frames-per-scene") {
      per_scene = std::stoi(value());
    } else if (args[i] == "--verbose") {
      verbose = true;
    } else if (args[i] == "--quick") {
      runs = 3;
      pcl_runs = 1;
      per_scene = 1;
      scenes.resize(2);
    } else {
      throw InputError(
          "bench perception: unknown argument '" + args[i] +
          "' (expected --data DIR, --runs N, --frames-per-scene N, --quick, --verbose)");
    }
  }
  if (runs < 1 || per_scene < 1)
    throw InputError("bench perception: --runs and --frames-per-scene must be >= 1");

  std::vector<BenchFrame> frames = realFrames(data_dir);
  const auto sim = simulatedFrames(data_dir, scenes, per_scene);
  frames.insert(frames.end(), sim.begin(), sim.end());

  PlaneSegmenter ours;
  PclPipeline pcl_pipeline;
  std::map<std::string, Stats> groups;
  for (size_t f = 0; f < frames.size(); ++f) {
    const BenchFrame& b = frames[f];
    std::cerr << "\rbench perception: frame " << (f + 1) << "/" << frames.size() << " " << std::left
              << std::setw(40) << b.name << std::right << std::flush;
    Stats& st = groups[b.group];
    PlaneSegmentation seg_ours, seg_pcl;
    for (int r = 0; r < runs; ++r) {
      const auto t0 = Clock::now();
      seg_ours = ours.segment(*b.cloud);
      st.ours_ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
    }
    for (int r = 0; r < pcl_runs; ++r) {
      const auto t0 = Clock::now();
      seg_pcl = pcl_pipeline.run(b.cloud);
      st.pcl_ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
    }
    if (!b.truth.empty()) {
      st.ours_score.push_back(scoreSegmentation(seg_ours, b.truth_labels, b.truth));
      st.pcl_score.push_back(scoreSegmentation(seg_pcl, b.truth_labels, b.truth));
      if (verbose) {
        const SegmentationScore& s = st.ours_score.back();
        std::cerr << "\n  " << b.name << ": truth " << s.truth_regions << " correct " << s.correct
                  << " over " << s.over_segmented << " under " << s.under_segmented << " missed "
                  << s.missed << " noise " << s.noise << " planes " << seg_ours.planes.size();
        for (const auto& e : s.errors) {
          std::cerr << "\n    truth " << e.truth_id << " -> plane " << e.plane_id << " normal "
                    << e.normal_error_deg << " deg offset " << 1000 * e.offset_error_m
                    << " mm at z " << e.mean_depth_m << " px " << e.truth_pixels;
        }
        std::cerr << "\n";
      }
    }
  }
  std::cerr << "\n";
  std::cout << "ferroclimb bench perception: one core, " << runs << " runs of ours and " << pcl_runs
            << " of PCL per frame\n";
  for (const auto& [group, st] : groups) {
    const double om = percentile(st.ours_ms, 0.5), op = percentile(st.ours_ms, 0.95);
    const double pm = percentile(st.pcl_ms, 0.5), pp = percentile(st.pcl_ms, 0.95);
    std::cout << std::fixed << std::setprecision(2) << group << " (" << st.ours_ms.size() / runs
              << " frames)\n"
              << "  time per frame: ours median " << om << " ms, p95 " << op
              << " ms | PCL OMPS+II normals median " << pm << " ms, p95 " << pp
              << " ms | ratio (median) " << std::setprecision(1) << pm / om << "x\n";
    if (!st.ours_score.empty()) {
      printScores("ours", st.ours_score);
      printScores("PCL", st.pcl_score);
    }
  }
  return 0;
}

}  // namespace ferroclimb::bench

// ferroclimb run DATASET --out DIR: the offline pipeline over a whole recorded sequence. Every
// frame is perceived (planes, corners, surface quality) and, when it has a pose, fused into the
// SurfaceMap. DIR gets report.json (per-frame timings and results, skipped frames with their
// reasons, map statistics, accuracy against ground truth when the sequence has it), the map
// (map.ot, map.ply, map.bt) and pictures (first and last frame, map, timings).

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "commands.h"
#include "ferroclimb/core/atomic_file.h"
#include "ferroclimb/core/errors.h"
#include "ferroclimb/datasets/sequence.h"
#include "ferroclimb/mapping/map_image.h"
#include "ferroclimb/mapping/surface_map.h"
#include "ferroclimb/perception/segmentation_image.h"
#include "ferroclimb/perception/segmentation_score.h"
#include "json_output.h"

namespace ferroclimb::apps {
namespace {

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

struct RunArgs {
  std::string dataset;
  std::string out;
  std::string robot;
  std::string intrinsics;
  double resolution_m = 0.02;
};

struct Series {
  std::vector<double> values;
  void add(double v) { values.push_back(v); }
  nlohmann::json summary() const {
    if (values.empty()) return {{"frames", 0}};
    std::vector<double> v = values;
    std::sort(v.begin(), v.end());
    auto at = [&](double q) {
      return v[std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1) + 0.5))];
    };
    double mean = 0;
    for (double x : v) mean += x / v.size();
    return {{"frames", v.size()},
            {"median", at(0.5)},
            {"p95", at(0.95)},
            {"max", v.back()},
            {"mean", mean}};
  }
};

// Per-frame stage times as a line plot (ms over frame index), one colour per stage.
void writeTimingPlot(const std::map<std::string, std::vector<std::pair<int, double>>>& series,
                     const std::string& path) {
  const int W = 900, H = 420, left = 60, right = 170, top = 30, bottom = 40;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  double max_ms = 1e-3;
  int max_frame = 1;
  for (const auto& [name, pts] : series) {
    for (const auto& [f, ms] : pts) {
      max_ms = std::max(max_ms, ms);
      max_frame = std::max(max_frame, f);
    }
  }
  auto X = [&](double f) { return static_cast<int>(left + (W - left - right) * f / max_frame); };
  auto Y = [&](double ms) {
    return static_cast<int>(H - bottom - (H - top - bottom) * ms / (1.1 * max_ms));
  };
  cv::rectangle(img, cv::Point(left, top), cv::Point(W - right, H - bottom), cv::Scalar(0, 0, 0));
  for (int k = 0; k <= 4; ++k) {
    const double ms = 1.1 * max_ms * k / 4;
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.1f", ms);
    cv::putText(img, buf, cv::Point(5, Y(ms) + 4), cv::FONT_HERSHEY_SIMPLEX, 0.4,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  cv::putText(img, "ms per frame by stage", cv::Point(left, 20), cv::FONT_HERSHEY_SIMPLEX, 0.5,
              cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::putText(img, "frame", cv::Point((W - right) / 2, H - 10), cv::FONT_HERSHEY_SIMPLEX, 0.45,
              cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  const cv::Scalar colours[] = {{200, 60, 30},  {40, 160, 40}, {30, 30, 220},
                                {160, 40, 160}, {0, 140, 200}, {90, 90, 90}};
  int k = 0;
  for (const auto& [name, pts] : series) {
    const cv::Scalar c = colours[k % 6];
    for (size_t i = 1; i < pts.size(); ++i) {
      cv::line(img, cv::Point(X(pts[i - 1].first), Y(pts[i - 1].second)),
               cv::Point(X(pts[i].first), Y(pts[i].second)), c, 2, cv::LINE_AA);
    }
    cv::putText(img, name, cv::Point(W - right + 10, top + 20 + 18 * k), cv::FONT_HERSHEY_SIMPLEX,
                0.45, c, 1, cv::LINE_AA);
    ++k;
  }
  if (!cv::imwrite(path, img)) throw RunError(path + ": cannot write image");
}

void runPipeline(const RunArgs& args) {
  const RobotModel robot = RobotModel::load(args.robot.empty() ? defaultRobotConfig() : args.robot);
  const Sequence sequence = Sequence::open(
      args.dataset,
      args.intrinsics.empty() ? std::nullopt : std::optional<std::string>(args.intrinsics));
  if (!(args.resolution_m > 0.0)) throw InputError("--resolution must be > 0");
  AtomicFolder folder(args.out, "report.json");

  FramePerceiver perceiver(FramePerceiverConfig{}, robot.adhesion());
  SurfaceMapConfig map_config;
  map_config.resolution_m = args.resolution_m;
  SurfaceMap map(map_config);
  const bool needs_poses = sequence.kind() == Sequence::Kind::kFolder;
  std::vector<TruthPlane> truth_world;
  for (const auto& f : sequence.truthFaces()) {
    if (f.face.planar) truth_world.push_back({f.id, f.face.normal_world, f.face.d});
  }

  nlohmann::json frames = nlohmann::json::array(), skipped = nlohmann::json::array();
  std::map<std::string, Series> stage;
  std::map<std::string, std::vector<std::pair<int, double>>> plot;
  std::vector<SegmentationScore> scores;
  int integrated = 0;
  std::optional<size_t> first_ok;
  const auto t_run = Clock::now();
  for (size_t i = 0; i < sequence.size(); ++i) {
    std::cerr << "\rrun: frame " << (i + 1) << "/" << sequence.size() << "  " << integrated
              << " fused, " << skipped.size() << " skipped" << std::flush;
    nlohmann::json record = {{"frame", i}};
    try {
      auto t0 = Clock::now();
      const Frame frame = sequence.frame(i);
      const double load_ms = msSince(t0);
      size_t valid = 0;
      for (const auto& p : frame.cloud_camera->points) valid += std::isfinite(p.z) && p.z > 0.0f;
      if (valid == 0) throw InputError(frame.source_file + ": no valid point (empty or all NaN)");
      t0 = Clock::now();
      const FramePerception perception = perceiver.perceive(*frame.cloud_camera);
      const double perceive_ms = msSince(t0);
      record["planes"] = perception.segmentation.planes.size();
      record["corners"] = perception.segmentation.corners.size();
      record["timing_ms"] = perception.segmentation.timing_ms;
      record["timing_ms"]["load"] = load_ms;
      record["timing_ms"]["perceive"] = perceive_ms;
      if (perception.corner_ahead) {
        const CornerLine& c = perception.segmentation.corners[*perception.corner_ahead];
        record["corner_ahead"] = {{"distance_m", c.distance_m}, {"angle_deg", c.angle_deg}};
      }
      stage["load"].add(load_ms);
      stage["segmentation"].add(perception.segmentation.timing_ms.at("total"));
      if (perception.segmentation.timing_ms.count("quality")) {
        stage["quality"].add(perception.segmentation.timing_ms.at("quality"));
      }
      plot["segmentation"].emplace_back(int(i), perception.segmentation.timing_ms.at("total"));
      if (frame.T_world_camera) {
        std::vector<double> quality(perception.segmentation.planes.size(), 0.0);
        for (size_t p = 0; p < perception.quality.size() && p < quality.size(); ++p) {
          quality[p] = perception.quality[p].adhesion;
        }
        t0 = Clock::now();
        const IntegrationStats st =
            sequence.camera().hasIntrinsics()
                ? map.integrate(*frame.cloud_camera, *frame.T_world_camera, perception.segmentation,
                                quality, sequence.camera())
                : map.integrate(*frame.cloud_camera, *frame.T_world_camera, perception.segmentation,
                                quality);
        const double integrate_ms = msSince(t0);
        record["integration"] = {{"surface_updates", st.surface_updates},
                                 {"free_cells", st.free_cells},
                                 {"new_planes", st.new_planes},
                                 {"ms", integrate_ms}};
        stage["integration"].add(integrate_ms);
        plot["integration"].emplace_back(int(i), integrate_ms);
        ++integrated;
      } else if (needs_poses) {
        throw InputError(sequence.path() + ": frame " + std::to_string(i) +
                         " has no pose in poses.csv");
      }
      if (auto labels = sequence.truthLabels(i);
          labels && !truth_world.empty() && frame.T_world_camera) {
        const auto truth = truthInCameraFrame(truth_world, *frame.T_world_camera, *labels);
        scores.push_back(scoreSegmentation(perception.segmentation, *labels, truth));
        record["accuracy"] = {{"truth_planes", scores.back().truth_regions},
                              {"correct", scores.back().correct}};
      }
      if (!first_ok) {
        first_ok = i;
        writeSegmentationImage(perception.segmentation, *frame.cloud_camera,
                               folder.file("frame_first.png"));
      }
      if (i + 1 == sequence.size() && i != *first_ok) {
        writeSegmentationImage(perception.segmentation, *frame.cloud_camera,
                               folder.file("frame_last.png"));
      }
    } catch (const InputError& e) {
      // A bad frame is counted and skipped; the run goes on with the others.
      skipped.push_back({{"frame", i}, {"reason", e.what()}});
      record["skipped"] = e.what();
    }
    frames.push_back(record);
  }
  std::cerr << "\n";
  if (!first_ok)
    throw RunError(args.dataset + ": every frame was skipped (first: " +
                   skipped[0]["reason"].get<std::string>() + ")");

  const MapStatistics ms = map.statistics();
  nlohmann::json report = {{"input",
                            {{"dataset", args.dataset},
                             {"frames", sequence.size()},
                             {"camera", sequence.camera().intrinsics_source}}},
                           {"frames",
                            {{"total", sequence.size()},
                             {"processed", sequence.size() - skipped.size()},
                             {"integrated", integrated},
                             {"skipped", skipped}}},
                           {"run_time_s", msSince(t_run) / 1000.0},
                           {"timing_ms", nlohmann::json::object()},
                           {"map",
                            {{"resolution_m", args.resolution_m},
                             {"nodes", ms.nodes},
                             {"surface_voxels", ms.surface_voxels},
                             {"free_leaves", ms.free_leaves},
                             {"memory_bytes", ms.memory_bytes},
                             {"planes", ms.live_planes}}},
                           {"per_frame", frames}};
  for (const auto& [name, series] : stage) report["timing_ms"][name] = series.summary();
  if (!scores.empty()) {
    const ScoreTotals t = addUp(scores);
    report["accuracy"] = {{"truth_planes", t.sum.truth_regions},
                          {"correct", t.sum.correct},
                          {"correct_rate", t.sum.correctRate()},
                          {"over_segmented", t.sum.over_segmented},
                          {"under_segmented", t.sum.under_segmented},
                          {"missed", t.sum.missed},
                          {"noise", t.sum.noise},
                          {"mean_normal_error_deg", t.mean_normal_error_deg},
                          {"max_normal_error_deg", t.max_normal_error_deg},
                          {"max_offset_error_within_2m_m", t.max_offset_error_m}};
  }
  if (integrated > 0) {
    map.save(folder.file("map.ot"));
    map.exportPly(folder.file("map.ply"));
    map.exportBt(folder.file("map.bt"));
    MapImageOptions image;
    image.title = sequence.name();
    writeMapImage(map, folder.file("map.png"), image);
  }
  writeTimingPlot(plot, folder.file("timing.png"));
  writeTextAtomically(folder.file("report.json"), report.dump(2) + "\n");
  folder.commit();
  std::cerr << "run: " << (sequence.size() - skipped.size()) << "/" << sequence.size()
            << " frames, " << integrated << " fused, map " << ms.surface_voxels
            << " surface voxels, " << ms.live_planes << " planes -> " << args.out
            << "/report.json\n";
}

}  // namespace

void addRunCommand(CLI::App& app) {
  auto args = std::make_shared<RunArgs>();
  CLI::App* cmd = app.add_subcommand(
      "run", "offline pipeline over a recorded sequence: perception, map, report and pictures");
  cmd->add_option("dataset", args->dataset, "sequence folder (or a single .pcd, .ply, .png frame)")
      ->required();
  cmd->add_option("--out", args->out, "output folder (report.json, map, pictures)")->required();
  cmd->add_option("--robot", args->robot, "robot configuration (default config/magnecko.yaml)");
  cmd->add_option("--intrinsics", args->intrinsics,
                  "YAML with fx, fy, cx, cy, depth_scale (for a .png)");
  cmd->add_option("--resolution", args->resolution_m, "map resolution in m (default 0.02)");
  cmd->callback([args] { runPipeline(*args); });
}

}  // namespace ferroclimb::apps

// ferroclimb map DATASET --out map.ot [--ply map.ply] [--bt map.bt] [--image map.png]
// [--resolution 0.02]: perceives every posed frame of a sequence and fuses it into a SurfaceMap.
// Frames that cannot be used (unreadable, empty, all NaN, no pose) are skipped and counted; the
// map files are written atomically at the end; a summary goes to stdout as JSON.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>

#include "commands.h"
#include "ferroclimb/core/errors.h"
#include "ferroclimb/core/robot_model.h"
#include "ferroclimb/datasets/sequence.h"
#include "ferroclimb/mapping/map_image.h"
#include "ferroclimb/mapping/surface_map.h"
#include "ferroclimb/perception/frame_perceiver.h"

namespace ferroclimb::apps {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

struct MapArgs {
  std::string dataset;
  std::string out;
  std::string ply;
  std::string bt;
  std::string image;
  std::string intrinsics;
  std::string robot;
  double resolution_m = 0.02;
  double max_range_m = 3.0;
};

double msSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

/// An output's folder must exist before minutes of work go into it.
void checkOutput(const std::string& flag, const std::string& path) {
  if (path.empty()) return;
  const fs::path parent = fs::absolute(path).parent_path();
  if (!fs::is_directory(parent))
    throw InputError(flag + " " + path + ": folder " + parent.string() + " does not exist");
  if (fs::is_directory(path)) throw InputError(flag + " " + path + ": is a folder");
}

void runMap(const MapArgs& args) {
  checkOutput("--out", args.out);
  checkOutput("--ply", args.ply);
  checkOutput("--bt", args.bt);
  checkOutput("--image", args.image);
  if (!(args.resolution_m >= 0.005 && args.resolution_m <= 0.5))
    throw InputError("--resolution: must be 0.005..0.5 m, got " +
                     std::to_string(args.resolution_m));
  if (!(args.max_range_m > 0.0))
    throw InputError("--max-range: must be positive, got " + std::to_string(args.max_range_m));
  const RobotModel robot = RobotModel::load(args.robot.empty() ? defaultRobotConfig() : args.robot);
  const Sequence sequence = Sequence::open(
      args.dataset,
      args.intrinsics.empty() ? std::nullopt : std::optional<std::string>(args.intrinsics));
  if (sequence.size() == 0) throw InputError(args.dataset + ": the sequence has no frame");
  if (sequence.kind() != Sequence::Kind::kFolder)
    throw InputError(args.dataset +
                     ": a single frame has no camera pose; a map needs a sequence folder with "
                     "poses.csv");

  SurfaceMapConfig config;
  config.resolution_m = args.resolution_m;
  config.max_range_m = args.max_range_m;
  SurfaceMap map(config);
  FramePerceiver perceiver(FramePerceiverConfig{}, robot.adhesion());
  const CameraInfo& camera = sequence.camera();

  nlohmann::json skipped = nlohmann::json::array();
  std::vector<double> perceive_ms, integrate_ms;
  int fused = 0;
  for (size_t i = 0; i < sequence.size(); ++i) {
    const auto live = std::count_if(map.planes().begin(), map.planes().end(),
                                    [](const MapPlane& p) { return p.merged_into < 0; });
    std::cerr << "\rmap: frame " << (i + 1) << "/" << sequence.size() << ", " << fused << " fused, "
              << skipped.size() << " skipped, " << live << " planes" << std::flush;
    try {
      const Frame frame = sequence.frame(i);
      if (!frame.T_world_camera)
        throw InputError(sequence.path() + ": frame " + std::to_string(i) + " has no pose");
      auto t0 = Clock::now();
      const FramePerception perception = perceiver.perceive(*frame.cloud_camera);
      perceive_ms.push_back(msSince(t0));
      std::vector<double> quality(perception.segmentation.planes.size(), 0.0);
      for (size_t p = 0; p < perception.quality.size() && p < quality.size(); ++p)
        quality[p] = std::clamp(perception.quality[p].adhesion, 0.0, 1.0);
      t0 = Clock::now();
      if (camera.hasIntrinsics() && camera.width == int(frame.cloud_camera->width) &&
          camera.height == int(frame.cloud_camera->height))
        map.integrate(*frame.cloud_camera, *frame.T_world_camera, perception.segmentation, quality,
                      camera);
      else
        map.integrate(*frame.cloud_camera, *frame.T_world_camera, perception.segmentation, quality);
      integrate_ms.push_back(msSince(t0));
      ++fused;
    } catch (const InputError& e) {
      // An unusable frame (unreadable, no valid point, no pose) is counted; the others go on.
      skipped.push_back({{"frame", i}, {"reason", e.what()}});
    }
  }
  const MapStatistics stats = map.statistics();
  std::cerr << "\rmap: " << sequence.size() << " frames, " << fused << " fused, " << skipped.size()
            << " skipped, " << stats.live_planes << " planes, " << stats.surface_voxels
            << " surface voxels\n";
  if (fused == 0)
    throw RunError(args.dataset + ": no frame could be fused (first: " +
                   skipped[0]["reason"].get<std::string>() + ")");

  map.save(args.out);
  nlohmann::json outputs = {{"map", args.out}};
  if (!args.ply.empty()) {
    map.exportPly(args.ply);
    outputs["ply"] = args.ply;
  }
  if (!args.bt.empty()) {
    map.exportBt(args.bt);
    outputs["bt"] = args.bt;
  }
  if (!args.image.empty()) {
    MapImageOptions options;
    options.title = sequence.name();
    writeMapImage(map, args.image, options);
    outputs["image"] = args.image;
  }
  nlohmann::json summary = {
      {"dataset", args.dataset},
      {"frames", sequence.size()},
      {"fused", fused},
      {"skipped", skipped},
      {"resolution_m", map.resolution()},
      {"map",
       {{"surface_voxels", stats.surface_voxels},
        {"free_leaves", stats.free_leaves},
        {"nodes", stats.nodes},
        {"memory_bytes", stats.memory_bytes},
        {"planes", stats.live_planes}}},
      {"timing_ms",
       {{"perceive_median", median(perceive_ms)}, {"integrate_median", median(integrate_ms)}}},
      {"outputs", outputs}};
  std::cout << summary.dump(2) << "\n";
}

}  // namespace

void addMapCommand(CLI::App& app) {
  auto args = std::make_shared<MapArgs>();
  CLI::App* cmd = app.add_subcommand(
      "map", "fuse a posed depth sequence into a SurfaceMap (OctoMap of steel surfaces)");
  cmd->add_option("dataset", args->dataset, "sequence folder with poses.csv")->required();
  cmd->add_option("--out", args->out, "map file (SurfaceMap format, e.g. map.ot)")->required();
  cmd->add_option("--ply", args->ply, "also the surface voxels as a PLY point cloud");
  cmd->add_option("--bt", args->bt, "also the occupancy as an OctoMap .bt (octovis)");
  cmd->add_option("--image", args->image, "also a picture of the map (PNG)");
  cmd->add_option("--resolution", args->resolution_m, "voxel size, m")->capture_default_str();
  cmd->add_option("--max-range", args->max_range_m, "depth beyond which points are not inserted, m")
      ->capture_default_str();
  cmd->add_option("--intrinsics", args->intrinsics, "intrinsics file replacing the sequence's");
  cmd->add_option("--robot", args->robot, "robot configuration (default config/magnecko.yaml)");
  cmd->callback([args] { runMap(*args); });
}

}  // namespace ferroclimb::apps

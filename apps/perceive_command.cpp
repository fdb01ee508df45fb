// ferroclimb perceive INPUT --out planes.json [--image overlay.png]: planes, corners and surface
// quality of one depth frame (.pcd organized or not, .ply, 16-bit .png with --intrinsics, or a
// frame of a sequence folder).

#include <iostream>
#include <memory>

#include "commands.h"
#include "ferroclimb/core/atomic_file.h"
#include "ferroclimb/core/errors.h"
#include "ferroclimb/datasets/sequence.h"
#include "ferroclimb/perception/segmentation_image.h"
#include "json_output.h"

namespace ferroclimb::apps {
namespace {

struct PerceiveArgs {
  std::string input;
  std::string out;
  std::string image;
  std::string intrinsics;
  std::string robot;
  int frame = 0;
  double central_fraction = 0.2;
};

void runPerceive(const PerceiveArgs& args) {
  const RobotModel robot = RobotModel::load(args.robot.empty() ? defaultRobotConfig() : args.robot);
  const Sequence sequence = Sequence::open(
      args.input,
      args.intrinsics.empty() ? std::nullopt : std::optional<std::string>(args.intrinsics));
  if (args.frame < 0 || static_cast<size_t>(args.frame) >= sequence.size()) {
    throw InputError(args.input + ": no frame " + std::to_string(args.frame) + " (it has " +
                     std::to_string(sequence.size()) + ")");
  }
  const Frame frame = sequence.frame(static_cast<size_t>(args.frame));
  size_t valid = 0;
  for (const auto& p : frame.cloud_camera->points) valid += std::isfinite(p.z);
  if (valid == 0)
    throw InputError(frame.source_file + ": the frame has no valid point (all NaN or empty)");

  FramePerceiverConfig config;
  config.central_patch_fraction = args.central_fraction;
  FramePerceiver perceiver(config, robot.adhesion());
  const FramePerception perception = perceiver.perceive(*frame.cloud_camera);

  nlohmann::json out = toJson(perception);
  out["input"] = {{"file", frame.source_file}, {"frame", args.frame}};
  writeTextAtomically(args.out, out.dump(2) + "\n");
  if (!args.image.empty())
    writeSegmentationImage(perception.segmentation, *frame.cloud_camera, args.image);
  std::cerr << "perceive: " << perception.segmentation.planes.size() << " planes, "
            << perception.segmentation.corners.size() << " corners in "
            << perception.segmentation.timing_ms.at("total") << " ms -> " << args.out << "\n";
}

}  // namespace

void addPerceiveCommand(CLI::App& app) {
  auto args = std::make_shared<PerceiveArgs>();
  CLI::App* cmd = app.add_subcommand(
      "perceive", "plane segments, corners and surface quality of one depth frame");
  cmd->add_option("input", args->input,
                  "a .pcd (organized or not), .ply, 16-bit depth .png, or a sequence folder")
      ->required();
  cmd->add_option("--out", args->out, "planes.json to write")->required();
  cmd->add_option("--image", args->image, "overlay PNG to write");
  cmd->add_option("--intrinsics", args->intrinsics,
                  "YAML with fx, fy, cx, cy, depth_scale (for a .png)");
  cmd->add_option("--frame", args->frame, "frame of a sequence (default 0)");
  cmd->add_option("--robot", args->robot, "robot configuration (default config/magnecko.yaml)");
  cmd->add_option(
      "--central-fraction", args->central_fraction,
      "image fraction of the central patch for the published surface estimate (default 0.2)");
  cmd->callback([args] { runPerceive(*args); });
}

}  // namespace ferroclimb::apps

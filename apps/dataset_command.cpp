// ferroclimb dataset generate | show: synthetic depth sequences from a scene, and a picture of any
// depth frame.

#include <stdlib.h>  // mkstemps
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <map>
#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "commands.h"
#include "ferroclimb/core/atomic_file.h"
#include "ferroclimb/core/errors.h"
#include "ferroclimb/core/robot_model.h"
#include "ferroclimb/datasets/scene.h"
#include "ferroclimb/datasets/scene_mesh.h"
#include "ferroclimb/datasets/sequence.h"
#include "ferroclimb/sim/dataset_generator.h"
#include "ferroclimb/sim/depth_camera.h"

namespace ferroclimb::apps {
namespace {

namespace fs = std::filesystem;

struct GenerateArgs {
  std::string scene;
  std::string out;
  int frames = 30;
  std::string path = "straight";
  std::uint64_t seed = 1;
  std::string robot;
  std::string camera;
  CLI::Option* frames_option = nullptr;
};

struct ShowArgs {
  std::string input;
  std::string out;
  int frame = 0;
  std::string intrinsics;
};

void runGenerate(const GenerateArgs& args) {
  const std::string scene_path = resolveScene(args.scene);
  const Scene scene = loadScene(scene_path);
  const std::string robot_path = args.robot.empty() ? defaultRobotConfig() : args.robot;
  const RobotModel robot = RobotModel::load(robot_path);
  const std::string camera_path = args.camera.empty() ? robot.cameraConfigPath() : args.camera;
  const DepthCamera camera = DepthCamera::load(camera_path);
  if (args.frames < 1)
    throw InputError("--frames: must be at least 1, got " + std::to_string(args.frames));
  const SceneMesh mesh(scene);
  // For a poses file, --frames only limits the count when it was given.
  const bool path_is_file = args.path != "straight" && args.path != "orbit";
  const int frames = path_is_file && args.frames_option->count() == 0 ? 0 : args.frames;
  const std::vector<StampedPose> poses =
      cameraPath(args.path, mesh, camera, robot.T_base_camera(), frames);

  GenerateOptions options;
  options.seed = args.seed;
  options.scene_file = fs::absolute(scene_path).lexically_normal().string();
  options.settings["path"] = args.path;
  options.settings["frames"] = std::to_string(poses.size());
  options.settings["robot_config"] = fs::absolute(robot_path).lexically_normal().string();
  options.settings["camera_config"] = fs::absolute(camera_path).lexically_normal().string();
  const GenerateReport report =
      generateSequence(mesh, camera, poses, args.out, options, &std::cerr);
  for (const auto& warning : report.warnings)
    std::cerr << "ferroclimb: warning: " << warning << "\n";
  std::cout << "wrote " << args.out << ": " << report.frames << " frames " << camera.info().width
            << "x" << camera.info().height << " of " << scene.name << ", " << std::fixed
            << std::setprecision(1) << report.mean_render_ms << " ms/frame render, "
            << 100.0 * report.mean_valid_fraction << " % of pixels with a return\n";
}

// --- show
// -----------------------------------------------------------------------------------------------------------

/// Distinct colours for face ids: hues a golden angle apart.
cv::Vec3b labelColour(int id) {
  const double hue = std::fmod(id * 137.508, 360.0);
  cv::Mat hsv(1, 1, CV_8UC3, cv::Scalar(hue / 2.0, 200 + 55 * (id % 2), 230 - 40 * ((id / 2) % 2)));
  cv::Mat bgr;
  cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
  return bgr.at<cv::Vec3b>(0, 0);
}

void drawText(cv::Mat& image, const std::string& text, cv::Point origin, double scale = 0.5,
              const cv::Scalar& colour = cv::Scalar(255, 255, 255)) {
  cv::putText(image, text, origin, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(0, 0, 0), 3,
              cv::LINE_AA);
  cv::putText(image, text, origin, cv::FONT_HERSHEY_SIMPLEX, scale, colour, 1, cv::LINE_AA);
}

/// Index into the turbo colour map; its darkest blues (below 24) are skipped, so that near points
/// stay visible against the black of no return.
uint8_t toColourIndex(double value, double lo, double hi) {
  return cv::saturate_cast<uint8_t>(24.0 + 231.0 * std::clamp((value - lo) / (hi - lo), 0.0, 1.0));
}

std::string formatMetres(double value) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(value < 10 ? 2 : 1) << value << " m";
  return s.str();
}

void runShow(const ShowArgs& args) {
  if (fs::path(args.out).extension() != ".png")
    throw InputError(args.out + ": --out must name a .png file");
  const fs::path out_folder =
      fs::path(args.out).has_parent_path() ? fs::path(args.out).parent_path() : fs::path(".");
  if (!fs::is_directory(out_folder)) {
    throw InputError(args.out + ": cannot write there: folder " + out_folder.string() +
                     " does not exist");
  }
  const std::optional<std::string> intrinsics =
      args.intrinsics.empty() ? std::nullopt : std::optional<std::string>(args.intrinsics);
  const Sequence sequence = Sequence::open(args.input, intrinsics);
  if (args.frame < 0 || static_cast<size_t>(args.frame) >= sequence.size()) {
    throw InputError(args.input + ": no frame " + std::to_string(args.frame) + " (it has " +
                     std::to_string(sequence.size()) + ")");
  }
  const Frame frame = sequence.frame(static_cast<size_t>(args.frame));
  const std::optional<std::vector<int>> labels =
      sequence.truthLabels(static_cast<size_t>(args.frame));

  // An unorganized cloud is projected into a pinhole image first: the given intrinsics, or a view
  // that holds it.
  Cloud::Ptr organized = frame.cloud_camera;
  std::string projection_note;
  if (frame.cloud_camera->height <= 1) {
    CameraInfo view = sequence.camera();
    if (view.hasIntrinsics() && (view.width <= 1 || view.height <= 1)) {
      // Intrinsics without an image size: the principal point is taken as the image centre.
      view.width = static_cast<int>(std::lround(2 * view.cx + 1));
      view.height = static_cast<int>(std::lround(2 * view.cy + 1));
    }
    if (!view.hasIntrinsics() || view.width <= 1 || view.height <= 1) {
      view = defaultIntrinsicsFor(*frame.cloud_camera);
      projection_note =
          "unorganized, projected with f=" + std::to_string(static_cast<int>(view.fx)) + " px";
    } else {
      projection_note = "unorganized, projected with the given intrinsics";
    }
    organized = projectToImage(*frame.cloud_camera, view);
  }
  const int width = static_cast<int>(organized->width),
            height = static_cast<int>(organized->height);

  std::vector<float> depths;
  depths.reserve(organized->size());
  for (const auto& p : organized->points) {
    if (std::isfinite(p.z)) depths.push_back(p.z);
  }
  double z_lo = 0.0, z_hi = 1.0;
  if (!depths.empty()) {
    // 1st to 99th percentile, so that a few stray far points do not wash the picture out.
    auto at = [&](double q) {
      const size_t k = static_cast<size_t>(q * (depths.size() - 1));
      std::nth_element(depths.begin(), depths.begin() + k, depths.end());
      return static_cast<double>(depths[k]);
    };
    z_lo = at(0.01);
    z_hi = at(0.99);
    if (z_hi - z_lo < 1e-3) z_hi = z_lo + 1e-3;
  }
  cv::Mat grey(height, width, CV_8UC1, cv::Scalar(0));
  cv::Mat valid(height, width, CV_8UC1, cv::Scalar(0));
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u) {
      const float z = organized->at(u, v).z;
      if (!std::isfinite(z)) continue;
      grey.at<uint8_t>(v, u) = toColourIndex(z, z_lo, z_hi);
      valid.at<uint8_t>(v, u) = 255;
    }
  }
  cv::Mat depth_colour;
  cv::applyColorMap(grey, depth_colour, cv::COLORMAP_TURBO);
  depth_colour.setTo(cv::Scalar(0, 0, 0), valid == 0);

  // Layout: title bar on top; depth, its colour bar, and (with truth) the labels beside.
  const int title_h = 30, bar_w = 90;
  const bool with_labels = labels && labels->size() == static_cast<size_t>(width) * height;
  const int canvas_w = width + bar_w + (with_labels ? width + 10 : 0);
  cv::Mat canvas(title_h + height, canvas_w, CV_8UC3, cv::Scalar(40, 40, 40));
  depth_colour.copyTo(canvas(cv::Rect(0, title_h, width, height)));

  // Colour bar: near at the top, far at the bottom, with the depth at five ticks.
  const int bar_x = width + 10, bar_top = title_h + 20, bar_h = std::max(40, height - 40);
  cv::Mat ramp(bar_h, 1, CV_8UC1);
  for (int r = 0; r < bar_h; ++r)
    ramp.at<uint8_t>(r, 0) = cv::saturate_cast<uint8_t>(255.0 * r / (bar_h - 1));
  cv::Mat ramp_colour;
  cv::applyColorMap(ramp, ramp_colour, cv::COLORMAP_TURBO);
  cv::resize(ramp_colour, ramp_colour, cv::Size(16, bar_h), 0, 0, cv::INTER_NEAREST);
  if (bar_top + bar_h <= canvas.rows) {
    ramp_colour.copyTo(canvas(cv::Rect(bar_x, bar_top, 16, bar_h)));
    for (int k = 0; k <= 4; ++k) {
      const int y = bar_top + k * (bar_h - 1) / 4;
      cv::line(canvas, {bar_x + 16, y}, {bar_x + 20, y}, cv::Scalar(255, 255, 255));
      drawText(canvas, formatMetres(z_lo + (z_hi - z_lo) * k / 4.0), {bar_x + 22, y + 5}, 0.4);
    }
    drawText(canvas, "depth", {bar_x, bar_top - 6}, 0.4);
  }

  if (with_labels) {
    const int x0 = width + bar_w + 10;
    cv::Mat label_image(height, width, CV_8UC3, cv::Scalar(0, 0, 0));
    std::map<int, int> pixel_count;
    for (int v = 0; v < height; ++v) {
      for (int u = 0; u < width; ++u) {
        const int id = (*labels)[static_cast<size_t>(v) * width + u];
        if (id < 0) continue;
        label_image.at<cv::Vec3b>(v, u) = labelColour(id);
        ++pixel_count[id];
      }
    }
    label_image.copyTo(canvas(cv::Rect(x0, title_h, width, height)));
    // Legend: the faces in view, largest first.
    std::vector<std::pair<int, int>> by_size(pixel_count.begin(), pixel_count.end());
    std::sort(by_size.begin(), by_size.end(), [](auto a, auto b) { return a.second > b.second; });
    std::map<int, const TruthFace*> faces;
    for (const auto& f : sequence.truthFaces()) faces[f.id] = &f;
    int y = title_h + 18;
    for (size_t k = 0; k < by_size.size() && k < 10; ++k) {
      const int id = by_size[k].first;
      std::ostringstream text;
      text << "face " << id;
      if (faces.count(id)) {
        text << ": " << faces[id]->solid_name << " #" << faces[id]->face.face
             << (faces[id]->face.planar ? " plane" : " cylinder");
      }
      text << " (" << std::fixed << std::setprecision(1)
           << 100.0 * by_size[k].second / (width * height) << " %)";
      const cv::Vec3b c = labelColour(id);
      cv::rectangle(canvas, cv::Rect(x0 + 8, y - 10, 12, 12), cv::Scalar(c[0], c[1], c[2]),
                    cv::FILLED);
      drawText(canvas, text.str(), {x0 + 26, y}, 0.42);
      y += 18;
    }
    drawText(canvas, "ground-truth faces", {x0 + 8, title_h + height - 10}, 0.45);
  }

  std::ostringstream title;
  title << sequence.name() << "  frame " << frame.index << "/" << sequence.size();
  if (frame.timestamp_s)
    title << "  t=" << std::fixed << std::setprecision(3) << *frame.timestamp_s << " s";
  title << "  " << width << "x" << height << "  " << std::fixed << std::setprecision(1)
        << 100.0 * depths.size() / (static_cast<double>(width) * height) << " % valid";
  if (!projection_note.empty()) title << "  (" << projection_note << ")";
  if (depths.empty()) title << "  NO VALID POINTS";
  // The title shrinks to fit a narrow picture.
  double title_scale = 0.55;
  int baseline = 0;
  while (title_scale > 0.3 &&
         cv::getTextSize(title.str(), cv::FONT_HERSHEY_SIMPLEX, title_scale, 1, &baseline).width >
             canvas.cols - 16) {
    title_scale -= 0.05;
  }
  drawText(canvas, title.str(), {8, 21}, title_scale);

  // The picture appears complete or not at all.
  writeFileAtomically(args.out, [&](const std::string& temporary) {
    try {
      return cv::imwrite(temporary, canvas);
    } catch (const cv::Exception&) {
      return false;
    }
  });
  std::cout << "wrote " << args.out << "\n";
}

}  // namespace

void addDatasetCommand(CLI::App& app) {
  CLI::App* dataset =
      app.add_subcommand("dataset", "synthetic depth sequences and pictures of depth frames");
  dataset->require_subcommand(1);

  auto generate_args = std::make_shared<GenerateArgs>();
  CLI::App* generate = dataset->add_subcommand(
      "generate", "render a recorded sequence (folder) from a scene with the depth camera");
  generate->add_option("--scene", generate_args->scene, "scene file or stored scene name")
      ->required();
  generate->add_option("--out", generate_args->out, "sequence folder to write")->required();
  generate_args->frames_option =
      generate->add_option("--frames", generate_args->frames, "number of frames (default 30)");
  generate->add_option("--path", generate_args->path,
                       "camera path: straight | orbit | poses.csv FILE");
  generate->add_option("--seed", generate_args->seed, "noise seed (default 1)");
  generate->add_option("--robot", generate_args->robot,
                       "robot configuration (default config/magnecko.yaml)");
  generate->add_option("--camera", generate_args->camera,
                       "camera configuration (default: the robot's)");
  generate->callback([generate_args] { runGenerate(*generate_args); });

  auto show_args = std::make_shared<ShowArgs>();
  CLI::App* show = dataset->add_subcommand(
      "show", "draw one depth frame (and its ground-truth labels) as a PNG");
  show->add_option("input", show_args->input, "sequence folder, .pcd, .ply or 16-bit depth .png")
      ->required();
  show->add_option("--out", show_args->out, "PNG to write")->required();
  show->add_option("--frame", show_args->frame, "frame index (default 0)");
  show->add_option("--intrinsics", show_args->intrinsics,
                   "YAML with fx, fy, cx, cy, depth_scale (for a .png)");
  show->callback([show_args] { runShow(*show_args); });
}

}  // namespace ferroclimb::apps

// Writing a sequence folder atomically: everything goes into DIR.partial-XXXXXX and is renamed to
// DIR at commit().

#include <pcl/console/print.h>
#include <pcl/io/pcd_io.h>
#include <stdlib.h>    // mkdtemp
#include <sys/stat.h>  // umask
#include <yaml-cpp/yaml.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "ferroclimb/core/errors.h"
#include "ferroclimb/datasets/sequence.h"
#include "sequence_internal.h"

namespace ferroclimb {
namespace {

namespace fs = std::filesystem;

/// Creates a fresh, uniquely named folder "prefix-XXXXXX" and returns its path.
std::string makeUniqueDir(const std::string& prefix) {
  std::string name = prefix + "-XXXXXX";
  std::vector<char> buffer(name.begin(), name.end());
  buffer.push_back('\0');
  if (!mkdtemp(buffer.data())) {
    throw InputError(prefix + ": cannot create a folder there (" +
                     std::string(std::strerror(errno)) + ")");
  }
  // mkdtemp makes the folder private (0700); the finished sequence should have the usual
  // permissions.
  const mode_t mask = umask(0);
  umask(mask);
  std::error_code ec;
  fs::permissions(buffer.data(), static_cast<fs::perms>(0777 & ~mask), ec);
  return std::string(buffer.data());
}

void writeText(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  out.flush();
  if (!out) throw RunError(path + ": cannot write file");
}

void emitVector(YAML::Emitter& out, const char* key, const Eigen::Vector3d& v) {
  out << YAML::Key << key << YAML::Value << YAML::Flow << YAML::BeginSeq << formatDouble(v.x())
      << formatDouble(v.y()) << formatDouble(v.z()) << YAML::EndSeq;
}

std::string cameraYaml(const CameraInfo& camera) {
  YAML::Emitter out;
  out << YAML::Comment(
      "Depth camera of this sequence: pinhole intrinsics (pixels) and range limits (m)");
  out << YAML::BeginMap;
  out << YAML::Key << "width" << YAML::Value << camera.width;
  out << YAML::Key << "height" << YAML::Value << camera.height;
  out << YAML::Key << "fx" << YAML::Value << formatDouble(camera.fx);
  out << YAML::Key << "fy" << YAML::Value << formatDouble(camera.fy);
  out << YAML::Key << "cx" << YAML::Value << formatDouble(camera.cx);
  out << YAML::Key << "cy" << YAML::Value << formatDouble(camera.cy);
  out << YAML::Key << "depth_scale" << YAML::Value << formatDouble(camera.depth_scale)
      << YAML::Comment("m per PNG unit");
  out << YAML::Key << "min_range_m" << YAML::Value << formatDouble(camera.min_range_m);
  out << YAML::Key << "max_range_m" << YAML::Value << formatDouble(camera.max_range_m);
  out << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

std::string metaYaml(const SequenceMeta& meta, size_t frame_count) {
  YAML::Emitter out;
  out << YAML::BeginMap;
  out << YAML::Key << "format" << YAML::Value << 1;
  out << YAML::Key << "source" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "type" << YAML::Value << meta.source_type;
  out << YAML::Key << "name" << YAML::Value << meta.source_name;
  if (!meta.settings.empty()) {
    out << YAML::Key << "settings" << YAML::Value << YAML::BeginMap;
    for (const auto& [key, value] : meta.settings) out << YAML::Key << key << YAML::Value << value;
    out << YAML::EndMap;
  }
  out << YAML::EndMap;
  if (!meta.scene_file.empty()) out << YAML::Key << "scene" << YAML::Value << meta.scene_file;
  out << YAML::Key << "frame_count" << YAML::Value << frame_count;
  if (meta.frame_rate_hz)
    out << YAML::Key << "frame_rate_hz" << YAML::Value << formatDouble(*meta.frame_rate_hz);
  out << YAML::Key << "units" << YAML::Value << YAML::Flow << YAML::BeginMap;
  out << YAML::Key << "length" << YAML::Value << "m" << YAML::Key << "time" << YAML::Value << "s";
  out << YAML::EndMap;
  out << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

}  // namespace

void writeTruthFaces(const std::string& path, const std::vector<TruthFace>& faces) {
  YAML::Emitter out;
  out << YAML::Comment(
      "Ground-truth faces of the scene in the world frame. Plane: n·p + d = 0, n out of the "
      "steel.\n"
      "Label images (truth/labels/) store id + 1 per pixel, 0 = no return.");
  out << YAML::BeginMap;
  out << YAML::Key << "format" << YAML::Value << 1;
  out << YAML::Key << "frame" << YAML::Value << "world";
  out << YAML::Key << "faces" << YAML::Value << YAML::BeginSeq;
  for (const auto& f : faces) {
    out << YAML::BeginMap;
    out << YAML::Key << "id" << YAML::Value << f.id;
    out << YAML::Key << "solid" << YAML::Value << f.solid_name;
    out << YAML::Key << "solid_index" << YAML::Value << f.face.solid;
    out << YAML::Key << "face" << YAML::Value << f.face.face;
    out << YAML::Key << "type" << YAML::Value << (f.face.planar ? "plane" : "cylinder");
    if (f.face.planar) {
      emitVector(out, "normal", f.face.normal_world);
      out << YAML::Key << "d" << YAML::Value << formatDouble(f.face.d);
    } else {
      emitVector(out, "axis_point", f.face.axis_point_world);
      emitVector(out, "axis", f.face.axis_world);
      out << YAML::Key << "radius_m" << YAML::Value << formatDouble(f.face.radius_m);
    }
    out << YAML::Key << "area_m2" << YAML::Value << formatDouble(f.face.area_m2);
    out << YAML::EndMap;
  }
  out << YAML::EndSeq << YAML::EndMap;
  writeText(path, std::string(out.c_str()) + "\n");
}

std::vector<TruthFace> truthFacesOf(const SceneMesh& mesh) {
  std::vector<TruthFace> out;
  const auto& faces = mesh.faces();
  for (size_t i = 0; i < faces.size(); ++i) {
    TruthFace face;
    face.id = static_cast<int>(i);
    face.face = faces[i];
    face.solid_name = mesh.scene().solids.at(static_cast<size_t>(faces[i].solid)).name;
    out.push_back(face);
  }
  return out;
}

struct SequenceWriter::Impl {
  std::string target;
  std::string partial;
  CameraInfo camera;
  SequenceMeta meta;
  Options options;
  size_t frames = 0;
  std::vector<StampedPose> poses;
  bool any_without_pose = false;
  std::optional<std::vector<TruthFace>> truth;
  bool committed = false;
};

SequenceWriter::SequenceWriter(const std::string& dir, const CameraInfo& camera,
                               const SequenceMeta& meta)
    : SequenceWriter(dir, camera, meta, Options()) {}

SequenceWriter::SequenceWriter(const std::string& dir, const CameraInfo& camera,
                               const SequenceMeta& meta, const Options& options)
    : impl_(std::make_unique<Impl>()) {
  if (camera.width <= 0 || camera.height <= 0 || !camera.hasIntrinsics()) {
    throw std::invalid_argument("SequenceWriter: the camera needs a size and intrinsics");
  }
  std::string target = dir;
  while (target.size() > 1 && target.back() == '/') target.pop_back();
  if (target.empty()) throw InputError("output folder: empty path");
  std::error_code ec;
  if (fs::exists(target, ec)) {
    if (!fs::is_directory(target))
      throw InputError(target + ": exists and is not a folder; not overwriting it");
    if (!fs::exists(fs::path(target) / "meta.yaml") && !fs::is_empty(target, ec)) {
      throw InputError(target +
                       ": exists and is not a sequence folder (no meta.yaml); not overwriting it");
    }
  }
  const fs::path parent = fs::path(target).parent_path();
  if (!parent.empty()) {
    fs::create_directories(parent, ec);
    if (ec) throw InputError(parent.string() + ": cannot create folder (" + ec.message() + ")");
  }
  impl_->target = target;
  impl_->camera = camera;
  impl_->meta = meta;
  impl_->options = options;
  impl_->partial = makeUniqueDir(target + ".partial");
  fs::create_directory(fs::path(impl_->partial) / "frames", ec);
  if (ec) throw RunError(impl_->partial + "/frames: cannot create folder (" + ec.message() + ")");
}

SequenceWriter::~SequenceWriter() {
  if (impl_ && !impl_->committed && !impl_->partial.empty()) {
    std::error_code ec;
    fs::remove_all(impl_->partial, ec);
  }
}

void SequenceWriter::setTruthFaces(const std::vector<TruthFace>& faces) { impl_->truth = faces; }

void SequenceWriter::addFrame(const Cloud& cloud_camera, const std::optional<StampedPose>& pose,
                              const std::vector<int>* face_ids) {
  if (impl_->committed) throw std::logic_error("SequenceWriter::addFrame after commit()");
  const CameraInfo& camera = impl_->camera;
  if (static_cast<int>(cloud_camera.width) != camera.width ||
      static_cast<int>(cloud_camera.height) != camera.height) {
    throw std::invalid_argument(
        "SequenceWriter::addFrame: cloud is not camera.width × camera.height");
  }
  const size_t index = impl_->frames;
  const fs::path frames_dir = fs::path(impl_->partial) / "frames";
  if (impl_->options.encoding == Options::FrameEncoding::kPcd) {
    const std::string file = (frames_dir / frameFileName(index, ".pcd")).string();
    const auto previous = pcl::console::getVerbosityLevel();
    pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
    const int status = pcl::io::savePCDFileBinaryCompressed(file, cloud_camera);
    pcl::console::setVerbosityLevel(previous);
    if (status < 0) throw RunError(file + ": cannot write PCD file");
  } else {
    const std::string file = (frames_dir / frameFileName(index, ".png")).string();
    cv::Mat depth(camera.height, camera.width, CV_16UC1, cv::Scalar(0));
    for (int v = 0; v < camera.height; ++v) {
      for (int u = 0; u < camera.width; ++u) {
        const float z = cloud_camera.at(u, v).z;
        if (!std::isfinite(z) || z <= 0) continue;
        const double units = std::round(z / camera.depth_scale);
        // Beyond 16 bits the PNG cannot say it; 0 (no return) is the honest value.
        if (units >= 1 && units <= 65535) depth.at<uint16_t>(v, u) = static_cast<uint16_t>(units);
      }
    }
    if (!cv::imwrite(file, depth)) throw RunError(file + ": cannot write PNG file");
  }
  if (face_ids) {
    if (face_ids->size() != static_cast<size_t>(camera.width) * camera.height) {
      throw std::invalid_argument("SequenceWriter::addFrame: face_ids is not width × height");
    }
    const fs::path labels_dir = fs::path(impl_->partial) / "truth" / "labels";
    std::error_code ec;
    fs::create_directories(labels_dir, ec);
    if (ec) throw RunError(labels_dir.string() + ": cannot create folder (" + ec.message() + ")");
    cv::Mat labels(camera.height, camera.width, CV_16UC1, cv::Scalar(0));
    for (int v = 0; v < camera.height; ++v) {
      for (int u = 0; u < camera.width; ++u) {
        const int id = (*face_ids)[static_cast<size_t>(v) * camera.width + u];
        if (id > 65534)
          throw std::invalid_argument("SequenceWriter::addFrame: face id above 65534");
        labels.at<uint16_t>(v, u) = static_cast<uint16_t>(id < 0 ? 0 : id + 1);
      }
    }
    const std::string file = (labels_dir / frameFileName(index, ".png")).string();
    if (!cv::imwrite(file, labels)) throw RunError(file + ": cannot write PNG file");
  }
  if (pose) {
    impl_->poses.push_back(*pose);
  } else {
    impl_->any_without_pose = true;
  }
  if (!impl_->poses.empty() && impl_->any_without_pose) {
    throw std::invalid_argument(
        "SequenceWriter::addFrame: either every frame has a pose or none has");
  }
  ++impl_->frames;
}

size_t SequenceWriter::frameCount() const { return impl_->frames; }

const std::string& SequenceWriter::currentDir() const {
  return impl_->committed ? impl_->target : impl_->partial;
}

void SequenceWriter::commit() {
  if (impl_->committed) throw std::logic_error("SequenceWriter::commit called twice");
  if (impl_->frames == 0) throw RunError(impl_->target + ": no frames to write");
  const fs::path partial(impl_->partial);
  writeText((partial / "camera.yaml").string(), cameraYaml(impl_->camera));
  if (!impl_->poses.empty()) writePosesCsv((partial / "poses.csv").string(), impl_->poses);
  if (impl_->truth) {
    std::error_code ec;
    fs::create_directories(partial / "truth", ec);
    if (ec)
      throw RunError((partial / "truth").string() + ": cannot create folder (" + ec.message() +
                     ")");
    writeTruthFaces((partial / "truth" / "planes.yaml").string(), *impl_->truth);
  }
  // meta.yaml last: a folder with meta.yaml is a complete sequence.
  writeText((partial / "meta.yaml").string(), metaYaml(impl_->meta, impl_->frames));

  const std::string& target = impl_->target;
  std::error_code ec;
  if (fs::exists(target, ec)) {
    if (!fs::is_directory(target) ||
        (!fs::exists(fs::path(target) / "meta.yaml") && !fs::is_empty(target, ec))) {
      throw RunError(target +
                     ": appeared meanwhile and is not a sequence folder; not overwriting it");
    }
    // Two renames: the old sequence moves aside (onto an empty stand-in), the new one takes its
    // name.
    const std::string old = makeUniqueDir(target + ".old");
    fs::rename(target, old, ec);
    if (ec) throw RunError(target + ": cannot replace the existing folder (" + ec.message() + ")");
    fs::rename(impl_->partial, target, ec);
    if (ec) {
      std::error_code ignored;
      fs::rename(old, target, ignored);
      throw RunError(target + ": cannot rename " + impl_->partial + " to it (" + ec.message() +
                     ")");
    }
    fs::remove_all(old, ec);
  } else {
    fs::rename(impl_->partial, target, ec);
    if (ec)
      throw RunError(target + ": cannot rename " + impl_->partial + " to it (" + ec.message() +
                     ")");
  }
  impl_->committed = true;
}

}  // namespace ferroclimb

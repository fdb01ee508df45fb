// Reading sequences: a sequence folder (meta.yaml, camera.yaml, poses.csv, frames/, truth/) or a
// single file.

#include "ferroclimb/datasets/sequence.h"

#include <yaml-cpp/yaml.h>

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <set>
#include <sstream>

#include "ferroclimb/core/errors.h"
#include "ferroclimb/core/yaml_reader.h"
#include "sequence_internal.h"

namespace ferroclimb {
namespace {

namespace fs = std::filesystem;

const char* const kPosesHeader = "t,px,py,pz,qw,qx,qy,qz";

std::string trim(const std::string& s) {
  const auto begin = s.find_first_not_of(" \t\r\n");
  if (begin == std::string::npos) return "";
  const auto end = s.find_last_not_of(" \t\r\n");
  return s.substr(begin, end - begin + 1);
}

/// A whole field as a finite number; nullopt for anything else ("1.5x", "", "nan").
std::optional<double> parseNumber(const std::string& text) {
  const std::string t = trim(text);
  if (t.empty()) return std::nullopt;
  char* end = nullptr;
  errno = 0;
  const double value = std::strtod(t.c_str(), &end);
  if (end != t.c_str() + t.size() || errno == ERANGE || !std::isfinite(value)) return std::nullopt;
  return value;
}

SequenceMeta readMeta(const std::string& path) {
  const YamlObject root = YamlObject::loadFile(path);
  SequenceMeta meta;
  meta.format = root.getInt("format");
  if (meta.format != 1) {
    root.fail("format", "unsupported format " + std::to_string(meta.format) +
                            " (this program reads format 1)");
  }
  const YamlObject source = root.getObject("source");
  meta.source_type = source.getChoice("type", {"sensor", "generator"});
  meta.source_name = source.getString("name", "");
  if (source.has("settings")) {
    const YamlObject settings = source.getObject("settings");
    for (const auto& key : settings.keys()) meta.settings[key] = settings.getString(key);
    settings.finish();
  } else {
    source.getString("settings", "");  // marks the key as known
  }
  source.finish();
  meta.scene_file = root.getString("scene", "");
  meta.frame_count = root.getInt("frame_count");
  if (meta.frame_count < 1) root.fail("frame_count", "must be at least 1");
  if (root.has("frame_rate_hz")) meta.frame_rate_hz = root.getPositive("frame_rate_hz");
  const YamlObject units = root.getObject("units");
  if (units.getString("length") != "m") units.fail("length", "must be m");
  if (units.getString("time") != "s") units.fail("time", "must be s");
  units.finish();
  root.finish();
  return meta;
}

std::vector<int> labelsFromPng(const std::string& path, const CameraInfo& camera) {
  const cv::Mat image = readDepthImage(path);
  if (image.cols != camera.width || image.rows != camera.height) {
    throw InputError(path + ": label image is " + std::to_string(image.cols) + "×" +
                     std::to_string(image.rows) + ", the camera is " +
                     std::to_string(camera.width) + "×" + std::to_string(camera.height));
  }
  std::vector<int> labels(static_cast<size_t>(image.cols) * image.rows);
  for (int v = 0; v < image.rows; ++v) {
    const uint16_t* row = image.ptr<uint16_t>(v);
    for (int u = 0; u < image.cols; ++u)
      labels[static_cast<size_t>(v) * image.cols + u] = int(row[u]) - 1;
  }
  return labels;
}

}  // namespace

std::string formatDouble(double value) {
  if (value == 0.0) return "0";  // also turns -0 into 0
  for (int digits = 6; digits <= 17; ++digits) {
    std::ostringstream text;
    text << std::setprecision(digits) << value;
    if (std::strtod(text.str().c_str(), nullptr) == value) return text.str();
  }
  std::ostringstream text;
  text << std::setprecision(17) << value;
  return text.str();
}

std::string frameFileName(size_t index, const std::string& extension) {
  std::ostringstream name;
  name << std::setw(6) << std::setfill('0') << index << extension;
  return name.str();
}

CameraInfo readCameraInfo(const std::string& path, bool require_all) {
  const YamlObject root = YamlObject::loadFile(path);
  CameraInfo info;
  if (root.has("format") && root.getInt("format") != 1) {
    root.fail("format", "unsupported format (this program reads format 1)");
  }
  root.getInt("format", 1);
  auto readSize = [&](const std::string& key) {
    if (!require_all && !root.has(key)) return root.getInt(key, 0);
    const int value = root.getInt(key);
    if (value <= 0) root.fail(key, "must be > 0, got " + std::to_string(value));
    return value;
  };
  info.width = readSize("width");
  info.height = readSize("height");
  info.fx = root.getPositive("fx");
  info.fy = root.getPositive("fy");
  info.cx = root.getDouble("cx");
  info.cy = root.getDouble("cy");
  info.depth_scale = root.getPositive("depth_scale");
  info.min_range_m = require_all ? root.getPositive("min_range_m", true)
                                 : root.getPositive("min_range_m", 0.0, true);
  info.max_range_m = require_all || root.has("max_range_m")
                         ? root.getPositive("max_range_m")
                         : root.getPositive("max_range_m", 0.0, true);
  if (info.max_range_m > 0 && info.max_range_m <= info.min_range_m) {
    root.fail("max_range_m", "must be larger than min_range_m");
  }
  if (info.width > 0 && (info.cx < -0.5 || info.cx > info.width - 0.5)) {
    root.fail("cx", "must lie inside the image (0 .. width-1)");
  }
  if (info.height > 0 && (info.cy < -0.5 || info.cy > info.height - 0.5)) {
    root.fail("cy", "must lie inside the image (0 .. height-1)");
  }
  root.finish();
  info.intrinsics_source = "file";
  return info;
}

std::vector<StampedPose> readPosesCsv(const std::string& path) {
  requireRegularFile(path);
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open file");
  std::string line;
  if (!std::getline(in, line))
    throw InputError(path + ": empty file (expected the header " + kPosesHeader + ")");
  std::string header;
  for (char c : line) {
    if (c != ' ' && c != '\t' && c != '\r') header += c;
  }
  if (header != kPosesHeader) {
    throw InputError(path + ": line 1: header must be " + std::string(kPosesHeader) + ", got '" +
                     trim(line) + "'");
  }
  std::vector<StampedPose> poses;
  int line_number = 1;
  while (std::getline(in, line)) {
    ++line_number;
    if (trim(line).empty()) continue;
    const std::string where = path + ": line " + std::to_string(line_number) + ": ";
    std::vector<std::string> fields;
    std::stringstream row(line);
    for (std::string field; std::getline(row, field, ',');) fields.push_back(field);
    if (!line.empty() && line.back() == ',') fields.push_back("");
    if (fields.size() != 8) {
      throw InputError(where + "expected 8 columns (t,px,py,pz,qw,qx,qy,qz), got " +
                       std::to_string(fields.size()));
    }
    double v[8];
    for (int k = 0; k < 8; ++k) {
      const auto value = parseNumber(fields[k]);
      if (!value)
        throw InputError(where + "column " + std::to_string(k + 1) + " is not a number: '" +
                         trim(fields[k]) + "'");
      v[k] = *value;
    }
    Eigen::Quaterniond q(v[4], v[5], v[6], v[7]);
    const double norm = q.norm();
    // A quaternion printed with few digits is slightly off unit length; anything further off is a
    // wrong file.
    if (std::abs(norm - 1.0) > 0.01) {
      std::ostringstream what;
      what << "quaternion (qw,qx,qy,qz) has length " << norm << ", expected a unit quaternion";
      throw InputError(where + what.str());
    }
    q.normalize();
    if (!poses.empty() && v[0] < poses.back().t_s) {
      throw InputError(where + "time goes backwards (" + trim(fields[0]) + " after " +
                       std::to_string(poses.back().t_s) + ")");
    }
    StampedPose pose;
    pose.t_s = v[0];
    pose.T_world_camera = Eigen::Isometry3d::Identity();
    pose.T_world_camera.linear() = q.toRotationMatrix();
    pose.T_world_camera.translation() = Eigen::Vector3d(v[1], v[2], v[3]);
    poses.push_back(pose);
  }
  if (in.bad()) throw InputError(path + ": cannot read file");
  if (poses.empty()) throw InputError(path + ": no poses after the header");
  return poses;
}

void writePosesCsv(const std::string& path, const std::vector<StampedPose>& poses) {
  std::ofstream out(path);
  if (!out) throw RunError(path + ": cannot write file");
  out << kPosesHeader << "\n";
  for (const auto& pose : poses) {
    const Eigen::Quaterniond q(pose.T_world_camera.rotation());
    const Eigen::Vector3d& p = pose.T_world_camera.translation();
    out << formatDouble(pose.t_s);
    for (double value : {p.x(), p.y(), p.z(), q.w(), q.x(), q.y(), q.z()})
      out << "," << formatDouble(value);
    out << "\n";
  }
  out.flush();
  if (!out) throw RunError(path + ": cannot write file");
}

std::vector<TruthFace> readTruthFaces(const std::string& path) {
  const YamlObject root = YamlObject::loadFile(path);
  if (root.getInt("format") != 1)
    root.fail("format", "unsupported format (this program reads format 1)");
  if (root.getString("frame") != "world") root.fail("frame", "must be world");
  std::vector<TruthFace> faces;
  std::set<int> ids;
  for (const YamlObject& item : root.getObjectList("faces")) {
    TruthFace face;
    face.id = item.getInt("id");
    if (face.id < 0 || face.id > 65534)
      item.fail("id", "must be between 0 and 65534 (labels store id + 1)");
    if (!ids.insert(face.id).second) item.fail("id", "duplicate id " + std::to_string(face.id));
    face.solid_name = item.getString("solid");
    face.face.solid = item.getInt("solid_index");
    face.face.face = item.getInt("face");
    const std::string type = item.getChoice("type", {"plane", "cylinder"});
    face.face.planar = type == "plane";
    if (face.face.planar) {
      face.face.normal_world = item.getVector3("normal");
      if (std::abs(face.face.normal_world.norm() - 1.0) > 1e-3)
        item.fail("normal", "must be a unit vector");
      face.face.d = item.getDouble("d");
    } else {
      face.face.axis_point_world = item.getVector3("axis_point");
      face.face.axis_world = item.getVector3("axis");
      if (std::abs(face.face.axis_world.norm() - 1.0) > 1e-3)
        item.fail("axis", "must be a unit vector");
      face.face.radius_m = item.getPositive("radius_m");
    }
    face.face.area_m2 = item.getPositive("area_m2", true);
    item.finish();
    faces.push_back(face);
  }
  root.finish();
  return faces;
}

// ---------------------------------------------------------------------------------------------------------------------

struct Sequence::Impl {
  Kind kind = Kind::kFolder;
  std::string path;
  CameraInfo camera;
  SequenceMeta meta;
  std::vector<std::string> frame_files;
  std::vector<StampedPose> poses;  ///< empty, or one per frame
  std::vector<TruthFace> truth_faces;
  bool has_truth = false;
  std::string labels_dir;
  Cloud::Ptr
      single_cloud;  ///< single-file inputs are read at open() to know their size and intrinsics

  Cloud::Ptr loadFrameCloud(size_t i) const {
    // A copy, so that a caller editing its frame does not change what the next frame(0) returns.
    if (single_cloud) return std::make_shared<Cloud>(*single_cloud);
    const std::string& file = frame_files[i];
    Cloud::Ptr cloud =
        lowerExtension(file) == ".png" ? readDepthPng(file, camera) : readCloudFile(file);
    if (static_cast<int>(cloud->width) != camera.width ||
        static_cast<int>(cloud->height) != camera.height) {
      throw InputError(file + ": frame is " + std::to_string(cloud->width) + "×" +
                       std::to_string(cloud->height) + ", camera.yaml says " +
                       std::to_string(camera.width) + "×" + std::to_string(camera.height));
    }
    return cloud;
  }
};

Sequence::Sequence(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Sequence::Sequence(Sequence&&) noexcept = default;
Sequence& Sequence::operator=(Sequence&&) noexcept = default;
Sequence::~Sequence() = default;

Sequence Sequence::open(const std::string& path,
                        const std::optional<std::string>& intrinsics_path) {
  auto impl = std::make_unique<Impl>();
  impl->path = path;
  std::error_code ec;
  const auto status = fs::status(path, ec);
  if (ec || !fs::exists(status)) throw InputError(path + ": no such file or folder");

  if (fs::is_directory(status)) {
    impl->kind = Kind::kFolder;
    const fs::path dir(path);
    const std::string meta_path = (dir / "meta.yaml").string();
    if (!fs::exists(meta_path)) throw InputError(path + ": not a sequence folder (no meta.yaml)");
    impl->meta = readMeta(meta_path);
    const std::string camera_path = (dir / "camera.yaml").string();
    if (!fs::exists(camera_path))
      throw InputError(camera_path + ": no such file (a sequence folder needs it)");
    impl->camera = readCameraInfo(camera_path, true);
    if (intrinsics_path) {
      // An intrinsics file replaces the pinhole model; the image size and range limits stay
      // camera.yaml's.
      CameraInfo replacement = readCameraInfo(*intrinsics_path);
      if ((replacement.width > 0 && replacement.width != impl->camera.width) ||
          (replacement.height > 0 && replacement.height != impl->camera.height)) {
        throw InputError(*intrinsics_path + ": size " + std::to_string(replacement.width) + "×" +
                         std::to_string(replacement.height) + " does not match " + camera_path +
                         " (" + std::to_string(impl->camera.width) + "×" +
                         std::to_string(impl->camera.height) + ")");
      }
      replacement.width = impl->camera.width;
      replacement.height = impl->camera.height;
      if (replacement.max_range_m <= 0) {
        replacement.min_range_m = impl->camera.min_range_m;
        replacement.max_range_m = impl->camera.max_range_m;
      }
      impl->camera = replacement;
    }

    const fs::path frames_dir = dir / "frames";
    if (!fs::is_directory(frames_dir)) throw InputError(frames_dir.string() + ": no such folder");
    std::map<size_t, std::string> by_index;
    std::string extension;
    for (const auto& entry : fs::directory_iterator(frames_dir)) {
      const std::string name = entry.path().filename().string();
      if (name.empty() || name[0] == '.') continue;
      const std::string ext = lowerExtension(name);
      const std::string stem = entry.path().stem().string();
      const bool numbered =
          stem.size() == 6 && stem.find_first_not_of("0123456789") == std::string::npos;
      if (!numbered || (ext != ".pcd" && ext != ".png")) {
        throw InputError(entry.path().string() +
                         ": unexpected file in frames/ (expected NNNNNN.pcd or NNNNNN.png)");
      }
      if (!extension.empty() && ext != extension) {
        throw InputError(entry.path().string() + ": frames/ mixes " + extension + " and " + ext +
                         " files");
      }
      extension = ext;
      by_index[std::stoul(stem)] = entry.path().string();
    }
    if (by_index.empty()) throw InputError(frames_dir.string() + ": no frames");
    for (size_t i = 0; i < by_index.size(); ++i) {
      if (!by_index.count(i)) {
        throw InputError((frames_dir / frameFileName(i, extension)).string() +
                         ": missing frame (frames/ has " + std::to_string(by_index.size()) +
                         " files)");
      }
      impl->frame_files.push_back(by_index[i]);
    }
    if (static_cast<int>(impl->frame_files.size()) != impl->meta.frame_count) {
      throw InputError(meta_path + ": frame_count is " + std::to_string(impl->meta.frame_count) +
                       " but frames/ has " + std::to_string(impl->frame_files.size()) + " frames");
    }
    const std::string poses_path = (dir / "poses.csv").string();
    if (fs::exists(poses_path)) {
      impl->poses = readPosesCsv(poses_path);
      if (impl->poses.size() != impl->frame_files.size()) {
        throw InputError(poses_path + ": has " + std::to_string(impl->poses.size()) +
                         " poses for " + std::to_string(impl->frame_files.size()) + " frames");
      }
    } else if (impl->meta.source_type == "generator") {
      throw InputError(poses_path + ": no such file (a generated sequence always has poses)");
    }
    const fs::path truth_dir = dir / "truth";
    if (fs::exists(truth_dir / "planes.yaml")) {
      impl->truth_faces = readTruthFaces((truth_dir / "planes.yaml").string());
      impl->has_truth = true;
    }
    if (fs::is_directory(truth_dir / "labels")) impl->labels_dir = (truth_dir / "labels").string();
    return Sequence(std::move(impl));
  }

  const std::string ext = lowerExtension(path);
  impl->meta.source_type = "sensor";
  impl->meta.frame_count = 1;
  if (ext == ".pcd" || ext == ".ply") {
    impl->kind = ext == ".pcd" ? Kind::kPcd : Kind::kPly;
    impl->single_cloud = readCloudFile(path);
    const Cloud& cloud = *impl->single_cloud;
    if (intrinsics_path) {
      impl->camera = readCameraInfo(*intrinsics_path);
      if (cloud.height > 1 &&
          ((impl->camera.width > 0 && impl->camera.width != int(cloud.width)) ||
           (impl->camera.height > 0 && impl->camera.height != int(cloud.height)))) {
        throw InputError(*intrinsics_path + ": size " + std::to_string(impl->camera.width) + "×" +
                         std::to_string(impl->camera.height) + " does not match " + path + " (" +
                         std::to_string(cloud.width) + "×" + std::to_string(cloud.height) + ")");
      }
    } else if (auto fitted = fitIntrinsics(cloud)) {
      impl->camera = *fitted;
    }
    if (!intrinsics_path || cloud.height > 1) {
      impl->camera.width = static_cast<int>(cloud.width);
      impl->camera.height = static_cast<int>(cloud.height);
    }
  } else if (ext == ".png") {
    impl->kind = Kind::kPng;
    if (!intrinsics_path) {
      requireRegularFile(path);
      throw InputError(path +
                       ": a depth PNG needs an intrinsics file (fx, fy, cx, cy, depth_scale)");
    }
    impl->camera = readCameraInfo(*intrinsics_path);
    impl->single_cloud = readDepthPng(path, impl->camera);
    impl->camera.width = static_cast<int>(impl->single_cloud->width);
    impl->camera.height = static_cast<int>(impl->single_cloud->height);
  } else {
    requireRegularFile(path);
    throw InputError(path + ": unknown extension '" + ext +
                     "' (expected a sequence folder, .pcd, .ply or a 16-bit depth .png)");
  }
  impl->frame_files.push_back(path);
  return Sequence(std::move(impl));
}

Sequence::Kind Sequence::kind() const { return impl_->kind; }
const std::string& Sequence::path() const { return impl_->path; }
std::string Sequence::name() const {
  fs::path p(impl_->path);
  if (p.filename().empty()) p = p.parent_path();  // "dir/"
  return p.filename().string();
}
size_t Sequence::size() const { return impl_->frame_files.size(); }
const CameraInfo& Sequence::camera() const { return impl_->camera; }
const SequenceMeta& Sequence::meta() const { return impl_->meta; }

Frame Sequence::frame(size_t i) const {
  if (i >= size()) {
    throw std::out_of_range("frame " + std::to_string(i) + " of a sequence of " +
                            std::to_string(size()));
  }
  Frame frame;
  frame.index = static_cast<int>(i);
  frame.source_file = impl_->frame_files[i];
  frame.cloud_camera = impl_->loadFrameCloud(i);
  if (!impl_->poses.empty()) {
    frame.T_world_camera = impl_->poses[i].T_world_camera;
    frame.timestamp_s = impl_->poses[i].t_s;
  } else if (impl_->meta.frame_rate_hz) {
    frame.timestamp_s = static_cast<double>(i) / *impl_->meta.frame_rate_hz;
  }
  return frame;
}

bool Sequence::hasTruth() const { return impl_->has_truth; }
const std::vector<TruthFace>& Sequence::truthFaces() const { return impl_->truth_faces; }

std::optional<std::vector<int>> Sequence::truthLabels(size_t i) const {
  if (i >= size()) {
    throw std::out_of_range("frame " + std::to_string(i) + " of a sequence of " +
                            std::to_string(size()));
  }
  if (impl_->labels_dir.empty()) return std::nullopt;
  const std::string file = (fs::path(impl_->labels_dir) / frameFileName(i, ".png")).string();
  if (!fs::exists(file)) return std::nullopt;
  return labelsFromPng(file, impl_->camera);
}

}  // namespace ferroclimb

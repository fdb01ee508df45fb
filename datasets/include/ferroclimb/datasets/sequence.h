#pragma once
// Recorded depth sequences (docs/FORMATS.md): reading every accepted input (a sequence folder, a
// single .pcd, .ply or 16-bit depth .png) as a Sequence of frames in the camera frame, and writing
// a sequence folder atomically. PCL's io and OpenCV stay behind the implementation.

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <Eigen/Geometry>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "ferroclimb/datasets/scene_mesh.h"

namespace ferroclimb {

using Cloud = pcl::PointCloud<pcl::PointXYZ>;

/// Pinhole intrinsics and range limits of a depth camera (camera.yaml). Pixel (u, v) has its centre
/// at integer coordinates; a point p_camera (optical frame: z forward, x right, y down) projects to
/// u = fx·x/z + cx, v = fy·y/z + cy.
struct CameraInfo {
  /// Image size in pixels. An unorganized cloud read without intrinsics has width = its number of
  /// points and height = 1; with an intrinsics file that gives no size, both are 0.
  int width = 0;
  int height = 0;
  double fx = 0.0, fy = 0.0, cx = 0.0, cy = 0.0;  ///< pixels; fx = 0 when unknown
  double depth_scale = 0.001;  ///< metres per 16-bit PNG unit (RealSense convention: 0.001 = mm)
  double min_range_m = 0.0;    ///< 0 when unknown
  double max_range_m = 0.0;    ///< 0 when unknown
  /// Where the intrinsics came from: "file" (camera.yaml or an intrinsics file), "fitted" (least
  /// squares on an organized cloud's pixel grid), "none".
  std::string intrinsics_source = "none";

  bool hasIntrinsics() const { return fx > 0.0 && fy > 0.0; }
  bool organized() const { return height > 1; }
};

/// A camera pose in the world at a time, as one row of poses.csv.
struct StampedPose {
  double t_s = 0.0;
  Eigen::Isometry3d T_world_camera = Eigen::Isometry3d::Identity();
};

/// One depth frame: a cloud in the camera frame (organized: width × height, NaN where there is no
/// return).
struct Frame {
  int index = 0;
  std::optional<double> timestamp_s;
  std::optional<Eigen::Isometry3d> T_world_camera;
  Cloud::Ptr cloud_camera;
  std::string source_file;  ///< the file the cloud was read from
};

/// A ground-truth surface of a synthetic sequence (truth/planes.yaml): a face of the scene, in the
/// world frame, with the id used in the label images.
struct TruthFace {
  int id = -1;
  std::string solid_name;
  SceneFace face;
};

/// What meta.yaml says about a sequence.
struct SequenceMeta {
  int format = 1;
  std::string source_type = "sensor";  ///< "sensor" | "generator"
  std::string source_name;  ///< e.g. "Intel RealSense D435" or "ferroclimb dataset generate"
  std::map<std::string, std::string> settings;  ///< generator or sensor settings, free-form
  std::string scene_file;  ///< synthetic sequences: the scene they were rendered from
  int frame_count = 0;
  std::optional<double> frame_rate_hz;
};

/// A sequence of depth frames from any accepted input. Opening validates the structure (meta.yaml,
/// camera.yaml, poses.csv, the frame files present); each frame's cloud is read when asked for.
/// Every problem is an InputError naming the file and what is wrong.
class Sequence {
 public:
  enum class Kind { kFolder, kPcd, kPly, kPng };

  /// `path` is a sequence folder, a .pcd, a .ply or a 16-bit depth .png. A .png needs
  /// `intrinsics_path`, a YAML file with fx, fy, cx, cy, depth_scale (width and height optional and
  /// checked against the image). For a .pcd or .ply an intrinsics file, if given, replaces the
  /// intrinsics fitted to an organized cloud.
  static Sequence open(const std::string& path,
                       const std::optional<std::string>& intrinsics_path = std::nullopt);

  Sequence(Sequence&&) noexcept;
  Sequence& operator=(Sequence&&) noexcept;
  ~Sequence();

  Kind kind() const;
  const std::string& path() const;
  /// A name for titles: the folder's or the file's name.
  std::string name() const;
  size_t size() const;
  const CameraInfo& camera() const;
  const SequenceMeta& meta() const;

  /// Frame i (0 <= i < size()), read from its file now. Throws InputError on a bad file,
  /// std::out_of_range on a bad index.
  Frame frame(size_t i) const;

  /// True if the sequence carries truth/planes.yaml.
  bool hasTruth() const;
  /// The ground-truth faces in the world frame; empty without truth.
  const std::vector<TruthFace>& truthFaces() const;
  /// The face id of each pixel of frame i (row-major, -1 = no return), if truth/labels has that
  /// frame.
  std::optional<std::vector<int>> truthLabels(size_t i) const;

 private:
  struct Impl;
  explicit Sequence(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

/// Reads an intrinsics file or camera.yaml: fx, fy, cx, cy, depth_scale required; width, height,
/// min_range_m, max_range_m optional unless `require_all` (camera.yaml of a sequence folder).
CameraInfo readCameraInfo(const std::string& path, bool require_all = false);
/// Reads poses.csv (header t,px,py,pz,qw,qx,qy,qz; one row per frame). Quaternions within 1 % of
/// unit length are normalised; others are an error, as are non-numbers, a wrong column count and
/// times that go backwards.
std::vector<StampedPose> readPosesCsv(const std::string& path);
/// Writes poses.csv (to `path` directly; callers that need atomicity write into a temporary
/// folder).
void writePosesCsv(const std::string& path, const std::vector<StampedPose>& poses);

/// Reads one .pcd or .ply file into a cloud of x, y, z (any point type with float x, y, z fields).
/// Throws InputError on a missing, truncated or corrupt file.
Cloud::Ptr readCloudFile(const std::string& path);
/// Reads a 16-bit depth PNG and back-projects it with `camera` (0 = no return → NaN). Throws
/// InputError if the image is unreadable, not 16-bit single-channel, or its size contradicts the
/// camera's width/height.
Cloud::Ptr readDepthPng(const std::string& path, const CameraInfo& camera);

/// Fits pinhole intrinsics to an organized cloud in the camera frame by least squares on its pixel
/// grid (u = fx·x/z + cx, v = fy·y/z + cy). Returns nullopt if the cloud is unorganized, has too
/// few valid points, or does not follow a pinhole projection (residual above half a pixel).
std::optional<CameraInfo> fitIntrinsics(const Cloud& cloud_camera);
/// A pinhole camera of width × height whose view holds (almost) every point of an unorganized cloud
/// in front of the camera (z > 0), principal point at the centre, square pixels.
CameraInfo defaultIntrinsicsFor(const Cloud& cloud_camera, int width = 640, int height = 480);
/// Projects a cloud (camera frame) into an organized width × height cloud with `camera`'s
/// intrinsics, keeping the nearest point per pixel; pixels without a point are NaN.
Cloud::Ptr projectToImage(const Cloud& cloud_camera, const CameraInfo& camera);

/// Writes a sequence folder: everything goes into DIR.partial-XXXXXX beside DIR, which becomes DIR
/// only at commit(); destroying the writer without commit() removes the partial folder, so a failed
/// run leaves nothing half-written. An existing DIR is replaced at commit() only if it is a
/// sequence folder (has meta.yaml) or empty.
class SequenceWriter {
 public:
  struct Options {
    /// Frames as organized binary-compressed PCD (lossless) or as 16-bit depth PNG (quantised to
    /// depth_scale).
    enum class FrameEncoding { kPcd, kDepthPng };
    FrameEncoding encoding = FrameEncoding::kPcd;
  };

  /// Throws InputError if DIR cannot be written or exists and is not a sequence folder.
  SequenceWriter(const std::string& dir, const CameraInfo& camera, const SequenceMeta& meta);
  SequenceWriter(const std::string& dir, const CameraInfo& camera, const SequenceMeta& meta,
                 const Options& options);
  ~SequenceWriter();
  SequenceWriter(const SequenceWriter&) = delete;
  SequenceWriter& operator=(const SequenceWriter&) = delete;

  /// Ground-truth faces for truth/planes.yaml (ids are the label values minus one).
  void setTruthFaces(const std::vector<TruthFace>& faces);
  /// Appends a frame: an organized camera.width × camera.height cloud in the camera frame;
  /// optionally its pose and per-pixel face ids (row-major, -1 = no return) for truth/labels.
  void addFrame(const Cloud& cloud_camera, const std::optional<StampedPose>& pose,
                const std::vector<int>* face_ids = nullptr);
  size_t frameCount() const;
  /// Writes meta.yaml (with the frame count), camera.yaml, poses.csv and truth/planes.yaml, then
  /// renames the partial folder to DIR. Throws RunError if the files cannot be written.
  void commit();
  /// The folder being written (DIR.partial-XXXXXX) before commit(), DIR after.
  const std::string& currentDir() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Truth faces of a scene mesh, with ids matching SceneMesh::faceId and the scene's solid names.
std::vector<TruthFace> truthFacesOf(const SceneMesh& mesh);

}  // namespace ferroclimb

#pragma once
// SurfaceMap: the map of steel surfaces the foothold planner stands on. An OctoMap occupancy octree
// (2 cm voxels by default) whose nodes also carry, for surface voxels, the surface normal in the
// world frame, the map plane id, the adhesion quality (0..1) and an observation count. It is built
// either by fusing posed depth frames with their plane segmentation (integrate()) or directly from
// a scene's true surfaces (fromScene()); both answer the same queries.
//
// Design (docs/MAPPING.md has the long form):
// - Node type. A custom OctoMap node (an OcTreeNode subclass, like OctoMap's ColorOcTree) holds the
//   occupancy log-odds and the attributes: unit normal (3 floats), quality (float), map plane id
//   (int32), observations (uint32), the support of its plane hypothesis (uint16) and the mean
//   observed surface point inside the voxel (3 × int8, resolution/254 steps). 48 bytes per node.
//   Surface voxels are the occupied leaves; free space is pruned into large leaves. OctoMap stays
//   behind the implementation (pimpl): users of this header compile no octomap headers.
// - Integration (integrate()). Points within max_range_m are snapped along their pixel ray onto the
//   plane of their segment (the plane, fitted to thousands of pixels, is far more accurate than one
//   pixel), transformed to the world and aggregated per voxel first: one update per voxel and
//   frame, with the plane id of the majority of its points and that plane's normal (or a local
//   fit of the voxel's points when no plane claims it). Free space is carved projectively, not by
//   ray casting: octree cells, coarse to fine (carve_max_cell_m down to carve_min_cell_m), are
//   tested against min/max pyramids of the frame's depth image; a cell whose farthest corner lies
//   in front of every depth in its image footprint (minus carve_margin_m) is free as a whole and is
//   updated as one node; a cell entirely behind the surfaces is skipped; others are split. Hits
//   and free cells are applied in one Morton-ordered descent of the tree with inner occupancy kept
//   on the way up (no per-voxel root-to-leaf walk, no updateInnerOccupancy() pass).
// - Plane ids. A frame's plane gets the map id of the map plane its voxels already carry (a vote
//   over a sample of them) if the two planes agree in the world frame (normals within
//   plane_normal_tolerance_deg, the frame plane's centroid within plane_offset_tolerance_m of the
//   map plane); otherwise that of a map plane that agrees and lies within plane_gap_m of it;
//   otherwise a new id. A frame plane overlapping two agreeing map planes merges them (the
//   younger id is relabelled to the older and recorded as merged). Ids are never reused. Maps
//   built from a scene use the scene's global face ids (SceneMesh::faceId).

#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "ferroclimb/core/robot_model.h"
#include "ferroclimb/datasets/scene_mesh.h"
#include "ferroclimb/datasets/sequence.h"
#include "ferroclimb/perception/planes.h"

namespace ferroclimb {

namespace mapping_detail {
struct MapState;  // the octree and the plane table (mapping/src)
}

/// How queries treat space no frame has observed.
enum class UnknownSpace { kOccupied, kFree };

struct SurfaceMapConfig {
  double resolution_m = 0.02;
  // Occupancy model (OctoMap's defaults): probabilities per hit / miss, threshold, clamping.
  double prob_hit = 0.7;
  double prob_miss = 0.4;
  double occupancy_threshold = 0.5;
  double clamp_min = 0.1192;
  double clamp_max = 0.971;
  /// Points deeper than this (camera z) are not inserted (depth noise grows with z²: at 3 m a
  /// D435 scatters ±3 cm, more than a voxel); their rays still carve free space up to it.
  double max_range_m = 3.0;
  /// The same for points on no plane: they keep the sensor's noise (σ ≈ 1.5 cm at 2 m for a
  /// D435), where points on a plane are snapped onto it.
  double max_range_unlabelled_m = 2.0;
  /// Pixels aggregated per frame (organized frames with intrinsics): 0 samples each 16 × 16 tile
  /// every s-th pixel, s = 1..4 from the tile's depth, so that samples lie at most a quarter voxel
  /// apart on a surface facing the camera (near surfaces have far more pixels than voxels); n ≥ 1
  /// takes every n-th pixel in u and v. Free-space carving always uses every pixel.
  int pixel_stride = 0;
  /// A voxel with fewer points in a frame is not inserted (flying pixels at depth edges).
  int min_points_per_voxel = 2;
  /// Snap plane-labelled points onto their plane along the pixel ray before voxelising.
  bool snap_to_planes = true;
  /// A labelled pixel farther from its plane (along its ray) than label_tolerance_m +
  /// label_tolerance_per_m2 · z² (about 3 σ of a D435 plus 5 mm) is treated as on no plane.
  double label_tolerance_m = 0.005;
  double label_tolerance_per_m2 = 0.012;
  /// A voxel takes the plane of the majority of its points when they are at least this fraction.
  double min_plane_fraction = 0.5;
  /// Voxels no plane claims get their normal from a local fit when they hold this many points.
  int min_points_for_local_normal = 6;
  /// Quality of voxels no plane claims (perception rates planes only).
  double unlabelled_quality = 0.0;
  // Free-space carving (organized frames with known intrinsics).
  bool carve_free_space = true;
  double carve_margin_m = 0.01;    ///< a cell is free only this far in front of the surface
  double carve_min_cell_m = 0.04;  ///< finest free cell (rounded to a power-of-two voxel count)
  /// Beyond this depth the finest free cell grows in proportion to depth (at 3 m: 3 × 4 cm), as
  /// the sensor's depth noise does faster; 0 keeps carve_min_cell_m at every depth.
  double carve_fine_depth_m = 1.0;
  double carve_max_cell_m = 0.64;  ///< coarsest cell tested first
  // Plane association (world frame).
  double plane_normal_tolerance_deg = 5.0;
  double plane_offset_tolerance_m = 0.03;
  double plane_gap_m = 0.10;
  /// Policy of segmentFree / boxFree / occupancy queries when not given per call.
  UnknownSpace unknown_space = UnknownSpace::kOccupied;
};

/// A map-level plane: a surface seen in one or more frames (or a face of a scene).
struct MapPlane {
  int id = -1;
  Eigen::Vector3d n_world = Eigen::Vector3d::UnitZ();  ///< out of the steel
  double d = 0.0;                                      ///< n·p + d = 0 (world)
  Eigen::Vector3d centroid_world = Eigen::Vector3d::Zero();
  bool planar = true;    ///< false for a scene's cylinder sides
  int frames = 0;        ///< frames that observed it (scene maps: 0)
  int merged_into = -1;  ///< id it was merged into, -1 while it is live
};

/// One surface voxel as queries return it.
struct SurfaceVoxel {
  Eigen::Vector3d center_world = Eigen::Vector3d::Zero();
  /// Mean observed surface point inside the voxel (on the surface, unlike the centre).
  Eigen::Vector3d surface_point_world = Eigen::Vector3d::Zero();
  Eigen::Vector3d n_world = Eigen::Vector3d::Zero();  ///< unit; zero if no normal is known
  double quality = 0.0;                               ///< adhesion quality 0..1
  int plane_id = -1;
  uint32_t observations = 0;
  double occupancy = 0.0;  ///< probability

  bool hasNormal() const { return n_world.squaredNorm() > 0.25; }
};

/// A planar surface patch in the world frame: one connected component of a map plane's voxels.
struct SurfacePatch {
  int plane_id = -1;
  Eigen::Vector3d n_world = Eigen::Vector3d::UnitZ();  ///< fitted to the voxels, out of the steel
  double d = 0.0;
  Eigen::Vector3d centroid_world = Eigen::Vector3d::Zero();
  /// Outer boundary on the plane, counter-clockwise seen from the free side (against n_world).
  std::vector<Eigen::Vector3d> boundary_world;
  std::vector<std::vector<Eigen::Vector3d>> holes_world;  ///< clockwise seen from the free side
  double area_m2 = 0.0;                                   ///< area inside the boundary minus holes
  int voxels = 0;
  double mean_quality = 0.0;
  double min_quality = 0.0;
  double rms_m = 0.0;  ///< RMS distance of the voxels' surface points to the fitted plane
  /// A planar facet of a curved surface (PatchExtractionOptions::flatness_tolerance_m); the
  /// facets of one map plane share its plane_id.
  bool facet = false;
};

struct PatchExtractionOptions {
  int min_voxels = 20;  ///< smaller components are left out
  /// Boundary simplification tolerance (Douglas–Peucker), in voxels.
  double simplify_voxels = 0.5;
  /// Curved surfaces — a scene's cylinder sides, or a map plane whose voxels lie off their fitted
  /// plane by an RMS above half of this — are split into planar facets: connected sets of voxels
  /// within this distance of the facet's fitted plane, with normals within facet_max_angle_deg of
  /// its normal. An arc of chord w on a radius R bows by w²/8R, so within ±1 cm a facet is at
  /// most 4·√(R · 1 cm) wide (0.8 m on R = 4 m).
  double flatness_tolerance_m = 0.01;
  double facet_max_angle_deg = 20.0;
};

/// What one integrate() call did.
struct IntegrationStats {
  int points = 0;           ///< pixels or points in the cloud
  int valid_points = 0;     ///< finite, in front of the camera
  int inserted_points = 0;  ///< within max_range_m, counted in a voxel
  int surface_updates = 0;  ///< voxels updated as hit
  int free_cells = 0;       ///< free cells updated (any size)
  int frame_planes = 0;
  int new_planes = 0;
  int merged_planes = 0;
  bool carved = false;  ///< free space was carved (organized frame with intrinsics)
  double aggregate_ms = 0.0, associate_ms = 0.0, carve_ms = 0.0, update_ms = 0.0, total_ms = 0.0;
};

struct MapStatistics {
  size_t nodes = 0;
  size_t surface_voxels = 0;
  size_t free_leaves = 0;
  size_t memory_bytes = 0;
  size_t live_planes = 0;
  int frames = 0;
  Eigen::AlignedBox3d surface_bounds_world;  ///< empty if no surface voxel
};

class SurfaceMap {
 public:
  explicit SurfaceMap(const SurfaceMapConfig& config = {});
  ~SurfaceMap();
  SurfaceMap(SurfaceMap&&) noexcept;
  SurfaceMap& operator=(SurfaceMap&&) noexcept;

  /// A map of the scene's true surfaces: every face not covered by another solid, sampled at half
  /// the resolution, with its exact normal, plane id = SceneMesh::faceId, quality = the lowest
  /// adhesion factor (material and condition patches) under a magnet pad of
  /// `adhesion.pad_radius_m` anywhere in the voxel (docs/MAPPING.md); free space = every cell of
  /// the scene's bounds (grown by `free_margin_m`) that lies outside all solids (solids' interiors
  /// stay unknown, as for a sensor).
  static SurfaceMap fromScene(const SceneMesh& mesh, const AdhesionModel& adhesion,
                              double resolution_m = 0.02, double free_margin_m = 0.5);
  static SurfaceMap fromScene(const SceneMesh& mesh, const AdhesionModel& adhesion,
                              const SurfaceMapConfig& config, double free_margin_m = 0.5);

  /// Fuses one posed frame. `cloud_camera` is the cloud `seg` was computed from (organized: one
  /// label per pixel; unorganized: one per point, no free-space carving), `plane_quality[i]` the
  /// quality of seg.planes[i] (missing entries count as 0). Without `camera`, pinhole intrinsics
  /// are fitted to the first organized frame of each size and reused while they still fit. Throws
  /// std::invalid_argument if labels or qualities do not match the cloud and its planes.
  IntegrationStats integrate(const Cloud& cloud_camera, const Eigen::Isometry3d& T_world_camera,
                             const PlaneSegmentation& seg,
                             const std::vector<double>& plane_quality);
  IntegrationStats integrate(const Cloud& cloud_camera, const Eigen::Isometry3d& T_world_camera,
                             const PlaneSegmentation& seg, const std::vector<double>& plane_quality,
                             const CameraInfo& camera);

  /// The robot's own volume: nothing of the structure can be where the robot is. Every voxel
  /// that overlaps the oriented box (centre and axes T_world_box, full extents size_m; as
  /// boxFree() tests) is set free (its occupancy at the clamping minimum, any surface in it
  /// forgotten). Returns the number of voxels set.
  int markFree(const Eigen::Isometry3d& T_world_box, const Eigen::Vector3d& size_m);

  /// Surface known from contact rather than from a frame: the plane through `feet_world` (the
  /// pads the robot stands on; normal n_world, out of the steel), inside the convex hull of the
  /// feet grown by margin_m, inserted as surface voxels of adhesion quality `quality` where no
  /// frame has seen anything, on the map plane that agrees with it (as frames associate; else a
  /// new plane); unknown space above it up to free_height_m is set free (the robot stands over
  /// it). Feet farther than plane_offset_tolerance_m from one plane (a corner stance) insert
  /// nothing. Returns the surface voxels inserted.
  int integrateSupport(const std::vector<Eigen::Vector3d>& feet_world,
                       const Eigen::Vector3d& n_world, double quality, double margin_m,
                       double free_height_m);

  // --- queries (const, thread-safe among themselves) ---

  /// Surface voxels whose centre lies in `region_world` with quality >= min_quality, appended to
  /// `out` (cleared first). The planner's foothold candidates.
  void surfaceVoxels(const Eigen::AlignedBox3d& region_world, std::vector<SurfaceVoxel>& out,
                     double min_quality = 0.0) const;
  std::vector<SurfaceVoxel> surfaceVoxels(const Eigen::AlignedBox3d& region_world,
                                          double min_quality = 0.0) const;
  /// The surface voxel nearest to `p_world` (by voxel centre) within `radius_m`, if any.
  std::optional<SurfaceVoxel> nearestSurface(const Eigen::Vector3d& p_world, double radius_m) const;
  /// Surface voxel containing `p_world`, if it is one.
  std::optional<SurfaceVoxel> surfaceAt(const Eigen::Vector3d& p_world) const;

  enum class Occupancy { kFree, kOccupied, kUnknown };
  Occupancy occupancy(const Eigen::Vector3d& p_world) const;
  /// True if no voxel the segment a-b passes through (both ends included) is occupied, nor
  /// unknown under the kOccupied policy.
  bool segmentFree(const Eigen::Vector3d& a_world, const Eigen::Vector3d& b_world) const;
  bool segmentFree(const Eigen::Vector3d& a_world, const Eigen::Vector3d& b_world,
                   UnknownSpace unknown) const;
  /// True if the oriented box (centre and axes T_world_box, full extents size_m) overlaps no
  /// occupied voxel (nor unknown space under the kOccupied policy).
  bool boxFree(const Eigen::Isometry3d& T_world_box, const Eigen::Vector3d& size_m) const;
  bool boxFree(const Eigen::Isometry3d& T_world_box, const Eigen::Vector3d& size_m,
               UnknownSpace unknown) const;

  /// Planar patches (one per connected component of each live planar map plane, and the planar
  /// facets of curved ones), boundaries from the outline of its voxels on the fitted plane.
  std::vector<SurfacePatch> extractPatches(const PatchExtractionOptions& options = {}) const;

  /// Every map plane ever created, by id (merged ones say where they went).
  const std::vector<MapPlane>& planes() const;
  /// The live id a (possibly merged) plane id now goes by; -1 for -1.
  int resolvePlaneId(int plane_id) const;

  const SurfaceMapConfig& config() const;
  double resolution() const;
  MapStatistics statistics() const;
  /// Every surface voxel (for export, drawing and evaluation).
  std::vector<SurfaceVoxel> allSurfaceVoxels() const;
  /// Camera positions of the integrated frames, in order (empty for scene maps).
  const std::vector<Eigen::Isometry3d>& trajectory() const;

  // --- files ---

  /// Writes the map with every attribute (docs/MAPPING.md: binary, versioned, checksummed),
  /// atomically. Throws RunError if the file cannot be written.
  void save(const std::string& path) const;
  /// Reads a map written by save(). Throws InputError naming the file if it is missing, not a map,
  /// of an unknown version, truncated or corrupt.
  static SurfaceMap load(const std::string& path);
  /// Plain OctoMap occupancy tree (.bt) for octovis and other OctoMap tools, atomically.
  void exportBt(const std::string& path) const;
  /// Surface voxels as a binary PLY point cloud: position (surface point), normal, quality as
  /// colour (red 0 → green 1), quality, plane id and observations as extra properties.
  void exportPly(const std::string& path) const;

 private:
  std::unique_ptr<mapping_detail::MapState> impl_;
};

}  // namespace ferroclimb

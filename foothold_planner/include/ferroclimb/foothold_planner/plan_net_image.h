#pragma once
// PlanNet: the layout of the plan pictures' unfolded net. The surfaces a plan uses (the map planes
// of its footholds, of its rejected candidates and of its goal), taken from the map's planar
// patches (SurfaceMap::extractPatches, so perceived maps work as well as true-surface ones), are
// laid flat like the net of a box: the start's surface in its own frame, each other surface
// rotated about the corner line it shares with its parent in a spanning tree of the patches'
// adjacency (boundaries within a few voxels, normals apart by more than 20°) until it lies in the
// root's plane. Concave and convex corners unfold alike (the rotation that takes the child's normal
// onto the parent's, about their common line). Net coordinates are metres in the root plane,
// travel direction up. When a surface the plan uses is curved (a cylinder side), has no patch, or
// is not connected to the others, the layout falls back to an orthographic view looking against
// the mean normal of the footholds, and says why.

#include <Eigen/Geometry>
#include <optional>
#include <string>
#include <vector>

#include "ferroclimb/foothold_planner/foothold_planner.h"

namespace ferroclimb {

/// One surface of the net: a map plane laid flat.
struct NetFace {
  int plane_id = -1;
  int parent_plane_id = -1;  ///< the face it is unfolded from, -1 for the root
  Eigen::Vector3d n_world = Eigen::Vector3d::UnitZ();  ///< out of the steel
  double d = 0.0;                                      ///< n·p + d = 0
  /// The unfolding: a rigid motion of the world taking this face's plane into the root's plane.
  Eigen::Isometry3d T_root_face = Eigen::Isometry3d::Identity();
  /// The corner line shared with the parent (point and unit direction, world), and whether the
  /// corner is convex (the parent lies behind this face) or concave.
  Eigen::Vector3d line_point_world = Eigen::Vector3d::Zero();
  Eigen::Vector3d line_dir_world = Eigen::Vector3d::UnitX();
  bool convex = false;
  /// Part of the corner line both faces border: line_point_world + t · line_dir_world.
  double line_t0 = 0.0, line_t1 = 0.0;
  /// Outer boundaries of the plane's patches (world, on the plane).
  std::vector<std::vector<Eigen::Vector3d>> outlines_world;
};

class PlanNet {
 public:
  PlanNet(const SurfaceMap& map, const PlanRequest& request, const PlanResult& result);

  /// False when the picture falls back to the orthographic view (fallbackReason() says why).
  bool unfolded() const { return unfolded_; }
  const std::string& fallbackReason() const { return fallback_reason_; }
  /// Faces in unfolding order (the root first); empty in the fallback.
  const std::vector<NetFace>& faces() const { return faces_; }
  const NetFace* face(int plane_id) const;

  /// Net coordinates (m) of a world point taken as part of the face of `plane_id` (projected onto
  /// that face's plane first); nullopt if that plane is not in the net. In the fallback, the
  /// orthographic projection for any plane id.
  std::optional<Eigen::Vector2d> toNet(const Eigen::Vector3d& p_world, int plane_id) const;
  /// Net coordinates of a world point on (or above) the face nearest to it; `n_world`, if given,
  /// prefers faces with a similar normal (for the body, whose z axis is the surface normal).
  Eigen::Vector2d toNet(const Eigen::Vector3d& p_world,
                        const Eigen::Vector3d* n_world = nullptr) const;
  /// The face nearest to a world point (its plane id), -1 in the fallback.
  int nearestFace(const Eigen::Vector3d& p_world, const Eigen::Vector3d* n_world = nullptr) const;
  /// Distance (m) from a world point to the region of a face: off the plane and outside its
  /// outlines.
  double distanceToFace(const Eigen::Vector3d& p_world, int plane_id) const;

  /// Net coordinates of a foothold: on its surface's face if that is in the net, else the nearest.
  Eigen::Vector2d toNet(const Foothold& f) const;

  /// The image axes in the root plane (world): net x = right · p, net y = up · p of the unfolded
  /// point; right × up = the root normal (seen from the free side).
  const Eigen::Vector3d& right() const { return right_; }
  const Eigen::Vector3d& up() const { return up_; }

 private:
  struct FaceGeometry {
    Eigen::Vector3d u, v;  // basis of the plane
    std::vector<std::vector<Eigen::Vector2d>> polygons;
  };
  void fallBack(const std::string& reason, const PlanRequest& request, const PlanResult& result);
  Eigen::Vector2d project(const Eigen::Vector3d& p_unfolded) const;

  bool unfolded_ = false;
  std::string fallback_reason_;
  std::vector<NetFace> faces_;
  std::vector<FaceGeometry> geometry_;  // per face
  Eigen::Vector3d right_ = Eigen::Vector3d::UnitX();
  Eigen::Vector3d up_ = Eigen::Vector3d::UnitY();
  const SurfaceMap* map_ = nullptr;
};

}  // namespace ferroclimb

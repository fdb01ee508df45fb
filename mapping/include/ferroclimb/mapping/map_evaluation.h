#pragma once
// How well a set of surface voxels matches a scene's true surfaces: coverage of the true surface
// the camera saw, precision of the voxels, and the error of their normals. Used by the mapping
// benchmark (our map beside a plain OctoMap) and by tests.

#include <Eigen/Core>
#include <vector>

#include "ferroclimb/datasets/scene_mesh.h"
#include "ferroclimb/mapping/surface_map.h"

namespace ferroclimb {

struct SurfaceAccuracy {
  size_t voxels = 0;        ///< surface voxels evaluated
  size_t truth_voxels = 0;  ///< voxels holding an observed true surface point
  /// Fraction of truth voxels with a surface voxel within one voxel (26-neighbourhood).
  double coverage = 0.0;
  /// Fraction of surface voxels whose centre lies within one resolution of the true surface.
  double precision = 0.0;
  size_t normals = 0;  ///< voxels with a normal, within tolerance of the surface
  /// Angle between each voxel's normal and the true normal at the closest surface point. With
  /// `oriented` false the sign is ignored (for normals estimated without a viewpoint).
  double normal_error_median_deg = 0.0;
  double normal_error_mean_deg = 0.0;
  double normal_error_p95_deg = 0.0;
  /// Oriented evaluation only: fraction of normals pointing into the steel.
  double wrong_side_fraction = 0.0;
};

/// `observed_truth_world`: noise-free points of the true surface that the frames saw (for
/// coverage); may be empty (coverage 0).
SurfaceAccuracy evaluateSurfaceAccuracy(const std::vector<SurfaceVoxel>& voxels, double resolution,
                                        const SceneMesh& mesh,
                                        const std::vector<Eigen::Vector3d>& observed_truth_world,
                                        bool oriented = true);

}  // namespace ferroclimb

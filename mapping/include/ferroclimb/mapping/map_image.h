#pragma once
// A picture of a SurfaceMap: a perspective view of its surface voxels twice, coloured by map plane
// (shaded by the normal) and by adhesion quality, with the camera trajectory and a legend.

#include <Eigen/Core>
#include <optional>
#include <string>

#include "ferroclimb/mapping/surface_map.h"

namespace ferroclimb {

struct MapImageOptions {
  int panel_width = 800;   ///< pixels per view; the image holds two views side by side
  int panel_height = 600;  ///< pixels, plus the legend below
  /// Direction from the map's centre to the eye (world). Default: of 26 directions around the map,
  /// the one that sees the most area of the surfaces facing into the map from their free side.
  std::optional<Eigen::Vector3d> view_direction_world;
  std::string title;  ///< first line of the legend (e.g. the dataset's name)
};

/// Writes the picture as a PNG, atomically. Throws RunError if the file cannot be written.
void writeMapImage(const SurfaceMap& map, const std::string& path,
                   const MapImageOptions& options = {});

}  // namespace ferroclimb

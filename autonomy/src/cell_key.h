#pragma once
// A point's cell of a regular grid as one 64-bit key (21 bits per axis, two's complement wrapped:
// unique within ±10 km at 1 cm cells), for the sets that keep one thing per cell.

#include <Eigen/Core>
#include <cmath>
#include <cstdint>

namespace ferroclimb::autonomy_detail {

inline uint64_t cellKey(const Eigen::Vector3d& p_world, double cell_m) {
  const Eigen::Vector3i k = (p_world / cell_m).array().floor().cast<int>();
  return (uint64_t(uint32_t(k.x()) & 0x1fffff) << 42) |
         (uint64_t(uint32_t(k.y()) & 0x1fffff) << 21) | uint64_t(uint32_t(k.z()) & 0x1fffff);
}

}  // namespace ferroclimb::autonomy_detail

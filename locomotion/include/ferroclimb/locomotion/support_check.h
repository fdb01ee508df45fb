#pragma once
// SupportCheck: can these feet hold the robot? Static equilibrium of the robot's weight (and
// payload) by contact forces at the given feet, each inside its friction cone with magnetic
// adhesion, μ (f_n + F_mag) ≥ |f_t| (F_mag: what the magnet holds there, capacity × quality), and
// with a normal pull −f_n ≤ F_mag ÷ safety factor. It gates every magnet-off command: a foot is
// released only when the feet that stay can hold the robot on their own.
//
// The feasibility problem is convex (an affine set meets a product of second-order cones); it is
// solved by Dykstra's alternating projections, which converge to a point of the intersection when
// there is one. No allocation.

#include <Eigen/Core>
#include <array>

#include "ferroclimb/core/legs.h"

namespace ferroclimb {

struct SupportContact {
  bool active = false;
  Eigen::Vector3d p_world = Eigen::Vector3d::Zero();   ///< contact point
  Eigen::Vector3d n_world = Eigen::Vector3d::UnitZ();  ///< out of the surface
  double friction_coefficient = 0.57;
  /// The magnet's holding force there (capacity × quality), in the friction cone; 0: no magnet.
  double adhesion_N = 0.0;
  /// Allowed normal pull (adhesion ÷ safety factor); 0: the contact may only push.
  double pull_limit_N = 0.0;
};

struct SupportResult {
  bool feasible = false;
  /// Contact force on each foot (from the surface), world frame; zero for inactive contacts.
  std::array<Eigen::Vector3d, kNumLegs> f_world{};
  /// Residual of the force and moment balance at the end, N (and N·m).
  double equilibrium_residual = 0.0;
};

/// `mass_kg` at `p_world_com` under `gravity_world`; `cone_shrink` (0..1) tightens every cone and
/// pull limit by that fraction, so that a feasible answer keeps a margin.
SupportResult checkSupport(const std::array<SupportContact, kNumLegs>& contacts, double mass_kg,
                           const Eigen::Vector3d& p_world_com, const Eigen::Vector3d& gravity_world,
                           double cone_shrink = 0.1, int iterations = 300);

}  // namespace ferroclimb

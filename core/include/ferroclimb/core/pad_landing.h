#pragma once
// How a magnet pad on the passive ankle lands. In the air the ankle's springs hold the foot along
// the tibia, so the pad meets the surface tilted by the tibia's angle with the surface normal, on
// the edge of its face lowest along the normal, and must then be rolled flat about that edge. A
// press along the normal does not do it: beyond atan(r / L) (r the pad's radius, L the foot length,
// 26.6° here) the ankle is past that edge and the press rolls the pad further over. Rolled about
// the edge, the ankle moves up to L sin θ + r (1 − cos θ) along the surface (4.6 cm at 40°), so
// for the pad to end flat on its foothold the foot must touch down that much short of it. One
// definition for the gait that lands the foot there, the controller that rolls it flat and the
// planner and the checker that accept the landing.

#include <Eigen/Geometry>

#include "ferroclimb/core/leg_kinematics.h"

namespace ferroclimb {

struct PadLanding {
  /// The leg reaches every ankle position it was solved for (within the joint limits).
  bool ok = false;
  /// The ankle centre at touchdown: the pad, along the tibia, touches with its lowest edge.
  Eigen::Vector3d ankle_world = Eigen::Vector3d::Zero();
  /// The joints then, and the pad's tilt against the surface normal (the tibia's angle with it).
  Eigen::Vector3d q = Eigen::Vector3d::Zero();
  double tilt_rad = 0.0;
  /// The roll that lays the pad flat on its foothold: by tilt_rad about `axis_world` (unit; zero
  /// for a flat landing) through `pivot_world`, a point of the touching edge.
  Eigen::Vector3d pivot_world = Eigen::Vector3d::Zero();
  Eigen::Vector3d axis_world = Eigen::Vector3d::Zero();
};

/// The landing of `leg` onto the foothold `p_foot_world` (the pad's face centre when flat) with
/// outward normal `n_world`, the body at `T_world_base`: the touchdown ankle from which rolling the
/// pad flat about its lowest edge puts the ankle foot_length_m above the foothold. `q_flat` chooses
/// the IK branch (the stance's joints on the foothold). A pad of radius `pad_radius_m`.
PadLanding padLanding(const LegKinematics& leg, const Eigen::Isometry3d& T_world_base,
                      const Eigen::Vector3d& p_foot_world, const Eigen::Vector3d& n_world,
                      double pad_radius_m, const Eigen::Vector3d& q_flat);

/// The same from the leg's preferred IK branch for the flat stance (not ok where it has none).
PadLanding padLanding(const LegKinematics& leg, const Eigen::Isometry3d& T_world_base,
                      const Eigen::Vector3d& p_foot_world, const Eigen::Vector3d& n_world,
                      double pad_radius_m);

/// The roll of a pad that touched with its ankle at `ankle_world`, its face normal (face towards
/// the ankle) `pad_axis_world`, on a surface of normal `n_world`: its tilt, axis and pivot as in
/// PadLanding (ankle_world and q are left as given / zero).
PadLanding padRoll(const Eigen::Vector3d& ankle_world, const Eigen::Vector3d& pad_axis_world,
                   const Eigen::Vector3d& n_world, double pad_radius_m, double foot_length_m);

}  // namespace ferroclimb

#pragma once
// FootholdPlan: what the foothold planner hands to locomotion. A crawl (one foot moves at a time)
// from a start stance: the body shifts with four feet down, then one leg swings to a new foothold
// while the body stays still, and so on; finally the body shifts to its goal pose.
//
// Sequence. stances[0] is the start. Step k starts from stances[k]: the body moves in a straight
// line (position lerp, orientation slerp) from stances[k].T_world_base to steps[k].T_world_base
// with stances[k]'s four feet down, then steps[k].leg swings from steps[k].from to steps[k].to,
// which gives stances[k + 1] (body at steps[k].T_world_base). After the last step the body moves,
// the same way, to T_world_base_final.
//
// Swing. The ankle centre (foot_length_m above the magnet face along the surface normal) lifts
// along the old normal by the step's clearance (swingClearance_m(): the step's own, or the plan's
// swing_clearance_m), moves straight to that clearance above the new ankle position along the new
// normal, and comes down along it.

#include <Eigen/Geometry>
#include <array>
#include <string>
#include <vector>

#include "ferroclimb/core/legs.h"

namespace ferroclimb {

/// Where a foot stands: the magnet face centre on a surface.
struct Foothold {
  Eigen::Vector3d p_world = Eigen::Vector3d::Zero();
  Eigen::Vector3d n_world = Eigen::Vector3d::UnitZ();  ///< surface normal, out of the steel
  int surface_id = -1;   ///< map plane id (a scene face id on maps built from a scene)
  double quality = 1.0;  ///< adhesion quality 0..1 the planner assumed there
};

/// Four feet down and the body pose.
struct PlanStance {
  Eigen::Isometry3d T_world_base = Eigen::Isometry3d::Identity();
  std::array<Foothold, kNumLegs> feet;
  /// Joint angles [leg] = (hip yaw, hip pitch, knee) the planner found for this stance.
  std::array<Eigen::Vector3d, kNumLegs> q{};
};

struct PlanStep {
  Leg leg = Leg::kLF;
  Foothold from;
  Foothold to;
  /// Body pose during the swing (reached by the body shift before it).
  Eigen::Isometry3d T_world_base = Eigen::Isometry3d::Identity();
  /// Worst static stability margin and adhesion margin (see foothold_planner/static_stability.h)
  /// over the body shift before the step and the three-foot support of the swing.
  double stability_margin = 0.0;
  double adhesion_margin = 0.0;
  /// Smallest angle left to the ankle tilt limit at touchdown and over the stance feet, rad.
  double tilt_margin_rad = 0.0;
  /// This swing's lift when it must clear more than the plan's swing_clearance_m (a rib, a
  /// flange); 0: the plan's.
  double swing_clearance_m = 0.0;
  /// After this step's touchdown the body stands until the landed foot's magnet holds, before
  /// the next shift begins: the planner found that shift not holding, with its preferred margins,
  /// while that foot is pressed and not yet magnetised (at a corner the other three feet cannot
  /// carry it). The checker checks an unmarked step's next shift with that foot so.
  bool magnetise_before_shift = false;
};

struct FootholdPlan {
  std::vector<PlanStance> stances;  ///< steps.size() + 1 entries when valid
  std::vector<PlanStep> steps;
  Eigen::Isometry3d T_world_base_final = Eigen::Isometry3d::Identity();
  double swing_clearance_m = 0.05;
  /// The body path the steps follow (for drawing and replanning), world frame.
  std::vector<Eigen::Isometry3d> body_path_world;

  /// The lift of a step's swing: its own clearance, else the plan's.
  double swingClearance_m(const PlanStep& step) const {
    return step.swing_clearance_m > 0.0 ? step.swing_clearance_m : swing_clearance_m;
  }
  /// Minima over the steps (0 for a plan without steps).
  double minStabilityMargin() const;
  double minAdhesionMargin() const;
  /// Sum of the foot displacements, m.
  double totalFootTravel_m() const;
  /// Empty if the stances and steps are consistent (sizes, each step's `from` is the foot it
  /// lifts, stances[k + 1] differs from stances[k] only by that leg); otherwise what is wrong.
  std::string consistencyError() const;
};

/// The body's straight shift between two poses, as plans mean it: position lerp, orientation slerp;
/// t in [0, 1].
Eigen::Isometry3d interpolateBodyPose(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b,
                                      double t);

}  // namespace ferroclimb

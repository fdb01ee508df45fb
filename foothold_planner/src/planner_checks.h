#pragma once
// The planner's checks of legs, stances, body shifts and swings against the SurfaceMap, and the
// foothold search along a body path that uses them (see foothold_planner.h, step 2; the search
// is in foothold_search.cpp).

#include <chrono>
#include <string>
#include <unordered_map>
#include <vector>

#include "ferroclimb/foothold_planner/foothold_planner.h"

namespace ferroclimb::planner_detail {

struct LegEvaluation {
  bool ok = false;
  RejectReason reason = RejectReason::kUnreachable;
  Eigen::Vector3d q = Eigen::Vector3d::Zero();
  double tilt_rad = 0.0;  ///< ankle tilt of the chosen branch
  double tilt_margin_rad = 0.0;
};

struct StanceEvaluation {
  bool ok = false;
  RejectReason failure = RejectReason::kUnreachable;
  std::string reason;
  std::array<Eigen::Vector3d, kNumLegs> q{};
  double stability_margin = 0.0;
  double adhesion_margin = 0.0;
  double tilt_margin_rad = 0.0;
};

/// The robot in the map: legs, body box, stances, shifts and swings.
class MapWorld {
 public:
  MapWorld(const RobotModel& robot, const SurfaceMap& map, const FootholdPlannerConfig& config);

  const RobotModel& robot() const { return robot_; }
  const SurfaceMap& map() const { return map_; }
  /// IK (a branch within limits whose ankle tilt is within its limit) and leg segments free.
  /// With q_prev (a leg in stance): the valid branch nearest to it, no further than
  /// max_joint_jump_rad.
  LegEvaluation legAt(const Eigen::Isometry3d& T_world_base, Leg leg, const Foothold& f,
                      const Eigen::Vector3d* q_prev = nullptr) const;
  /// legAt() without the collision test of the leg segments. With `lift_off_q` (a swing's
  /// target): only the IK branch of the leg's joints at lift-off, the one the swing lands on.
  LegEvaluation legKinematics(const Eigen::Isometry3d& T_world_base, Leg leg, const Foothold& f,
                              const Eigen::Vector3d* q_prev = nullptr,
                              const Eigen::Vector3d* lift_off_q = nullptr) const;
  /// Leg segments (hip pitch - knee - ankle) at joint angles q free in the map.
  bool legFree(const Eigen::Isometry3d& T_world_base, Leg leg, const Eigen::Vector3d& q) const;
  /// Room for the pad of a foot standing on `f` in any orientation on its ankle: no surface point
  /// more than RobotModel::kPadRoomFloor_m above f's plane within RobotModel::padReach_m() of the
  /// ankle.
  bool padRoom(const Foothold& f) const;
  /// The face under the pad of a foot on `f` reaches at least pad_radius_m - pad_overhang_m from
  /// its centre in every direction (MagnetParams::pad_overhang_m): no sample of the pad's plane
  /// that far out, one voxel beyond (a voxel partly over an edge is not free), lies over known
  /// free space at both a quarter and three quarters of a voxel below the plane.
  bool padSupported(const Foothold& f) const;
  /// IK and tilt only (no collision): for looking ahead along the path.
  bool legReachable(const Eigen::Isometry3d& T_world_base, Leg leg, const Foothold& f) const;
  /// The top of a swing's lift off `f` (the ankle swing_clearance_m further along f's normal)
  /// reachable: a foot whose lift is out of reach cannot start its swing.
  bool liftReachable(const Eigen::Isometry3d& T_world_base, Leg leg, const Foothold& f) const;
  bool bodyFree(const Eigen::Isometry3d& T_world_base) const;
  /// Every supporting leg, the body and static force feasibility of the supporting feet (legs not
  /// in support keep the joint angles in stance.q for the mass distribution). Legs marked
  /// `continuous` must stay on the IK branch of stance.q. A leg `magnetising` (>= 0) has just
  /// landed: it holds by friction alone, pressed with MagnetParams::touchdown_press_N, as the
  /// controller keeps it until its magnet holds.
  StanceEvaluation evaluateStance(const PlanStance& stance,
                                  const std::array<bool, kNumLegs>& support,
                                  const Eigen::Vector3d& gravity_world,
                                  const StaticStabilityChecker& stability,
                                  const std::array<bool, kNumLegs>& continuous = {},
                                  int magnetising = -1) const;
  /// A stance the robot already stands in (the start): it must hold, with no margin floors.
  StanceEvaluation evaluateStart(const PlanStance& stance, const Eigen::Vector3d& gravity_world,
                                 const StaticStabilityChecker& stability) const;
  /// The straight body shift from `a` to `b` with the four feet of `feet` down, checked every
  /// 1 cm / 2° (the checker's sampling). The result's margins are the worst over the shift.
  /// `magnetising`: as in evaluateStance (the leg that landed last, its magnet not yet on).
  StanceEvaluation evaluateShift(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b,
                                 const PlanStance& feet, const Eigen::Vector3d& gravity_world,
                                 const StaticStabilityChecker& stability,
                                 int magnetising = -1) const;
  /// The swing of `leg` from `from` to the touchdown ankle `touchdown_ankle_world` (short of
  /// foothold `to`, core/pad_landing.h) with the body still at T_world_base, on the gait's path
  /// (core/swing_path.h) lifted by `clearance_m`: reachable within the planning limits and free,
  /// on the IK branch of the leg's joints at lift-off, `lift_off_q`.
  std::optional<RejectReason> swingProblem(const Eigen::Isometry3d& T_world_base, Leg leg,
                                           const Foothold& from, const Foothold& to,
                                           const Eigen::Vector3d& touchdown_ankle_world,
                                           double clearance_m,
                                           const Eigen::Vector3d& lift_off_q) const;

 private:
  StanceEvaluation evaluate(const PlanStance& stance, const std::array<bool, kNumLegs>& support,
                            const Eigen::Vector3d& gravity_world,
                            const StaticStabilityChecker& stability,
                            const std::array<bool, kNumLegs>& continuous, bool margin_floors,
                            int magnetising = -1) const;

  /// Points on the map's surfaces in cells of kSurfaceCell_m, for the leg shapes' clearance: each
  /// surface voxel's surface point and four points half a voxel from it along its surface (a
  /// voxel's edge counts, not only its middle).
  static constexpr double kSurfaceCell_m = 0.04;
  struct CellKeyHash {
    size_t operator()(const Eigen::Vector3i& k) const {
      return static_cast<size_t>(k.x()) * 73856093u ^ static_cast<size_t>(k.y()) * 19349663u ^
             static_cast<size_t>(k.z()) * 83492791u;
    }
  };
  Eigen::Vector3i cellOf(const Eigen::Vector3d& p) const;
  /// No point of surface_points_ in the cells from `lo` to `hi` (world corners) is `in_the_way`.
  template <class InTheWay>
  bool surfacePointsClear(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi,
                          InTheWay in_the_way) const;
  /// The capsule a-b of this radius clear of surface_points_.
  bool pointsClear(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double radius_m) const;

  /// Adds the seen planes' continuations into unseen space to surface_points_
  /// (FootholdPlannerConfig::collision_plane_extension_m).
  void extendPlanes(double extension_m);

  const RobotModel& robot_;
  const SurfaceMap& map_;
  const FootholdPlannerConfig& config_;
  bool extension_points_ = false;  ///< surface_points_ holds some of extendPlanes()'s
  std::unordered_map<Eigen::Vector3i, std::vector<Eigen::Vector3d>, CellKeyHash> surface_points_;
};

struct CrawlOutcome {
  bool ok = false;
  bool out_of_time = false;
  std::string reason;
  FootholdPlan plan;
  FootholdSearchStats stats;
  std::vector<std::string> trace;  ///< with FootholdPlannerConfig::trace
  /// Steps of the plan's longest concave transition (FootholdPlannerConfig::max_transition_steps
  /// says how they are counted); 0 when it has none.
  int longest_transition = 0;
};

/// The foothold search along one body path. With bounded_only, the path is not searched again
/// without the transition bound when the bounded searches find nothing.
CrawlOutcome crawlAlongPath(const MapWorld& world, const StaticStabilityChecker& stability,
                            const PlanStance& start, const std::vector<Eigen::Isometry3d>& poses,
                            const Eigen::Vector3d& gravity_world,
                            const FootholdPlannerConfig& config,
                            std::chrono::steady_clock::time_point t0,
                            std::vector<RejectedFoothold>& rejected, bool bounded_only = false);

/// Steps of the longest concave transition in a plan: from a step whose foot lands on a surface
/// turned more than 45° from the one it left to the step after which no foot is left on that
/// surface (a transition still under way at the end counts to the end).
int longestTransition(const FootholdPlan& plan);

}  // namespace ferroclimb::planner_detail

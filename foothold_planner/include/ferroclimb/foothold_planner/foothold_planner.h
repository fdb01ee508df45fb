#pragma once
// FootholdPlanner: plans a crawl (one foot moves at a time) from a start stance to a goal over a
// SurfaceMap (built from a scene's true surfaces or fused from perception: the same queries).
//
// Design (docs/PLANNER.md has the long form).
// 1. Body path with OMPL. The state is the body position and its heading about the local surface
//    normal, (x, y, z, r·ψ) in a RealVectorStateSpace(4) (r = heading_radius_m, so every planner,
//    informed ones included, measures one metric). The body orientation is not sampled: its z axis
//    is the body normal field n(p), a blend of the normals of the surfaces near p weighted by
//    (R - d)² (d = distance to each surface patch, R = normal_blend_radius_m). On a plane n(p) is
//    the plane's normal; near a concave corner it turns smoothly from one surface's normal to the
//    other's, which is what makes corner transitions come out of the same planner. ψ turns the body
//    about n from a reference heading (see bodyPose()). A state is valid when the body box (grown
//    by body_clearance_m) is free in the map and every leg's workspace meets adhesive surface: some
//    surface point near the leg's nominal foot is reachable by IK within joint limits with the
//    ankle tilt within its limit, and the base is within max_body_height_m of a surface. Validity
//    is a function of the state alone, so motion checks are symmetric (RRTConnect checks its goal
//    tree's edges backwards). The planner (RRTConnect, RRT*, PRM*, BIT*) is a configuration choice;
//    success means haveExactSolutionPath().
// 2. Footholds along the path (foothold_search.cpp). The path is simplified, resampled every
//    path_step_m and turned into body poses. A foot's life is how far the body can go on along the
//    path with the foot reachable. At each stance the leg whose foot has the shortest life steps
//    first; the body first shifts as far along the path as the four feet allow (shortest life less
//    foot_life_reserve_m, at most max_shift_per_step_m; reach, limits, tilt, leg and body
//    collision, four-foot force feasibility over the straight shift) with the other three feet
//    still holding the robot, then candidate footholds (map surface voxels around the leg's
//    nominal foot from landing_lookahead_m to a stride further on) that are adhesive and
//    reachable are ranked by the life they give the foot, then lateral offset and distance to the
//    nominal foot; the best ones are checked for leg collision, a free and reachable swing and a
//    holding stance. search_branching such footholds per leg are kept as alternatives to backtrack
//    to (max_search_expansions stances per path); with no foothold after the longest shift, half
//    of it and then none are tried. Rejected candidates are kept with the reason (for pictures).
//    When no sequence is found, another body path is planned, up to max_body_paths times or the
//    time budget.
// 3. Checks. Every stance and shift: IK within limits for all four legs, ankle tilt, leg segments
//    and body box free in the map, static force feasibility (static_stability.h). Every swing:
//    swing path free and reachable from the swing pose. An independent checker (plan_checker.h)
//    re-verifies a plan against the scene's triangle mesh.

#include <Eigen/Geometry>
#include <array>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "ferroclimb/core/foothold_plan.h"
#include "ferroclimb/core/robot_model.h"
#include "ferroclimb/datasets/scene.h"
#include "ferroclimb/foothold_planner/static_stability.h"
#include "ferroclimb/mapping/surface_map.h"

namespace ferroclimb {

struct FootholdPlannerConfig {
  /// rrtconnect | rrtstar | prmstar | bitstar
  std::string planner = "bitstar";
  /// Wall-clock guard for the whole plan (body paths and footholds). The plan is bounded by the
  /// work budgets below, so that the same request gives the same plan on an idle or a loaded
  /// machine; this guard only stops a plan that would otherwise take too long, and a plan it
  /// stopped says so (PlanResult::wall_clock_guard).
  double time_budget_s = 30.0;
  /// Per body path attempt: at most this many iterations of the OMPL planner (each evaluation
  /// of its termination condition is one iteration of its main loop).
  int body_path_iterations = 5000;
  /// Optimising planners (RRT*, PRM*, BIT*) refine for this many iterations after their first
  /// exact solution (0: take the first solution).
  int body_path_refine_iterations = 800;
  /// The found body path is shortcut for at most this many rounds of OMPL's path simplifier.
  int simplify_iterations = 50;
  int max_body_paths = 8;
  /// OMPL's random seed: every plan() reseeds OMPL's seed generator with it, so a plan does not
  /// depend on what was planned before it in the same process.
  unsigned int seed = 1;
  double heading_radius_m = 0.3;  ///< metres per radian of heading in the state metric
  /// Headings explored beyond the range between the start's and the goal's.
  double heading_window_rad = 0.6;
  double normal_blend_radius_m = 0.45;
  double body_clearance_m = 0.01;
  /// Seen planar patches continue this far beyond their seen outline, wherever the map has not
  /// seen the space their plane passes through, for the legs' and the body's collision tests
  /// (never as footholds). 0: off. For maps whose unseen space counts as free (the autonomy
  /// loop's): a ceiling the camera has seen only near the corner is still in a knee's way beyond.
  double collision_plane_extension_m = 0.0;
  /// Body path states keep the base within this distance of the nearest surface patch: a path
  /// that cuts a concave corner far from both surfaces leaves the feet at the edge of their reach
  /// and turns the body normal abruptly where the two surfaces' weights cross.
  double max_body_height_m = 0.3;
  double ompl_range_m = 0.25;
  double validity_resolution_m = 0.02;
  double leg_search_radius_m = 0.16;  ///< around the nominal foot, for the body path's validity
  int leg_search_samples = 40;
  // Footholds.
  double path_step_m = 0.02;
  /// The foothold search measures the way along the body path as translation plus this many
  /// metres per radian of body rotation (lives, shifts, strides): a corner's 90° turn counts
  /// 0.16 m, not the body path metric's heading_radius_m (0.47 m), which cut the strides and
  /// shifts around corners short.
  double search_turn_weight_m_per_rad = 0.1;
  double stride_m = 0.55;  ///< longest foot life looked for (how far ahead the crawl looks)
  /// Feet land nearest to their nominal place this far further along the path.
  double landing_lookahead_m = 0.12;
  /// The body moves at most this far along the path before a step.
  double max_shift_per_step_m = 0.2;
  /// Before a step the body stops this much short of where a foot would leave its reach.
  double foot_life_reserve_m = 0.02;
  double candidate_radius_m = 0.25;
  double min_step_m = 0.03;
  double swing_clearance_m = 0.05;
  /// A swing whose lift at swing_clearance_m would hit the structure (a rib, a weld seam, a
  /// flange) is tried again lifted by swing_clearance_step_m more, up to this.
  double max_swing_clearance_m = 0.14;
  double swing_clearance_step_m = 0.03;
  double min_quality = 0.05;  ///< candidate footholds of lower adhesion quality are rejected
  /// Largest joint change between two checks of a standing leg (more: an IK branch switch).
  double max_joint_jump_rad = 0.3;
  int max_steps = 400;
  /// Depth-first search over steps: footholds tried per leg at each stance, and the most stances
  /// expanded per body path.
  int search_branching = 2;
  int max_search_expansions = 150;
  /// A body path is given up (and another planned) after this many stances expanded without
  /// getting further along it than before.
  int max_stalled_expansions = 50;
  /// ... or after this many footholds fully checked (collision, swing, stance) without getting
  /// further (0: no limit): where every stance is costly (thousands of candidates colliding) 50
  /// expansions took 6 s of a 10 s budget.
  int max_stalled_checks = 3000;
  /// A concave transition starts with a step whose foot lands on a surface turned more than 45°
  /// from the one it left, and ends when no foot is left on that surface. The search first looks
  /// for a sequence in which every transition takes at most this many steps: steps after which a
  /// transition can no longer end within it are cut, and the search backs up to the step that
  /// began the transition. When that finds nothing along a body path, the path is searched again
  /// without the bound; a plan found so is kept while up to two more body paths are searched
  /// with the bound. 0: no bound.
  int max_transition_steps = 6;
  /// Goal: body within the goal's tolerance and its z axis within this angle of the goal normal.
  double goal_normal_tolerance_deg = 20.0;
  /// Stances with a smaller stability margin (static_stability.h) are refused: feasible is not
  /// enough to plan on.
  double min_stability_margin = 0.1;
  /// Likewise for the adhesion margin (the magnets' pull already counts only capacity ÷ safety
  /// factor; this keeps the worst pull below that). Both were 0.05: the controller's support check
  /// then refused releases on corner stances when the body sat 1-2 cm off its planned pose, and 3
  /// of 12 corner plans walked to the goal in simulation (6 of 12 at 0.1; docs/PLANNER.md).
  double min_adhesion_margin = 0.1;
  /// Body shifts and footholds whose stability and adhesion margins both reach this are taken
  /// before those that only reach the minimum (the furthest shift with these margins, then the
  /// furthest feasible one).
  double preferred_margin = 0.2;
  StaticStabilityConfig stability;
  /// Record the foothold search stance by stance in PlanResult::trace (for diagnosis).
  bool trace = false;
};

/// What a planner failed on, for pictures and messages.
enum class RejectReason { kUnreachable, kTilt, kCollision, kForce, kNonSteel, kPadSupport };
std::string toString(RejectReason reason);

struct RejectedFoothold {
  Leg leg = Leg::kLF;
  int step = 0;  ///< the step being planned
  Eigen::Vector3d p_world = Eigen::Vector3d::Zero();
  RejectReason reason = RejectReason::kUnreachable;
};

enum class PlanStatus { kFound, kNoPath, kTimeout, kInvalidStart, kInvalidGoal };
std::string toString(PlanStatus status);

struct PlanRequest {
  PlanStance start;  ///< feet; q is filled by the planner
  Eigen::Vector3d goal_position_world = Eigen::Vector3d::Zero();
  Eigen::Vector3d goal_normal_world = Eigen::Vector3d::UnitZ();
  double goal_tolerance_m = 0.1;
  Eigen::Vector3d gravity_world = Eigen::Vector3d(0, 0, -9.81);
};

/// What the foothold search did, summed over the body paths tried.
struct FootholdSearchStats {
  int expansions = 0;          ///< stances expanded
  int backtracks = 0;          ///< stances left with no leg able to step on
  int shift_checks = 0;        ///< body shifts evaluated
  int candidates = 0;          ///< footholds tested for reachability
  int candidates_checked = 0;  ///< footholds tested for collision, swing and stance
  int transition_cuts = 0;     ///< stances at which footholds were cut for the transition bound
  /// Body paths searched again without the transition bound
  /// (FootholdPlannerConfig::max_transition_steps).
  int unbounded_searches = 0;
  double time_s = 0.0;  ///< wall-clock time in the foothold search

  FootholdSearchStats& operator+=(const FootholdSearchStats& o) {
    expansions += o.expansions;
    backtracks += o.backtracks;
    shift_checks += o.shift_checks;
    candidates += o.candidates;
    candidates_checked += o.candidates_checked;
    transition_cuts += o.transition_cuts;
    unbounded_searches += o.unbounded_searches;
    time_s += o.time_s;
    return *this;
  }
};

struct PlanResult {
  PlanStatus status = PlanStatus::kNoPath;
  std::string message;  ///< why, when not found
  FootholdPlan plan;    ///< when not found: the partial sequence of the last attempt
  double planning_time_s = 0.0;
  double body_path_time_s = 0.0;
  int body_paths = 0;  ///< body paths planned
  std::vector<RejectedFoothold> rejected;
  FootholdSearchStats search;
  /// The wall-clock guard (FootholdPlannerConfig::time_budget_s) stopped planning before the work
  /// budgets did: this result depends on the machine's speed and load.
  bool wall_clock_guard = false;
  /// OMPL planner iterations (termination-condition evaluations) over all body paths.
  long body_path_iterations = 0;
  /// With FootholdPlannerConfig::trace: per body path and stance, the feet's lives, the body
  /// shift, the candidates and the step taken or why none was.
  std::vector<std::string> trace;
  /// The last body path tried (also when the crawl along it failed).
  std::vector<Eigen::Isometry3d> body_path_world;
};

class FootholdPlanner {
 public:
  FootholdPlanner(const RobotModel& robot, const SurfaceMap& map,
                  const FootholdPlannerConfig& config = {});
  ~FootholdPlanner();
  FootholdPlanner(const FootholdPlanner&) = delete;
  FootholdPlanner& operator=(const FootholdPlanner&) = delete;

  PlanResult plan(const PlanRequest& request) const;

  /// Body pose of a path state: position p, z = body normal field n(p), heading ψ about it from
  /// the reference x0 = t_y × n, where t_y is the world y axis (x if n is within 25° of ±y)
  /// projected onto the tangent plane. nullopt where no surface lies within the blend radius.
  std::optional<Eigen::Isometry3d> bodyPose(const Eigen::Vector3d& p_world, double psi) const;
  /// Why the body path state (p, ψ) is not valid (see step 1 above); empty when it is.
  std::string bodyStateProblem(const Eigen::Vector3d& p_world, double psi) const;
  /// Why the robot cannot stand in `stance` as given (its body pose and four feet): the legs' IK
  /// within their planning limits and ankle tilts, the legs and the body free, the support
  /// holding under gravity (as the plan's start is checked); empty when it can.
  std::string stanceProblem(const PlanStance& stance, const Eigen::Vector3d& gravity_world) const;
  /// Heading ψ of a body orientation (inverse of bodyPose() for its z axis).
  static double heading(const Eigen::Matrix3d& R_world_base);

  const FootholdPlannerConfig& config() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The request for a scene's stance `start_name` (empty: the first) and goal `goal_name` (empty:
/// the first); the feet's normals, surface ids and qualities come from the map. Throws InputError
/// naming the scene file for an unknown name.
PlanRequest makePlanRequest(const Scene& scene, const SurfaceMap& map, const RobotModel& robot,
                            const std::string& start_name = {}, const std::string& goal_name = {});

}  // namespace ferroclimb

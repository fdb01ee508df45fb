#include "ferroclimb/foothold_planner/foothold_planner.h"

#include <ompl/base/goals/GoalStates.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/geometric/SimpleSetup.h>
#include <ompl/geometric/planners/informedtrees/BITstar.h>
#include <ompl/geometric/planners/prm/PRMstar.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/geometric/planners/rrt/RRTstar.h>
#include <ompl/util/Console.h>
#include <ompl/util/RandomNumbers.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <mutex>

#include "ferroclimb/core/errors.h"
#include "planner_checks.h"
#include "surface_patches_index.h"

namespace ob = ompl::base;
namespace og = ompl::geometric;

namespace ferroclimb {

using planner_detail::IndexedPatch;
using planner_detail::PatchPoint;
using planner_detail::SurfacePatchIndex;

namespace {
constexpr double kPi = 3.14159265358979323846;
using Clock = std::chrono::steady_clock;
double secondsSince(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// The reference heading frame of the body normal field (see bodyPose()): t_y is `primary`
// projected on the tangent plane, `fallback` where n is within kReferenceConeDeg of ±primary. The
// frame jumps where n crosses that cone (t_y flips or turns by 90°), so a plan whose start or
// goal normal lies near the cone of world y (a tank's side at azimuth ±65° or ±115°: the field
// wobbles across it and the body turns half a circle within a centimetre) uses world z instead.
constexpr double kReferenceConeDeg = 25.0;
struct HeadingReference {
  Eigen::Vector3d primary = Eigen::Vector3d::UnitY();
  Eigen::Vector3d fallback = Eigen::Vector3d::UnitX();
};
void referenceFrame(const Eigen::Vector3d& n, const HeadingReference& ref, Eigen::Vector3d& x0,
                    Eigen::Vector3d& t_y) {
  const Eigen::Vector3d a = std::abs(n.dot(ref.primary)) < std::cos(kReferenceConeDeg * kPi / 180.0)
                                ? ref.primary
                                : ref.fallback;
  t_y = (a - a.dot(n) * n).normalized();
  x0 = t_y.cross(n);
}
// How far (degrees) n is from the cone where the frame switches.
double referenceConeMarginDeg(const Eigen::Vector3d& n, const HeadingReference& ref) {
  const double angle =
      std::acos(std::clamp(std::abs(n.normalized().dot(ref.primary)), 0.0, 1.0)) * 180.0 / kPi;
  return std::abs(angle - kReferenceConeDeg);
}
double headingIn(const Eigen::Matrix3d& R_world_base, const HeadingReference& ref) {
  const Eigen::Vector3d n = R_world_base.col(2);
  Eigen::Vector3d x0, t_y;
  referenceFrame(n, ref, x0, t_y);
  const Eigen::Vector3d x = R_world_base.col(0);
  return std::atan2(x.dot(t_y), x.dot(x0));
}
}  // namespace

std::string toString(RejectReason reason) {
  switch (reason) {
    case RejectReason::kUnreachable:
      return "unreachable";
    case RejectReason::kTilt:
      return "tilt";
    case RejectReason::kCollision:
      return "collision";
    case RejectReason::kForce:
      return "force";
    case RejectReason::kNonSteel:
      return "non_steel";
    case RejectReason::kPadSupport:
      return "pad_support";
  }
  return "unknown";
}

std::string toString(PlanStatus status) {
  switch (status) {
    case PlanStatus::kFound:
      return "found";
    case PlanStatus::kNoPath:
      return "no_path";
    case PlanStatus::kTimeout:
      return "timeout";
    case PlanStatus::kInvalidStart:
      return "invalid_start";
    case PlanStatus::kInvalidGoal:
      return "invalid_goal";
  }
  return "unknown";
}

struct FootholdPlanner::Impl {
  const RobotModel& robot;
  const SurfaceMap& map;
  FootholdPlannerConfig config;
  StaticStabilityChecker stability;
  SurfacePatchIndex patches;
  planner_detail::MapWorld world;
  std::array<Eigen::Vector3d, kNumLegs> nominal_feet_base;
  /// Half the smaller span of the nominal stance (0.31 m): the scale against which a patch counts
  /// as a surface the body can stand over (normalField()).
  double footprint_half_span_m = 0.0;

  Impl(const RobotModel& r, const SurfaceMap& m, const FootholdPlannerConfig& c)
      : robot(r),
        map(m),
        config(c),
        stability(r, c.stability),
        patches(m.extractPatches()),
        world(r, m, config),
        nominal_feet_base(r.nominalFeet_base()) {
    Eigen::Vector2d lo = Eigen::Vector2d::Constant(1e300), hi = -lo;
    for (const Eigen::Vector3d& f : nominal_feet_base) {
      lo = lo.cwiseMin(f.head<2>());
      hi = hi.cwiseMax(f.head<2>());
    }
    footprint_half_span_m = std::max(0.05, 0.5 * (hi - lo).minCoeff());
  }

  // n(p), and the distance from p to the nearest surface patch in `nearest_m` when given. A patch
  // weighs (R − d)² · s, s = min(1, a / footprint_half_span_m)² for a patch whose outline's smaller
  // extent is a: a face much narrower than the body's footprint (a 60 mm rib's side, s ≈ 0.04)
  // does not steer the body the way a wall does; walls, floors and a cylinder's facets have s = 1.
  std::optional<Eigen::Vector3d> normalField(const Eigen::Vector3d& p,
                                             double* nearest_m = nullptr) const {
    thread_local std::vector<PatchPoint> near;
    const double R = config.normal_blend_radius_m;
    patches.closestPoints(p, R, near);
    Eigen::Vector3d n = Eigen::Vector3d::Zero();
    if (nearest_m) *nearest_m = std::numeric_limits<double>::infinity();
    for (const PatchPoint& pp : near) {
      if (nearest_m) *nearest_m = std::min(*nearest_m, pp.distance_m);
      const double s = std::min(1.0, pp.patch->minor_extent_m / footprint_half_span_m);
      const double w = (R - pp.distance_m) * (R - pp.distance_m) * s * s;
      n += w * pp.patch->n_world;
    }
    if (n.norm() < 1e-9) return std::nullopt;
    return n.normalized();
  }

  std::optional<Eigen::Isometry3d> bodyPose(const Eigen::Vector3d& p, double psi,
                                            double* nearest_m = nullptr,
                                            const HeadingReference& ref = {}) const {
    const auto n = normalField(p, nearest_m);
    if (!n) return std::nullopt;
    Eigen::Vector3d x0, t_y;
    referenceFrame(*n, ref, x0, t_y);
    const Eigen::Vector3d x = std::cos(psi) * x0 + std::sin(psi) * t_y;
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear().col(0) = x;
    T.linear().col(1) = n->cross(x);
    T.linear().col(2) = *n;
    T.translation() = p;
    return T;
  }

  // Does some surface point near the leg's nominal foot admit a foothold (IK, limits, tilt, leg
  // segments free)? The patches are looked up from the base plane above the nominal foot (the
  // nominal foot itself lies behind a surface the body is turning towards), the samples are the
  // nominal foot's projection onto each patch and rings around it, nearest first.
  bool legCanStand(const Eigen::Isometry3d& T, Leg leg) const {
    thread_local std::vector<PatchPoint> near;
    thread_local std::vector<std::pair<double, Foothold>> samples;
    const Eigen::Vector3d& nominal_base = nominal_feet_base[index(leg)];
    const Eigen::Vector3d f = T * nominal_base;
    const Eigen::Vector3d q = T * Eigen::Vector3d(nominal_base.x(), nominal_base.y(), 0.0);
    const double R = config.leg_search_radius_m;
    patches.closestPoints(q, R + (q - f).norm() + 0.12, near);
    samples.clear();
    for (const PatchPoint& pp : near) {
      if (pp.patch->quality < config.min_quality) continue;
      const IndexedPatch& patch = *pp.patch;
      const Eigen::Vector3d proj = f - (patch.n_world.dot(f) + patch.d) * patch.n_world;
      auto add = [&](const Eigen::Vector3d& p) {
        const double d = (p - f).norm();
        if (d > R + 0.12) return;
        Foothold fh;
        fh.p_world = p;
        fh.n_world = patch.n_world;
        samples.emplace_back(d, fh);
      };
      add(pp.p_world);
      for (int ring = 0; ring <= 3; ++ring) {
        const double r = ring * R / 3.0;
        const int n = ring == 0 ? 1 : 8;
        for (int k = 0; k < n; ++k) {
          const double a = 2.0 * kPi * (k + 0.5 * (ring % 2)) / n;
          const Eigen::Vector3d p =
              proj + r * (std::cos(a) * patch.u_world + std::sin(a) * patch.v_world);
          if (SurfacePatchIndex::contains(patch, p)) add(p);
        }
      }
    }
    std::sort(samples.begin(), samples.end(),
              [](const auto& a, const auto& b) { return a.first < b.first; });
    int tried = 0;
    for (const auto& [d, fh] : samples) {
      if (++tried > config.leg_search_samples) return false;
      if (world.legAt(T, leg, fh).ok) return true;
    }
    return false;
  }

  // Empty when the body state is valid, otherwise why not.
  std::string bodyStateProblem(const Eigen::Vector3d& p, double psi,
                               const HeadingReference& ref = {}) const {
    double nearest_m = 0.0;
    const auto T = bodyPose(p, psi, &nearest_m, ref);
    if (!T) return "no surface within the normal blend radius";
    if (nearest_m > config.max_body_height_m) return "too far from the nearest surface";
    if (!world.bodyFree(*T)) return "body collides";
    for (Leg leg : kAllLegs) {
      if (!legCanStand(*T, leg)) return "leg " + toString(leg) + " finds no foothold";
    }
    return {};
  }
  bool bodyStateValid(const Eigen::Vector3d& p, double psi, const HeadingReference& ref) const {
    double nearest_m = 0.0;
    const auto T = bodyPose(p, psi, &nearest_m, ref);
    if (!T || nearest_m > config.max_body_height_m) return false;
    if (!world.bodyFree(*T)) return false;
    for (Leg leg : kAllLegs) {
      if (!legCanStand(*T, leg)) return false;
    }
    return true;
  }
};

FootholdPlanner::FootholdPlanner(const RobotModel& robot, const SurfaceMap& map,
                                 const FootholdPlannerConfig& config)
    : impl_(std::make_unique<Impl>(robot, map, config)) {}
FootholdPlanner::~FootholdPlanner() = default;

const FootholdPlannerConfig& FootholdPlanner::config() const { return impl_->config; }

std::optional<Eigen::Isometry3d> FootholdPlanner::bodyPose(const Eigen::Vector3d& p_world,
                                                           double psi) const {
  return impl_->bodyPose(p_world, psi);
}

std::string FootholdPlanner::bodyStateProblem(const Eigen::Vector3d& p_world, double psi) const {
  return impl_->bodyStateProblem(p_world, psi);
}

std::string FootholdPlanner::stanceProblem(const PlanStance& stance,
                                           const Eigen::Vector3d& gravity_world) const {
  const planner_detail::StanceEvaluation e =
      impl_->world.evaluateStart(stance, gravity_world, impl_->stability);
  return e.ok ? std::string() : (e.reason.empty() ? toString(e.failure) : e.reason);
}

double FootholdPlanner::heading(const Eigen::Matrix3d& R_world_base) {
  return headingIn(R_world_base, HeadingReference{});
}

namespace {

std::shared_ptr<ob::Planner> makePlanner(const std::string& name, const ob::SpaceInformationPtr& si,
                                         double range) {
  if (name == "rrtconnect") {
    auto p = std::make_shared<og::RRTConnect>(si);
    p->setRange(range);
    return p;
  }
  if (name == "rrtstar") {
    auto p = std::make_shared<og::RRTstar>(si);
    p->setRange(range);
    return p;
  }
  if (name == "prmstar") return std::make_shared<og::PRMstar>(si);
  if (name == "bitstar") return std::make_shared<og::BITstar>(si);
  throw InputError("planner '" + name + "': unknown (rrtconnect, rrtstar, prmstar, bitstar)");
}

}  // namespace

PlanResult FootholdPlanner::plan(const PlanRequest& request) const {
  const Impl& im = *impl_;
  const FootholdPlannerConfig& cfg = im.config;
  const auto t0 = Clock::now();
  PlanResult result;
  auto finish = [&](PlanStatus status, const std::string& message) {
    result.status = status;
    result.message = message;
    result.planning_time_s = secondsSince(t0);
    return result;
  };
  if (cfg.planner != "rrtconnect" && cfg.planner != "rrtstar" && cfg.planner != "prmstar" &&
      cfg.planner != "bitstar")  // unknown names fail before any work
    throw InputError("planner '" + cfg.planner +
                     "': unknown (rrtconnect, rrtstar, prmstar, bitstar)");

  // The start stance itself must hold.
  PlanStance start = request.start;
  {
    const planner_detail::StanceEvaluation ev =
        im.world.evaluateStart(start, request.gravity_world, im.stability);
    if (!ev.ok) return finish(PlanStatus::kInvalidStart, "start stance: " + ev.reason);
    start.q = ev.q;
  }
  // Reproducible: OMPL's seed generator is reseeded at every plan, so the planner's random
  // numbers do not depend on what was planned before in the process. (OMPL reseeds its generator
  // and logs an error when seeds were drawn before; that message is silenced here.)
  ompl::msg::setLogLevel(ompl::msg::LOG_NONE);
  ompl::RNG::setSeed(cfg.seed == 0 ? 1u : cfg.seed);
  ompl::msg::setLogLevel(ompl::msg::LOG_ERROR);  // the crawl re-checks every pose

  const double r = cfg.heading_radius_m;
  const Eigen::Vector3d p_start = start.T_world_base.translation();
  // The heading frame: world y's, unless the start's or the goal's normal is within 10° of its
  // switching cone and world z's is further from them (see referenceFrame()).
  HeadingReference ref;
  {
    const HeadingReference up{Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitY()};
    auto margin = [&](const HeadingReference& h) {
      return std::min(referenceConeMarginDeg(start.T_world_base.linear().col(2), h),
                      referenceConeMarginDeg(request.goal_normal_world, h));
    };
    if (margin(ref) < 10.0 && margin(up) > margin(ref)) ref = up;
  }
  const double psi_start = headingIn(start.T_world_base.linear(), ref);
  auto space = std::make_shared<ob::RealVectorStateSpace>(4);
  ob::RealVectorBounds bounds(4);
  const Eigen::AlignedBox3d surf = im.map.statistics().surface_bounds_world;
  for (int i = 0; i < 3; ++i) {
    double lo = std::min(p_start[i], request.goal_position_world[i]) - 1.0;
    double hi = std::max(p_start[i], request.goal_position_world[i]) + 1.0;
    if (!surf.isEmpty()) {
      lo = std::max(lo, surf.min()[i] - 0.5);
      hi = std::min(hi, surf.max()[i] + 0.5);
    }
    bounds.setLow(i, lo);
    bounds.setHigh(i, hi);
  }
  space->setBounds(bounds);  // heading bounds are set once the goal headings are known

  auto stateOf = [&](const ob::State* s, Eigen::Vector3d& p, double& psi) {
    const auto* v = s->as<ob::RealVectorStateSpace::StateType>();
    p = Eigen::Vector3d(v->values[0], v->values[1], v->values[2]);
    psi = v->values[3] / r;
  };

  const double cos_goal = std::cos(cfg.goal_normal_tolerance_deg * kPi / 180.0);
  // Goal headings. The body is four-fold symmetric, so the headings that need no turning are the
  // start's plus multiples of 90°; take the valid one nearest to the direction of travel (start to
  // goal, in the goal's tangent plane). Only when none is valid, any of 16 headings.
  std::vector<double> goal_psis;
  const Eigen::Vector3d n_goal = request.goal_normal_world.normalized();
  auto goalOk = [&](double psi) {
    const auto T = im.bodyPose(request.goal_position_world, psi, nullptr, ref);
    if (!T || T->linear().col(2).dot(n_goal) < cos_goal) return false;
    return im.bodyStateValid(request.goal_position_world, psi, ref);
  };
  auto wrap = [](double a) { return std::atan2(std::sin(a), std::cos(a)); };
  double turn_free_nearest = psi_start;
  {
    Eigen::Vector3d travel = request.goal_position_world - p_start;
    travel -= travel.dot(n_goal) * n_goal;
    double psi_travel = psi_start;
    if (travel.norm() > 1e-6) {
      const auto Tg = im.bodyPose(request.goal_position_world, 0.0, nullptr, ref);
      if (Tg) {
        const Eigen::Vector3d x0 = Tg->linear().col(0), t_y = Tg->linear().col(1);
        psi_travel = std::atan2(travel.dot(t_y), travel.dot(x0));
      }
    }
    std::vector<double> turn_free;
    for (int k = 0; k < 4; ++k) turn_free.push_back(wrap(psi_start + k * kPi / 2));
    std::sort(turn_free.begin(), turn_free.end(), [&](double a, double b) {
      return std::abs(wrap(a - psi_travel)) < std::abs(wrap(b - psi_travel));
    });
    turn_free_nearest = turn_free.front();
    for (double psi : turn_free) {
      if (goalOk(psi)) {
        goal_psis.push_back(psi);
        break;
      }
    }
    for (int k = 0; goal_psis.empty() && k < 16; ++k) {
      const double psi = -kPi + 2.0 * kPi * k / 16;
      if (goalOk(psi)) goal_psis.push_back(psi);
    }
  }
  if (goal_psis.empty()) {
    // Why not, at the turn-free heading nearest the direction of travel.
    const double psi = turn_free_nearest;
    const auto T = im.bodyPose(request.goal_position_world, psi, nullptr, ref);
    std::string why = im.bodyStateProblem(request.goal_position_world, psi, ref);
    if (why.empty() && T)
      why = "its normal is " +
            std::to_string(static_cast<int>(std::lround(
                std::acos(std::clamp(T->linear().col(2).dot(n_goal), -1.0, 1.0)) * 180.0 / kPi))) +
            " deg from the goal's";
    return finish(PlanStatus::kInvalidGoal,
                  "no body pose at the goal with its normal within " +
                      std::to_string(cfg.goal_normal_tolerance_deg) +
                      " deg of the goal's where the body is free and every leg can stand (at the "
                      "heading of travel: " +
                      why + ")");
  }
  // Headings between the start's and the goal's, widened by heading_window_rad: the body is
  // four-fold symmetric, so turning more is never needed to reach a turn-free goal heading.
  {
    double lo = psi_start, hi = psi_start;
    for (double psi : goal_psis) {
      const double g = psi_start + wrap(psi - psi_start);
      lo = std::min(lo, g);
      hi = std::max(hi, g);
    }
    bounds.setLow(3, (lo - cfg.heading_window_rad) * r);
    bounds.setHigh(3, (hi + cfg.heading_window_rad) * r);
    space->setBounds(bounds);
  }
  if (!im.bodyStateValid(p_start, psi_start, ref)) {
    return finish(PlanStatus::kInvalidStart,
                  "the body pose the surface normal field gives at the start is not valid (body "
                  "collides or a leg finds no foothold)");
  }

  bool out_of_time = false;
  std::optional<FootholdPlan> fallback;  // a plan with a transition over the bound
  int fallback_attempts_left = 0;
  for (int attempt = 0; attempt < cfg.max_body_paths; ++attempt) {
    if (secondsSince(t0) >= cfg.time_budget_s) {
      out_of_time = true;
      result.wall_clock_guard = true;
      break;
    }
    og::SimpleSetup ss(space);
    ss.setStateValidityChecker([&](const ob::State* s) {
      Eigen::Vector3d p;
      double psi;
      stateOf(s, p, psi);
      return im.bodyStateValid(p, psi, ref);
    });
    const auto si = ss.getSpaceInformation();
    si->setStateValidityCheckingResolution(cfg.validity_resolution_m / space->getMaximumExtent());
    const std::shared_ptr<ob::Planner> planner = makePlanner(cfg.planner, si, cfg.ompl_range_m);
    ss.setPlanner(planner);
    // Optimising planners report their best cost as a progress property (inf before a solution);
    // they hand a path to the problem definition only when they stop.
    const auto properties = planner->getPlannerProgressProperties();
    const auto best_cost = properties.find("best cost DOUBLE");
    ob::ScopedState<ob::RealVectorStateSpace> s0(space);
    s0[0] = p_start.x();
    s0[1] = p_start.y();
    s0[2] = p_start.z();
    s0[3] = psi_start * r;
    ss.setStartState(s0);
    auto goal = std::make_shared<ob::GoalStates>(si);
    for (double psi : goal_psis) {
      // The copy of the heading nearest to the start's, so that the body does not turn a circle.
      {
        const double v = (psi_start + wrap(psi - psi_start)) * r;
        if (v < bounds.low[3] || v > bounds.high[3]) continue;
        ob::ScopedState<ob::RealVectorStateSpace> g(space);
        g[0] = request.goal_position_world.x();
        g[1] = request.goal_position_world.y();
        g[2] = request.goal_position_world.z();
        g[3] = v;
        goal->addState(g);
      }
    }
    ss.setGoal(goal);
    const auto tb = Clock::now();
    {
      // Bounded by iterations, not seconds, so that the path does not depend on the machine's
      // load: at most body_path_iterations, and optimising planners stop
      // body_path_refine_iterations after their first exact solution (the crawl needs a path near
      // the surfaces, not the shortest one). The wall-clock budget is the last guard.
      const ob::ProblemDefinitionPtr pdef = ss.getProblemDefinition();
      long iterations = 0;
      std::optional<long> first_solution;
      ss.solve(ob::PlannerTerminationCondition([&] {
        ++iterations;
        if (iterations > cfg.body_path_iterations) return true;
        if (secondsSince(t0) >= cfg.time_budget_s) {
          result.wall_clock_guard = true;
          return true;
        }
        const bool solved = best_cost != properties.end()
                                ? std::isfinite(std::strtod(best_cost->second().c_str(), nullptr))
                                : pdef->hasExactSolution();
        if (!solved) return false;
        if (!first_solution) first_solution = iterations;
        return iterations - *first_solution >= cfg.body_path_refine_iterations;
      }));
      result.body_path_iterations += iterations;
    }
    result.body_path_time_s += secondsSince(tb);
    ++result.body_paths;
    if (!ss.haveExactSolutionPath()) {
      if (result.wall_clock_guard) out_of_time = true;
      if (out_of_time) break;
      continue;  // another attempt (fresh tree)
    }
    {
      int rounds = 0;
      ss.simplifySolution(ob::PlannerTerminationCondition([&] {
        if (++rounds > cfg.simplify_iterations) return true;
        if (secondsSince(t0) < cfg.time_budget_s) return false;
        result.wall_clock_guard = true;
        return true;
      }));
    }
    og::PathGeometric path = ss.getSolutionPath();
    // Dense body poses along the path.
    std::vector<Eigen::Isometry3d> poses;
    for (size_t i = 0; i + 1 < path.getStateCount(); ++i) {
      Eigen::Vector3d pa, pb;
      double qa, qb;
      stateOf(path.getState(i), pa, qa);
      stateOf(path.getState(i + 1), pb, qb);
      const int n =
          std::max(1, static_cast<int>(std::ceil(std::hypot((pb - pa).norm(), (qb - qa) * r) /
                                                 cfg.path_step_m)));
      for (int k = 0; k < n; ++k) {
        const double t = static_cast<double>(k) / n;
        const auto T = im.bodyPose(pa + t * (pb - pa), qa + t * (qb - qa), nullptr, ref);
        if (T) poses.push_back(*T);
      }
    }
    {
      Eigen::Vector3d pe;
      double qe;
      stateOf(path.getState(path.getStateCount() - 1), pe, qe);
      const auto T = im.bodyPose(pe, qe, nullptr, ref);
      if (T) poses.push_back(*T);
    }
    result.body_path_world = poses;
    planner_detail::CrawlOutcome crawl =
        planner_detail::crawlAlongPath(im.world, im.stability, start, poses, request.gravity_world,
                                       cfg, t0, result.rejected, fallback.has_value());
    result.search += crawl.stats;
    if (cfg.trace) {
      result.trace.push_back("body path " + std::to_string(result.body_paths) + ": " +
                             std::to_string(poses.size()) + " poses");
      result.trace.insert(result.trace.end(), crawl.trace.begin(), crawl.trace.end());
    }
    if (crawl.ok) {
      crawl.plan.body_path_world = poses;
      if (cfg.max_transition_steps <= 0 || crawl.longest_transition <= cfg.max_transition_steps) {
        result.plan = std::move(crawl.plan);
        return finish(PlanStatus::kFound, "");
      }
      // Found only with a transition over the bound: kept, while a few more body paths are
      // searched with the bound.
      if (!fallback) {
        if (cfg.trace)
          result.trace.push_back("found with a transition of " +
                                 std::to_string(crawl.longest_transition) +
                                 " steps; looking for one within the bound along other body paths");
        fallback = std::move(crawl.plan);
        fallback_attempts_left = 2;
      }
      continue;
    }
    if (fallback && --fallback_attempts_left <= 0) break;
    result.plan = std::move(crawl.plan);  // the partial sequence, for pictures
    result.plan.body_path_world = poses;
    if (crawl.out_of_time) {
      out_of_time = true;
      result.wall_clock_guard = true;
      result.message = crawl.reason;
      break;
    }
    result.message = crawl.reason;
  }
  if (fallback) {
    result.plan = std::move(*fallback);
    result.body_path_world = result.plan.body_path_world;
    return finish(PlanStatus::kFound, "");
  }
  if (out_of_time && result.body_paths == 0)
    return finish(PlanStatus::kTimeout, "time budget spent before a body path was planned");
  if (out_of_time && !result.body_path_world.empty())
    return finish(PlanStatus::kTimeout,
                  "time budget spent in the foothold search: " + result.message);
  const std::string why = result.body_path_world.empty()
                              ? "no body path found by " + cfg.planner + " in " +
                                    std::to_string(result.body_paths) + " attempt(s)"
                              : "no foothold sequence along " + std::to_string(result.body_paths) +
                                    " body path(s): " + result.message;
  return finish(PlanStatus::kNoPath, why);
}

PlanRequest makePlanRequest(const Scene& scene, const SurfaceMap& map, const RobotModel& robot,
                            const std::string& start_name, const std::string& goal_name) {
  const SceneStance* stance = start_name.empty()
                                  ? (scene.stances.empty() ? nullptr : &scene.stances.front())
                                  : scene.findStance(start_name);
  if (!stance) throw InputError(scene.source_file + ": no stance named '" + start_name + "'");
  const SceneGoal* goal = goal_name.empty() ? (scene.goals.empty() ? nullptr : &scene.goals.front())
                                            : scene.findGoal(goal_name);
  if (!goal)
    throw InputError(scene.source_file + ": no goal" +
                     (goal_name.empty() ? std::string() : " named '" + goal_name + "'"));
  PlanRequest req;
  req.gravity_world = scene.gravity_world;
  req.goal_position_world = goal->base_position_world;
  req.goal_normal_world = goal->base_normal_world.normalized();
  req.goal_tolerance_m = goal->tolerance_m;
  req.start.T_world_base.linear() = stance->R_world_base.normalized().toRotationMatrix();
  req.start.T_world_base.translation() = stance->base_position_world;
  const auto nominal = robot.nominalFeet_base();
  const Eigen::Vector3d n_body = req.start.T_world_base.linear().col(2);
  const Eigen::Vector3d& p_base = stance->base_position_world;
  const double radius = 2.0 * map.resolution();
  std::vector<SurfaceVoxel> near;
  for (int i = 0; i < kNumLegs; ++i) {
    Foothold& f = req.start.feet[i];
    f.p_world = stance->feet_world ? (*stance->feet_world)[i] : req.start.T_world_base * nominal[i];
    f.n_world = n_body;
    // The map tells the surface under the foot: the nearest voxel (by centre) whose surface faces
    // the body. A plate of 1-2 voxels' thickness has its far face as close to the foot as the near
    // one, and a voxel holding both faces keeps one of them; the far face's normal points away
    // from the base. Without any surface voxel the foot stands on nothing.
    map.surfaceVoxels(Eigen::AlignedBox3d(f.p_world - Eigen::Vector3d::Constant(radius),
                                          f.p_world + Eigen::Vector3d::Constant(radius)),
                      near);
    const SurfaceVoxel* best = nullptr;
    double best_d = std::numeric_limits<double>::infinity();
    int facing_away = 0;
    for (const SurfaceVoxel& v : near) {
      const double d = (v.center_world - f.p_world).norm();
      if (!v.hasNormal() || d > radius) continue;
      if (v.n_world.dot(p_base - v.surface_point_world) <= 0.0) {
        ++facing_away;
        continue;
      }
      if (d < best_d) {
        best_d = d;
        best = &v;
      }
    }
    if (best) {
      f.n_world = best->n_world;
      f.surface_id = map.resolvePlaneId(best->plane_id);
      if (!stance->feet_world)
        f.p_world -= best->n_world.dot(f.p_world - best->surface_point_world) * best->n_world;
      f.quality = best->quality;
    } else if (facing_away > 0) {
      const Eigen::Vector3d& p = f.p_world;
      throw InputError(scene.source_file + ": stance '" + stance->name + "': foot " +
                       toString(kAllLegs[i]) + " at (" + std::to_string(p.x()) + ", " +
                       std::to_string(p.y()) + ", " + std::to_string(p.z()) + "): the " +
                       std::to_string(facing_away) + " surface voxel(s) of the map within " +
                       std::to_string(radius) +
                       " m all face away from the base (the far side of a plate?); no surface "
                       "for the foot to stand on");
    } else {
      f.quality = 0.0;
    }
  }
  req.start.q = robot.nominalJoints();
  return req;
}

}  // namespace ferroclimb

#include "ferroclimb/foothold_planner/plan_checker.h"

#include "ferroclimb/core/pad_landing.h"
#include "ferroclimb/core/swing_path.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <sstream>
#include <tuple>

namespace ferroclimb {
namespace {

constexpr double kPi = 3.14159265358979323846;

std::string fmt(const Eigen::Vector3d& v) {
  std::ostringstream o;
  o.precision(3);
  o << "(" << v.x() << ", " << v.y() << ", " << v.z() << ")";
  return o.str();
}

class Checker {
 public:
  Checker(const SceneMesh& mesh, const RobotModel& robot, const PlanCheckConfig& config)
      : mesh_(mesh), robot_(robot), config_(config), stability_(robot, config.stability) {
    report_.min_stability_margin = report_.min_adhesion_margin =
        std::numeric_limits<double>::infinity();
  }

  void issue(int step, const std::string& what) {
    if (static_cast<int>(report_.issues.size()) < config_.max_issues)
      report_.issues.push_back({step, what});
  }

  // The true surface under a foot: quality, or nullopt (and an issue) if the foot is not on it.
  std::optional<double> trueQuality(int step, Leg leg, const Foothold& f) {
    const SurfacePoint sp = mesh_.closestPoint(f.p_world);
    const double d = (sp.point_world - f.p_world).norm();
    if (d > config_.contact_tolerance_m) {
      issue(step, "foot " + toString(leg) + " at " + fmt(f.p_world) + " is " + std::to_string(d) +
                      " m off the structure");
      return std::nullopt;
    }
    const double angle =
        std::acos(std::clamp(sp.normal_world.dot(f.n_world.normalized()), -1.0, 1.0));
    if (angle > config_.normal_tolerance_deg * kPi / 180.0) {
      issue(step, "foot " + toString(leg) + " at " + fmt(f.p_world) + ": normal " + fmt(f.n_world) +
                      " differs from the surface's " + fmt(sp.normal_world));
      return std::nullopt;
    }
    const PadSurface pad = underPad(sp);
    const double radius = robot_.magnet().pad_radius_m;
    const double overhang = radius - pad.support_m;
    if (overhang > robot_.magnet().pad_overhang_m + 1e-9) {
      char what[160];
      std::snprintf(what, sizeof what,
                    ": its pad hangs %.1f cm over the edge of its face (at most %.1f cm; a pad "
                    "on less than itself rolls off)",
                    100.0 * overhang, 100.0 * robot_.magnet().pad_overhang_m);
      issue(step, "foot " + toString(leg) + " at " + fmt(f.p_world) + what);
      return std::nullopt;
    }
    return pad.quality;
  }

  struct PadSurface {
    double quality = 0.0;
    /// How far the face under the pad reaches from its centre in the direction it reaches least
    /// (the distance from the centre to the edge of the supported part's convex hull), at most
    /// pad_radius_m: negative if the centre is outside it.
    double support_m = 0.0;
  };

  // The truth the planner must not exceed: the lowest adhesion factor of the structure under the
  // whole magnet pad (a disc of pad_radius_m on the foot's tangent plane, 3 mm apart), counting
  // the points that touch a face within 30° of the foot's (a pad beside a concave corner does
  // not lie on the other wall; a pad over a plate's edge is not derated for the overhang).
  //
  // The pad's support from the same samples: the points within 3 mm of a face within 30° of the
  // foot's, or inside the structure (a pad beside a concave corner is blocked, not unsupported;
  // the pad's room keeps it clear of such walls anyway). The supported part's convex hull reaches
  // min over directions u of max over its points of u·(x - centre) from the centre, 32 directions
  // (a hull edge between two of them is at most 0.5 % nearer).
  PadSurface underPad(const SurfacePoint& foot) {
    const Eigen::Vector3d& n = foot.normal_world;
    const auto key = std::make_tuple(foot.point_world.x(), foot.point_world.y(),
                                     foot.point_world.z(), n.x(), n.y(), n.z());
    const auto cached = pad_surface_.find(key);
    if (cached != pad_surface_.end()) return cached->second;
    const AdhesionModel& adhesion = robot_.adhesion();
    const Condition* c = foot.condition ? &*foot.condition : nullptr;
    double lowest = adhesion.factor(foot.material, c);
    const double radius = robot_.magnet().pad_radius_m;
    const Eigen::Vector3d t1 = n.unitOrthogonal(), t2 = n.cross(t1);
    const int steps = static_cast<int>(std::ceil(radius / 0.003));
    const double cos_face = std::cos(30.0 * kPi / 180.0);
    constexpr int kDirections = 32;
    std::array<double, kDirections> reach;
    reach.fill(-std::numeric_limits<double>::infinity());
    for (int i = -steps; i <= steps; ++i) {
      for (int j = -steps; j <= steps; ++j) {
        const double a = radius * i / steps, b = radius * j / steps;
        if (a * a + b * b > radius * radius) continue;
        const Eigen::Vector3d x = foot.point_world + a * t1 + b * t2;
        const SurfacePoint sp = mesh_.closestPoint(x);
        const bool on_face =
            (sp.point_world - x).norm() <= 0.003 && sp.normal_world.dot(n) >= cos_face;
        if (on_face) {
          const Condition* ci = sp.condition ? &*sp.condition : nullptr;
          lowest = std::min(lowest, adhesion.factor(sp.material, ci));
        }
        if (!on_face && !mesh_.inside(x)) continue;
        for (int k = 0; k < kDirections; ++k) {
          const double phi = 2.0 * kPi * k / kDirections;
          reach[k] = std::max(reach[k], a * std::cos(phi) + b * std::sin(phi));
        }
      }
    }
    const PadSurface out{lowest, *std::min_element(reach.begin(), reach.end())};
    pad_surface_[key] = out;
    return out;
  }

  // IK on a branch near q_prev (if given) with limits and tilt; nullopt if none. With
  // `lift_off_q` (a swing's target): only on the branch of the joints the leg lifted off with.
  std::optional<Eigen::Vector3d> legJoints(const Eigen::Isometry3d& T, Leg leg, const Foothold& f,
                                           const std::optional<Eigen::Vector3d>& q_prev,
                                           std::string& why,
                                           const std::optional<Eigen::Vector3d>& lift_off_q = {}) {
    const LegKinematics& kin = robot_.leg(leg);
    const Eigen::Matrix3d Rt = T.linear().transpose();
    const Eigen::Vector3d n_base = Rt * f.n_world.normalized();
    const IkResult ik = kin.inverseFoot(Rt * (f.p_world - T.translation()), n_base);
    std::optional<Eigen::Vector3d> best;
    double best_d = std::numeric_limits<double>::infinity();
    bool any_in_limits = false;
    for (const IkSolution& s : ik.solutions) {
      // The joint limits less the margin the MPC's barrier keeps (LegGeometry).
      if (lift_off_q && !kin.sameBranch(*lift_off_q, s)) continue;
      if (!kin.withinPlanningLimits(s.q)) continue;
      any_in_limits = true;
      if (kin.ankleTilt_rad(s.q, n_base) > kin.geometry().ankle_tilt_limit_rad) continue;
      const double d = q_prev ? (s.q - *q_prev).norm() : 0.0;
      if (d < best_d) {
        best_d = d;
        best = s.q;
      }
    }
    if (!best) {
      why = ik.solutions.empty() ? "out of reach"
            : any_in_limits      ? "ankle tilt beyond its limit"
                                 : "out of joint limits (less their planning margin)";
      if (lift_off_q) why += " on the IK branch the leg lifts off with";
      return std::nullopt;
    }
    if (q_prev && best_d > config_.max_joint_jump_rad) {
      why = "joint jump of " + std::to_string(best_d) + " rad (IK branch switch)";
      return std::nullopt;
    }
    return best;
  }

  // The leg's collision shapes (the simulator's: LegKinematics::collisionShapes_base) clear of
  // the structure: each capsule's axis sampled every 5 mm at least its radius from the surface
  // (between samples a 15 mm capsule dips in by at most 0.2 mm), outside the solids, and not
  // crossing a surface.
  bool legClear(const Eigen::Isometry3d& T, Leg leg, const Eigen::Vector3d& q) const {
    const LegKinematics& kin = robot_.leg(leg);
    for (const LegCollisionShape& c : kin.collisionShapes_base(q)) {
      const Eigen::Vector3d a = T * c.a, b = T * c.b;
      if (mesh_.segmentIntersects(a, b)) return false;
      const int n = std::max(1, static_cast<int>(std::ceil((b - a).norm() / 0.005)));
      for (int k = 0; k <= n; ++k) {
        const Eigen::Vector3d p = a + (b - a) * (static_cast<double>(k) / n);
        if (mesh_.inside(p) ||
            mesh_.distance(p) < c.radius_m + kin.geometry().collision_clearance_m)
          return false;
      }
    }
    return true;
  }

  // Room for the pad of a foot standing on `f` in any orientation on its passive ankle: no point
  // of the structure more than RobotModel::kPadRoomFloor_m above f's plane within
  // RobotModel::padReach_m() of the ankle (the planner's MapWorld::padRoom, against the scene
  // itself). The ball is sampled every centimetre; the structure's point nearest each sample is
  // tested (exact points, so nothing is rejected that is not in the way).
  bool padRoom(const Foothold& f) const {
    const Eigen::Vector3d n = f.n_world.normalized();
    const Eigen::Vector3d ankle = f.p_world + robot_.legGeometry().foot_length_m * n;
    const double reach = robot_.padReach_m(), step = 0.01;
    const int k = static_cast<int>(std::ceil(reach / step));
    auto in_the_way = [&](const Eigen::Vector3d& p) {
      return (p - ankle).norm() < reach && n.dot(p - f.p_world) > RobotModel::kPadRoomFloor_m;
    };
    for (int x = -k; x <= k; ++x) {
      for (int y = -k; y <= k; ++y) {
        for (int z = -k; z <= k; ++z) {
          const Eigen::Vector3d q = ankle + step * Eigen::Vector3d(x, y, z);
          if (!in_the_way(q)) continue;
          if (mesh_.inside(q) || in_the_way(mesh_.closestPoint(q).point_world)) return false;
        }
      }
    }
    return true;
  }

  bool bodyClear(const Eigen::Isometry3d& T) const {
    const Eigen::Vector3d h = 0.5 * robot_.bodySize_m();
    if (mesh_.inside(T.translation())) return false;
    std::array<Eigen::Vector3d, 8> c;
    for (int i = 0; i < 8; ++i)
      c[i] = T * Eigen::Vector3d((i & 1) ? h.x() : -h.x(), (i & 2) ? h.y() : -h.y(),
                                 (i & 4) ? h.z() : -h.z());
    for (int i = 0; i < 8; ++i) {
      for (int b : {1, 2, 4}) {
        if (!(i & b) && mesh_.segmentIntersects(c[i], c[i | b])) return false;
      }
      if (mesh_.segmentIntersects(c[i], c[7 - i])) return false;  // body diagonals
    }
    return true;
  }

  // Verifies a support (the legs in `support` standing on `feet`) at body pose T.
  bool support(int step, const Eigen::Isometry3d& T, const std::array<Foothold, kNumLegs>& feet,
               const std::array<bool, kNumLegs>& support,
               std::array<std::optional<Eigen::Vector3d>, kNumLegs>& q_prev,
               const Eigen::Vector3d& gravity, int magnetising = -1) {
    ++report_.poses_checked;
    if (!bodyClear(T)) {
      issue(step, "body at " + fmt(T.translation()) + " collides with the structure");
      return false;
    }
    std::array<Eigen::Vector3d, kNumLegs> q = robot_.nominalJoints();
    std::array<FootContact, kNumLegs> contacts;
    for (int i = 0; i < kNumLegs; ++i) {
      if (!support[i]) {
        if (q_prev[i]) q[i] = *q_prev[i];
        continue;
      }
      const Leg leg = kAllLegs[i];
      const auto quality = trueQuality(step, leg, feet[i]);
      if (!quality) return false;
      std::string why;
      const auto qi = legJoints(T, leg, feet[i], q_prev[i], why);
      if (!qi) {
        issue(step,
              "leg " + toString(leg) + " with the body at " + fmt(T.translation()) + ": " + why);
        return false;
      }
      if (!legClear(T, leg, *qi)) {
        issue(step, "leg " + toString(leg) + " with the body at " + fmt(T.translation()) +
                        " collides with the structure");
        return false;
      }
      q[i] = *qi;
      q_prev[i] = *qi;
      contacts[i] = {feet[i].p_world, feet[i].n_world.normalized(), *quality};
      if (i == magnetising) contacts[i] = landedUnmagnetised(contacts[i], robot_.magnet());
    }
    const StaticStabilityResult r = stability_.evaluate(T, q, contacts, support, gravity);
    if (!r.feasible) {
      const std::string landed = magnetising >= 0 ? " with " + toString(kAllLegs[magnetising]) +
                                                        " pressed and its magnet not yet on"
                                                  : "";
      issue(step, "body at " + fmt(T.translation()) + ": no static force distribution holds it" +
                      landed + " (" + toString(r.failure) + ", stability margin " +
                      std::to_string(r.stability_margin) + ")");
      return false;
    }
    report_.min_stability_margin = std::min(report_.min_stability_margin, r.stability_margin);
    report_.min_adhesion_margin = std::min(report_.min_adhesion_margin, r.adhesion_margin);
    return true;
  }

  bool shift(int step, const Eigen::Isometry3d& a, const Eigen::Isometry3d& b,
             const std::array<Foothold, kNumLegs>& feet,
             std::array<std::optional<Eigen::Vector3d>, kNumLegs>& q_prev,
             const Eigen::Vector3d& gravity, int magnetising = -1) {
    const double dist = (b.translation() - a.translation()).norm();
    const double angle = Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle();
    const int n =
        std::max(1, static_cast<int>(std::ceil(std::max(dist / 0.01, angle / (2.0 * kPi / 180)))));
    for (int k = 0; k <= n; ++k) {
      if (!support(step, interpolateBodyPose(a, b, static_cast<double>(k) / n), feet,
                   {true, true, true, true}, q_prev, gravity, magnetising))
        return false;
    }
    return true;
  }

  // The swing as the gait executes it (core/swing_path.h), every centimetre: reachable within
  // the planning limits, the leg's shapes and the foot (held along the tibia by the ankle's
  // springs; its axis short of the face by kSwingFootShort_m, as the planner) clear of the
  // structure.
  bool swing(int step, const PlanStep& s, const Eigen::Vector3d& touchdown_ankle_world,
             double clearance, const std::optional<Eigen::Vector3d>& lift_off_q) {
    const double L = robot_.legGeometry().foot_length_m;
    const LegKinematics& kin = robot_.leg(s.leg);
    // It ends where the tilted pad touches down, short of the foothold (landing() below).
    const SwingPath path(s.from.p_world + L * s.from.n_world.normalized(), s.from.n_world,
                         touchdown_ankle_world, s.to.n_world, clearance);
    const Eigen::Isometry3d Tinv = s.T_world_base.inverse();
    const int n = path.samplesFor(0.01);
    Eigen::Vector3d prev = path.point(0.0);
    for (int k = 0; k <= n; ++k) {
      const Eigen::Vector3d x = path.point(static_cast<double>(k) / n);
      if (k > 0 && mesh_.segmentIntersects(prev, x)) {
        issue(step, "swing of " + toString(s.leg) + " from " + fmt(prev) + " to " + fmt(x) +
                        " passes through the structure");
        return false;
      }
      prev = x;
      const IkResult ik =
          lift_off_q ? kin.inverseOnBranch(Tinv * x, *lift_off_q) : kin.inverse(Tinv * x);
      if (ik.status != IkStatus::kOk || !kin.withinPlanningLimits(ik.q)) {
        issue(step, "swing of " + toString(s.leg) + ": ankle at " + fmt(x) + " " +
                        (ik.status != IkStatus::kOk
                             ? toString(ik.status)
                             : std::string("within the joint limits' planning margin")));
        return false;
      }
      if (!legClear(s.T_world_base, s.leg, ik.q)) {
        issue(step, "swing of " + toString(s.leg) + ": with the ankle at " + fmt(x) +
                        " the leg hits the structure");
        return false;
      }
      const Eigen::Vector3d d = s.T_world_base.linear() * kin.tibiaDirection_base(ik.q);
      if (mesh_.segmentIntersects(x, x + std::max(0.0, L - kSwingFootShort_m) * d)) {
        issue(step, "swing of " + toString(s.leg) + ": with the ankle at " + fmt(x) +
                        " the foot hits the structure");
        return false;
      }
    }
    return true;
  }

  // The foot lands along its tibia (the ankle's springs), short of the foothold, and its pad is
  // rolled flat onto it (core/pad_landing.h): at the step's body pose the leg must reach the
  // touchdown within the planning limits, the pad meeting the surface within
  // LegGeometry::landing_tilt_limit_rad. The touchdown, where the leg reaches it (the swing is
  // checked to there); none where the stance on the foothold has no IK (the stance check after
  // the step reports that).
  // The swing keeps the IK branch the leg lifted off with (`lift_off_q`, its joints at the step's
  // body pose): the controller's IK follows the leg from where it is. `q_landed`: the stance's
  // joints on the foothold on that branch.
  std::optional<PadLanding> landing(int step, const PlanStep& s,
                                    const std::optional<Eigen::Vector3d>& lift_off_q,
                                    std::optional<Eigen::Vector3d>& q_landed) {
    const LegKinematics& kin = robot_.leg(s.leg);
    std::string why;
    const auto q = legJoints(s.T_world_base, s.leg, s.to, std::nullopt, why, lift_off_q);
    q_landed = q;
    if (!q) {
      if (lift_off_q) {
        issue(step,
              "foot " + toString(s.leg) + " cannot stand on " + fmt(s.to.p_world) + ": " + why);
      }
      return std::nullopt;
    }
    if (!padRoom(s.to)) {
      char reach[32];
      std::snprintf(reach, sizeof reach, "%.1f", robot_.padReach_m() * 100.0);
      issue(step, "foot " + toString(s.leg) + " on " + fmt(s.to.p_world) +
                      ": the structure comes within its pad's reach (" + reach +
                      " cm of the ankle: a pad swinging on the passive ankle would touch it)");
    }
    const PadLanding touchdown = padLanding(kin, s.T_world_base, s.to.p_world, s.to.n_world,
                                            robot_.magnet().pad_radius_m, *q);
    if (!touchdown.ok || !kin.withinPlanningLimits(touchdown.q)) {
      issue(step, "foot " + toString(s.leg) + ": the leg does not reach the touchdown of " +
                      fmt(s.to.p_world) + " within the joint limits' planning margin");
      return std::nullopt;
    }
    const double limit = kin.geometry().landing_tilt_limit_rad;
    if (touchdown.tilt_rad > limit + 1e-9) {
      issue(step, "foot " + toString(s.leg) + " lands tilted by " +
                      std::to_string(touchdown.tilt_rad * 180.0 / kPi) + " deg (limit " +
                      std::to_string(limit * 180.0 / kPi) + ")");
    }
    return touchdown;
  }

  PlanCheckReport run(const FootholdPlan& plan, const std::optional<PlanGoal>& goal) {
    const Eigen::Vector3d gravity = mesh_.scene().gravity_world;
    if (const std::string e = plan.consistencyError(); !e.empty()) {
      issue(-1, "inconsistent plan: " + e);
      return finish();
    }
    std::array<std::optional<Eigen::Vector3d>, kNumLegs> q_prev;
    const auto& st = plan.stances;
    shift(-1, st[0].T_world_base, st[0].T_world_base, st[0].feet, q_prev, gravity);
    // A shift that starts as soon as the step before it landed carries that foot pressed, its
    // magnet still switching on; after a step marked magnetise_before_shift the body waits.
    auto magnetising = [&](size_t step) {
      if (step == 0) return -1;
      const PlanStep& landed = plan.steps[step - 1];
      return landed.magnetise_before_shift ? -1 : index(landed.leg);
    };
    for (size_t k = 0; k < plan.steps.size(); ++k) {
      const PlanStep& s = plan.steps[k];
      const int ki = static_cast<int>(k);
      shift(ki, st[k].T_world_base, s.T_world_base, st[k].feet, q_prev, gravity, magnetising(k));
      std::array<bool, kNumLegs> three = {true, true, true, true};
      three[index(s.leg)] = false;
      support(ki, s.T_world_base, st[k].feet, three, q_prev, gravity);
      // The swing leg comes down on the branch it lifted off with.
      const std::optional<Eigen::Vector3d> lift_off_q = q_prev[index(s.leg)];
      std::optional<Eigen::Vector3d> q_landed;
      if (const std::optional<PadLanding> touchdown = landing(ki, s, lift_off_q, q_landed)) {
        swing(ki, s, touchdown->ankle_world, plan.swingClearance_m(s), lift_off_q);
      }
      q_prev[index(s.leg)] = q_landed;
      // Landed: its pad pressed by the controller until its magnet holds, which the other feet
      // must carry (the next shift checks the stance with the four magnets on).
      support(ki, s.T_world_base, st[k + 1].feet, {true, true, true, true}, q_prev, gravity,
              index(s.leg));
    }
    const int fin = static_cast<int>(plan.steps.size());
    shift(fin, st.back().T_world_base, plan.T_world_base_final, st.back().feet, q_prev, gravity,
          magnetising(plan.steps.size()));
    if (goal) {
      const double d = (plan.T_world_base_final.translation() - goal->position_world).norm();
      if (d > goal->tolerance_m)
        issue(fin, "final body position is " + std::to_string(d) + " m from the goal");
      const double a = std::acos(std::clamp(
          plan.T_world_base_final.linear().col(2).dot(goal->normal_world.normalized()), -1.0, 1.0));
      if (a > config_.goal_normal_tolerance_deg * kPi / 180.0)
        issue(fin, "final body normal is " + std::to_string(a * 180 / kPi) + " deg off the goal's");
    }
    return finish();
  }

  PlanCheckReport finish() {
    report_.ok = report_.issues.empty();
    if (!std::isfinite(report_.min_stability_margin)) report_.min_stability_margin = 0.0;
    if (!std::isfinite(report_.min_adhesion_margin)) report_.min_adhesion_margin = 0.0;
    return report_;
  }

 private:
  const SceneMesh& mesh_;
  const RobotModel& robot_;
  const PlanCheckConfig& config_;
  StaticStabilityChecker stability_;
  PlanCheckReport report_;
  /// underPad by foot point and normal: the feet stay put over a shift's 1 cm samples.
  std::map<std::tuple<double, double, double, double, double, double>, PadSurface> pad_surface_;
};

}  // namespace

std::string PlanCheckReport::summary() const {
  std::ostringstream o;
  if (ok) {
    o << "plan valid: " << poses_checked << " body poses checked, min stability margin "
      << min_stability_margin << ", min adhesion margin " << min_adhesion_margin;
  } else if (issues.empty()) {
    o << "not checked";
  } else {
    o << "plan invalid (" << issues.size() << " issue(s)); first, at step " << issues.front().step
      << ": " << issues.front().what;
  }
  return o.str();
}

PlanCheckReport checkPlan(const SceneMesh& mesh, const RobotModel& robot, const FootholdPlan& plan,
                          const std::optional<PlanGoal>& goal, const PlanCheckConfig& config) {
  Checker c(mesh, robot, config);
  return c.run(plan, goal);
}

}  // namespace ferroclimb

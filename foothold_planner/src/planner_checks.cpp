#include "planner_checks.h"

#include "ferroclimb/core/swing_path.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>

namespace ferroclimb::planner_detail {
namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr std::array<bool, kNumLegs> kAllContinuous = {true, true, true, true};

double rotationAngle(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle();
}
}  // namespace

MapWorld::MapWorld(const RobotModel& robot, const SurfaceMap& map,
                   const FootholdPlannerConfig& config)
    : robot_(robot), map_(map), config_(config) {
  const Eigen::AlignedBox3d bounds = map.statistics().surface_bounds_world;
  if (bounds.isEmpty()) return;
  const double h = 0.5 * map.resolution();
  for (const SurfaceVoxel& v :
       map.surfaceVoxels(Eigen::AlignedBox3d(bounds.min() - Eigen::Vector3d::Constant(h),
                                             bounds.max() + Eigen::Vector3d::Constant(h)))) {
    Eigen::Vector3d t1 = Eigen::Vector3d::UnitX(), t2 = Eigen::Vector3d::UnitY();
    if (v.hasNormal()) {
      t1 = v.n_world.unitOrthogonal();
      t2 = v.n_world.cross(t1);
    }
    for (const Eigen::Vector3d& p :
         {v.surface_point_world, Eigen::Vector3d(v.surface_point_world + h * t1),
          Eigen::Vector3d(v.surface_point_world - h * t1),
          Eigen::Vector3d(v.surface_point_world + h * t2),
          Eigen::Vector3d(v.surface_point_world - h * t2)})
      surface_points_[cellOf(p)].push_back(p);
  }
  if (config.collision_plane_extension_m > 0.0) extendPlanes(config.collision_plane_extension_m);
}

namespace {

/// Distance from q to the polygon's outline and whether q lies inside it (even-odd rule).
double outlineDistance(const std::vector<Eigen::Vector2d>& poly, const Eigen::Vector2d& q,
                       bool* inside) {
  double best = std::numeric_limits<double>::infinity();
  bool in = false;
  for (size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const Eigen::Vector2d& a = poly[j];
    const Eigen::Vector2d& b = poly[i];
    if ((b.y() > q.y()) != (a.y() > q.y()) &&
        q.x() < (a.x() - b.x()) * (q.y() - b.y()) / (a.y() - b.y()) + b.x()) {
      in = !in;
    }
    const Eigen::Vector2d ab = b - a;
    const double len2 = ab.squaredNorm();
    const double t = len2 > 0.0 ? std::clamp((q - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
    best = std::min(best, (q - (a + t * ab)).norm());
  }
  *inside = in;
  return best;
}

}  // namespace

void MapWorld::extendPlanes(double extension_m) {
  // Every planar patch continues beyond its seen outline, up to extension_m, wherever the map has
  // not seen the space its plane passes through: there it is an obstacle to the legs and the body
  // (never a foothold; those come from the map's surface voxels).
  const double step = map_.resolution();
  for (const SurfacePatch& patch : map_.extractPatches()) {
    if (patch.boundary_world.size() < 3) continue;
    const Eigen::Vector3d n = patch.n_world.normalized();
    const Eigen::Vector3d u = n.unitOrthogonal();
    const Eigen::Vector3d v = n.cross(u);
    const Eigen::Vector3d o = patch.centroid_world - (n.dot(patch.centroid_world) + patch.d) * n;
    std::vector<Eigen::Vector2d> outline;
    Eigen::AlignedBox2d box;
    for (const Eigen::Vector3d& p : patch.boundary_world) {
      outline.emplace_back(u.dot(p - o), v.dot(p - o));
      box.extend(outline.back());
    }
    box.min().array() -= extension_m;
    box.max().array() += extension_m;
    for (double a = box.min().x(); a <= box.max().x(); a += step) {
      for (double b = box.min().y(); b <= box.max().y(); b += step) {
        bool inside = false;
        const double d = outlineDistance(outline, Eigen::Vector2d(a, b), &inside);
        if (inside || d > extension_m) continue;
        const Eigen::Vector3d p = o + a * u + b * v;
        if (map_.occupancy(p) != SurfaceMap::Occupancy::kUnknown) continue;
        surface_points_[cellOf(p)].push_back(p);
        extension_points_ = true;
      }
    }
  }
}

Eigen::Vector3i MapWorld::cellOf(const Eigen::Vector3d& p) const {
  return (p / kSurfaceCell_m).array().floor().cast<int>();
}

LegEvaluation MapWorld::legAt(const Eigen::Isometry3d& T, Leg leg, const Foothold& f,
                              const Eigen::Vector3d* q_prev) const {
  LegEvaluation ev = legKinematics(T, leg, f, q_prev);
  if (ev.ok && !legFree(T, leg, ev.q)) {
    ev.ok = false;
    ev.reason = RejectReason::kCollision;
  }
  return ev;
}

bool MapWorld::legFree(const Eigen::Isometry3d& T, Leg leg, const Eigen::Vector3d& q) const {
  const LegKinematics& kin = robot_.leg(leg);
  const Eigen::Vector3d hip = T * kin.hipPitch_base(q);
  const Eigen::Vector3d knee = T * kin.knee_base(q);
  const Eigen::Vector3d ankle = T * kin.ankle_base(q);
  // The link axes through the map's cells (also through a solid's inside) ...
  if (!map_.segmentFree(hip, knee) || !map_.segmentFree(knee, ankle)) return false;
  // ... and the collision shapes the simulator uses (LegKinematics::collisionShapes_base) clear
  // of the surfaces' points (surface_points_).
  for (const LegCollisionShape& c : kin.collisionShapes_base(q)) {
    if (!pointsClear(T * c.a, T * c.b, c.radius_m + kin.geometry().collision_clearance_m))
      return false;
  }
  return true;
}

template <class InTheWay>
bool MapWorld::surfacePointsClear(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi,
                                  InTheWay in_the_way) const {
  const Eigen::Vector3i a = cellOf(lo), b = cellOf(hi);
  for (int x = a.x(); x <= b.x(); ++x) {
    for (int y = a.y(); y <= b.y(); ++y) {
      for (int z = a.z(); z <= b.z(); ++z) {
        const auto it = surface_points_.find(Eigen::Vector3i(x, y, z));
        if (it == surface_points_.end()) continue;
        for (const Eigen::Vector3d& p : it->second) {
          if (in_the_way(p)) return false;
        }
      }
    }
  }
  return true;
}

bool MapWorld::padRoom(const Foothold& f) const {
  const Eigen::Vector3d n = f.n_world.normalized();
  const Eigen::Vector3d ankle = f.p_world + robot_.legGeometry().foot_length_m * n;
  const double reach = robot_.padReach_m(), r2 = reach * reach;
  const Eigen::Vector3d r = Eigen::Vector3d::Constant(reach);
  return surfacePointsClear(ankle - r, ankle + r, [&](const Eigen::Vector3d& p) {
    return (p - ankle).squaredNorm() < r2 && n.dot(p - f.p_world) > RobotModel::kPadRoomFloor_m;
  });
}

bool MapWorld::padSupported(const Foothold& f) const {
  const Eigen::Vector3d n = f.n_world.normalized();
  const Eigen::Vector3d t1 = n.unitOrthogonal(), t2 = n.cross(t1);
  const double res = map_.resolution();
  const MagnetParams& magnet = robot_.magnet();
  const double rho = magnet.pad_radius_m - magnet.pad_overhang_m + res;
  // Samples 30° apart on a circle of radius rho: a bar narrower than the pad is crossed by
  // every direction but the two along it.
  constexpr int kDirections = 12;
  for (int k = 0; k < kDirections; ++k) {
    const double phi = 2.0 * kPi * k / kDirections;
    const Eigen::Vector3d p = f.p_world + rho * (std::cos(phi) * t1 + std::sin(phi) * t2);
    if (map_.occupancy(p - 0.25 * res * n) == SurfaceMap::Occupancy::kFree &&
        map_.occupancy(p - 0.75 * res * n) == SurfaceMap::Occupancy::kFree)
      return false;
  }
  return true;
}

bool MapWorld::pointsClear(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                           double radius_m) const {
  const Eigen::Vector3d ab = b - a;
  const double len2 = ab.squaredNorm(), r2 = radius_m * radius_m;
  const Eigen::Vector3d r = Eigen::Vector3d::Constant(radius_m);
  return surfacePointsClear(a.cwiseMin(b) - r, a.cwiseMax(b) + r, [&](const Eigen::Vector3d& p) {
    const double t = len2 > 0.0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
    return (a + t * ab - p).squaredNorm() < r2;
  });
}

LegEvaluation MapWorld::legKinematics(const Eigen::Isometry3d& T, Leg leg, const Foothold& f,
                                      const Eigen::Vector3d* q_prev,
                                      const Eigen::Vector3d* lift_off_q) const {
  LegEvaluation ev;
  const LegKinematics& kin = robot_.leg(leg);
  const Eigen::Matrix3d Rt = T.linear().transpose();
  const Eigen::Vector3d n_base = Rt * f.n_world;
  const Eigen::Vector3d p_base = Rt * (f.p_world - T.translation());
  const IkResult ik = kin.inverseFoot(p_base, n_base);
  if (ik.status != IkStatus::kOk) {
    ev.reason = RejectReason::kUnreachable;
    return ev;
  }
  // Branches the planner may use: within the joint limits less the MPC's barrier margin.
  auto usable = [&](const IkSolution& s) {
    return s.within_limits && kin.withinPlanningLimits(s.q) &&
           (!lift_off_q || kin.sameBranch(*lift_off_q, s));
  };
  const double limit = kin.geometry().ankle_tilt_limit_rad;
  const Eigen::Vector3d* chosen = nullptr;
  double tilt = 0.0;
  bool tilt_only = false;
  if (q_prev) {
    // A leg in stance keeps its branch: the valid solution nearest to where it was.
    double best = std::numeric_limits<double>::infinity();
    for (const IkSolution& s : ik.solutions) {
      if (!usable(s)) continue;
      const double t = kin.ankleTilt_rad(s.q, n_base);
      if (t > limit) {
        tilt_only = true;
        continue;
      }
      const double d = (s.q - *q_prev).norm();
      if (d < best) {
        best = d;
        chosen = &s.q;
        tilt = t;
      }
    }
    if (chosen && best > config_.max_joint_jump_rad) chosen = nullptr, tilt_only = false;
  } else {
    // The preferred branch first (IkResult::q), then any other usable one whose tilt is fine.
    std::vector<const IkSolution*> order;
    for (const IkSolution& s : ik.solutions)
      if (s.q == ik.q) order.push_back(&s);
    for (const IkSolution& s : ik.solutions)
      if (s.q != ik.q) order.push_back(&s);
    for (const IkSolution* s : order) {
      if (!usable(*s)) continue;
      const double t = kin.ankleTilt_rad(s->q, n_base);
      if (t > limit) {
        tilt_only = true;
        continue;
      }
      chosen = &s->q;
      tilt = t;
      break;
    }
  }
  if (!chosen) {
    ev.reason = tilt_only ? RejectReason::kTilt : RejectReason::kUnreachable;
    return ev;
  }
  ev.q = *chosen;
  ev.tilt_rad = tilt;
  ev.tilt_margin_rad = limit - tilt;
  ev.ok = true;
  return ev;
}

bool MapWorld::legReachable(const Eigen::Isometry3d& T, Leg leg, const Foothold& f) const {
  const LegKinematics& kin = robot_.leg(leg);
  const Eigen::Matrix3d Rt = T.linear().transpose();
  const Eigen::Vector3d n_base = Rt * f.n_world;
  const IkResult ik = kin.inverseFoot(Rt * (f.p_world - T.translation()), n_base);
  if (ik.status != IkStatus::kOk) return false;
  for (const IkSolution& s : ik.solutions) {
    if (s.within_limits && kin.withinPlanningLimits(s.q) &&
        kin.ankleTilt_rad(s.q, n_base) <= kin.geometry().ankle_tilt_limit_rad)
      return true;
  }
  return false;
}

bool MapWorld::liftReachable(const Eigen::Isometry3d& T, Leg leg, const Foothold& f) const {
  const double up = robot_.legGeometry().foot_length_m + config_.swing_clearance_m;
  return robot_.leg(leg).inverse(T.inverse() * (f.p_world + up * f.n_world)).status ==
         IkStatus::kOk;
}

bool MapWorld::bodyFree(const Eigen::Isometry3d& T) const {
  const Eigen::Vector3d size =
      robot_.bodySize_m() + Eigen::Vector3d::Constant(2 * config_.body_clearance_m);
  if (!map_.boxFree(T, size)) return false;
  if (!extension_points_) return true;
  // The seen planes' continuations (extendPlanes) are not in the map: test the box against them.
  const Eigen::Vector3d half = 0.5 * size;
  const Eigen::Vector3d extent = T.linear().cwiseAbs() * half;
  const Eigen::Vector3d c = T.translation();
  return surfacePointsClear(c - extent, c + extent, [&](const Eigen::Vector3d& p) {
    const Eigen::Vector3d local = T.linear().transpose() * (p - c);
    return (local.cwiseAbs().array() <= half.array()).all();
  });
}

StanceEvaluation MapWorld::evaluateStance(const PlanStance& stance,
                                          const std::array<bool, kNumLegs>& support,
                                          const Eigen::Vector3d& gravity_world,
                                          const StaticStabilityChecker& stability,
                                          const std::array<bool, kNumLegs>& continuous,
                                          int magnetising) const {
  return evaluate(stance, support, gravity_world, stability, continuous, true, magnetising);
}

StanceEvaluation MapWorld::evaluateStart(const PlanStance& stance,
                                         const Eigen::Vector3d& gravity_world,
                                         const StaticStabilityChecker& stability) const {
  return evaluate(stance, {true, true, true, true}, gravity_world, stability, {}, false);
}

StanceEvaluation MapWorld::evaluate(const PlanStance& stance,
                                    const std::array<bool, kNumLegs>& support,
                                    const Eigen::Vector3d& gravity_world,
                                    const StaticStabilityChecker& stability,
                                    const std::array<bool, kNumLegs>& continuous,
                                    bool margin_floors, int magnetising) const {
  StanceEvaluation ev;
  ev.q = stance.q;
  ev.tilt_margin_rad = std::numeric_limits<double>::infinity();
  if (!bodyFree(stance.T_world_base)) {
    ev.failure = RejectReason::kCollision;
    ev.reason = "body collides with the structure";
    return ev;
  }
  std::array<FootContact, kNumLegs> contacts;
  for (int i = 0; i < kNumLegs; ++i) {
    contacts[i] = {stance.feet[i].p_world, stance.feet[i].n_world, stance.feet[i].quality};
    if (i == magnetising) contacts[i] = landedUnmagnetised(contacts[i], robot_.magnet());
    if (!support[i]) continue;
    const LegEvaluation leg = legAt(stance.T_world_base, kAllLegs[i], stance.feet[i],
                                    continuous[i] ? &stance.q[i] : nullptr);
    if (!leg.ok) {
      ev.failure = leg.reason;
      ev.reason = "leg " + toString(kAllLegs[i]) + ": " + toString(leg.reason);
      return ev;
    }
    ev.q[i] = leg.q;
    ev.tilt_margin_rad = std::min(ev.tilt_margin_rad, leg.tilt_margin_rad);
  }
  const StaticStabilityResult f =
      stability.evaluate(stance.T_world_base, ev.q, contacts, support, gravity_world);
  ev.stability_margin = f.stability_margin;
  ev.adhesion_margin = f.adhesion_margin;
  const bool below_floors = margin_floors && (f.stability_margin < config_.min_stability_margin ||
                                              f.adhesion_margin < config_.min_adhesion_margin);
  if (!f.feasible || below_floors) {
    ev.failure = RejectReason::kForce;
    ev.reason = !f.feasible ? "no static force distribution (" + toString(f.failure) + ")"
                            : "margins too small (stability " + std::to_string(f.stability_margin) +
                                  ", adhesion " + std::to_string(f.adhesion_margin) + ")";
    return ev;
  }
  ev.ok = true;
  return ev;
}

StanceEvaluation MapWorld::evaluateShift(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b,
                                         const PlanStance& feet,
                                         const Eigen::Vector3d& gravity_world,
                                         const StaticStabilityChecker& stability,
                                         int magnetising) const {
  const double dist = (b.translation() - a.translation()).norm();
  const double angle = rotationAngle(a, b);
  // Every centimetre / 2°, as the checker samples (at 2 cm / 3° an ankle tilt past its limit
  // between two samples slipped through on a long corner shift).
  const int n =
      std::max(1, static_cast<int>(std::ceil(std::max(dist / 0.01, angle / (2.0 * kPi / 180)))));
  StanceEvaluation worst;
  worst.ok = true;
  worst.stability_margin = worst.adhesion_margin = worst.tilt_margin_rad =
      std::numeric_limits<double>::infinity();
  PlanStance s = feet;
  for (int k = 1; k <= n; ++k) {
    s.T_world_base = interpolateBodyPose(a, b, static_cast<double>(k) / n);
    const StanceEvaluation ev = evaluateStance(s, {true, true, true, true}, gravity_world,
                                               stability, kAllContinuous, magnetising);
    if (!ev.ok) return ev;
    s.q = ev.q;
    worst.q = ev.q;
    worst.stability_margin = std::min(worst.stability_margin, ev.stability_margin);
    worst.adhesion_margin = std::min(worst.adhesion_margin, ev.adhesion_margin);
    worst.tilt_margin_rad = std::min(worst.tilt_margin_rad, ev.tilt_margin_rad);
  }
  return worst;
}

std::optional<RejectReason> MapWorld::swingProblem(const Eigen::Isometry3d& T, Leg leg,
                                                   const Foothold& from, const Foothold& to,
                                                   const Eigen::Vector3d& touchdown_ankle_world,
                                                   double clearance_m,
                                                   const Eigen::Vector3d& lift_off_q) const {
  const double L = robot_.legGeometry().foot_length_m;
  // The path the gait executes (core/swing_path.h), every centimetre, as the checker samples (at
  // 2 cm a joint limit between two samples slipped through).
  const LegKinematics& kin = robot_.leg(leg);
  const SwingPath path(from.p_world + L * from.n_world.normalized(), from.n_world,
                       touchdown_ankle_world, to.n_world, clearance_m);
  const Eigen::Isometry3d Tinv = T.inverse();
  const int n = path.samplesFor(0.01);
  Eigen::Vector3d prev = path.point(0.0);
  for (int k = 0; k <= n; ++k) {
    const Eigen::Vector3d x = path.point(static_cast<double>(k) / n);
    if (k > 0 && !map_.segmentFree(prev, x)) return RejectReason::kCollision;
    prev = x;
    const IkResult ik = kin.inverseOnBranch(Tinv * x, lift_off_q);
    if (ik.status != IkStatus::kOk || !kin.withinPlanningLimits(ik.q))
      return RejectReason::kUnreachable;
    // The leg's links clear the structure too (a knee swung into the wall of a corner) ...
    if (!legFree(T, leg, ik.q)) return RejectReason::kCollision;
    // ... and so does the foot, which the ankle's springs hold along the tibia in swing: its axis
    // to kSwingFootShort_m short of the face (which lift-off and landing touch), as the checker.
    // Through the map's cells only to two voxels short of that (a cell 2 cm from a surface may
    // hold the surface, depending on how the grid falls), the rest against the surfaces' points
    // (1 cm apart) with a 1 cm radius: a bar's face is caught, the surface being landed on is not.
    const Eigen::Vector3d d = T.linear() * kin.tibiaDirection_base(ik.q);
    const double reach = std::max(0.0, L - kSwingFootShort_m);
    const double cells = std::max(0.0, reach - 2.0 * map_.resolution());
    if (!map_.segmentFree(x, x + cells * d) || !pointsClear(x + cells * d, x + reach * d, 0.01))
      return RejectReason::kCollision;
  }
  return std::nullopt;
}

}  // namespace ferroclimb::planner_detail

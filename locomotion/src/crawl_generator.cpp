#include "ferroclimb/locomotion/crawl_generator.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "ferroclimb/core/errors.h"

namespace ferroclimb {
namespace {

bool finite(const Eigen::Vector3d& v) { return v.allFinite(); }

/// The point of the triangle (a, b, c), shrunk by `margin`, nearest to p; all in 2-D plane
/// coordinates. Returns p if it already lies inside. `margin_out` gets p's distance inside the
/// original triangle (negative outside).
Eigen::Vector2d intoTriangle(const Eigen::Vector2d& p, const std::array<Eigen::Vector2d, 3>& tri,
                             double margin, double* margin_out) {
  // Inward edge normals; orientation from the signed area.
  const double area =
      (tri[1] - tri[0]).x() * (tri[2] - tri[0]).y() - (tri[1] - tri[0]).y() * (tri[2] - tri[0]).x();
  const double sign = area >= 0.0 ? 1.0 : -1.0;
  auto distances = [&](const Eigen::Vector2d& q, std::array<double, 3>* d) {
    for (int i = 0; i < 3; ++i) {
      const Eigen::Vector2d e = tri[(i + 1) % 3] - tri[i];
      const Eigen::Vector2d inward = sign * Eigen::Vector2d(-e.y(), e.x()).normalized();
      (*d)[i] = inward.dot(q - tri[i]);
    }
  };
  std::array<double, 3> d;
  distances(p, &d);
  *margin_out = std::min({d[0], d[1], d[2]});
  if (*margin_out >= margin) return p;
  // Project repeatedly onto the violated inset half-planes (converges for a triangle in a few
  // rounds; the inset triangle is non-empty for margins below the inradius).
  Eigen::Vector2d q = p;
  for (int round = 0; round < 20; ++round) {
    bool moved = false;
    for (int i = 0; i < 3; ++i) {
      const Eigen::Vector2d e = tri[(i + 1) % 3] - tri[i];
      const Eigen::Vector2d inward = sign * Eigen::Vector2d(-e.y(), e.x()).normalized();
      const double di = inward.dot(q - tri[i]);
      if (di < margin - 1e-12) {
        q += (margin - di) * inward;
        moved = true;
      }
    }
    if (!moved) break;
  }
  return q;
}

}  // namespace

FootholdPlan generateCrawl(const RobotModel& robot, const Eigen::Isometry3d& T_world_base_start,
                           const std::array<Eigen::Vector3d, kNumLegs>& p_world_feet_start,
                           const Eigen::Vector3d& p_world_goal,
                           const Eigen::Vector3d& gravity_world, const CrawlConfig& config) {
  if (!T_world_base_start.matrix().allFinite() || !finite(p_world_goal) || !finite(gravity_world) ||
      gravity_world.norm() < 1e-9) {
    throw InputError("crawl: start pose, goal and gravity must be finite (gravity non-zero)");
  }
  if (!(config.stride_m > 0.0) || !(config.swing_clearance_m > 0.0)) {
    throw InputError("crawl: stride_m and swing_clearance_m must be > 0");
  }
  const Eigen::Matrix3d R = T_world_base_start.linear();
  const Eigen::Vector3d p0 = T_world_base_start.translation();
  const Eigen::Vector3d n = R.col(2);
  const Eigen::Vector3d up = -gravity_world.normalized();
  const double plane_offset = n.dot(p_world_feet_start[0]);
  for (Leg leg : kAllLegs) {
    const Eigen::Vector3d& f = p_world_feet_start[index(leg)];
    if (!finite(f)) throw InputError("crawl: start foot " + toString(leg) + " is not finite");
    if (std::abs(n.dot(f) - plane_offset) > 0.01) {
      throw InputError("crawl: start foot " + toString(leg) +
                       " is not on the plane of the other feet normal to the body's z axis");
    }
  }
  const bool ground = n.dot(up) >= std::cos(config.ground_max_tilt_deg * M_PI / 180.0);

  Eigen::Vector3d heading = (p_world_goal - p0) - n * n.dot(p_world_goal - p0);
  const double distance = heading.norm();

  FootholdPlan plan;
  plan.swing_clearance_m = config.swing_clearance_m;
  PlanStance start;
  start.T_world_base = T_world_base_start;
  std::array<Eigen::Vector3d, kNumLegs> offset{};  // foot minus body position, world frame
  for (Leg leg : kAllLegs) {
    Foothold& f = start.feet[index(leg)];
    f.p_world = p_world_feet_start[index(leg)];
    f.n_world = n;
    offset[index(leg)] = f.p_world - p0;
  }
  auto solveStance = [&](PlanStance* stance, const std::string& what) {
    const Eigen::Isometry3d T_base_world = stance->T_world_base.inverse();
    for (Leg leg : kAllLegs) {
      const Foothold& f = stance->feet[index(leg)];
      const Eigen::Vector3d n_base = T_base_world.linear() * f.n_world;
      const IkResult ik = robot.leg(leg).inverseFoot(T_base_world * f.p_world, n_base);
      if (ik.status != IkStatus::kOk || !robot.leg(leg).ankleTiltOk(ik.q, n_base)) {
        std::ostringstream msg;
        msg << "crawl: " << what << ": leg " << toString(leg) << " cannot reach its foothold ("
            << (ik.status != IkStatus::kOk ? toString(ik.status) : std::string("ankle tilt"))
            << "); use a shorter stride than "
            << (ground ? config.ground_stride_m : config.stride_m) << " m";
        throw RunError(msg.str());
      }
      stance->q[index(leg)] = ik.q;
    }
  };
  solveStance(&start, "start stance");
  plan.stances.push_back(start);
  plan.T_world_base_final = T_world_base_start;
  if (distance < 1e-3) return plan;
  heading /= distance;

  // Crawl order relative to the heading: left-hind, left-front, right-hind, right-front.
  const Eigen::Vector3d left = n.cross(heading);
  std::array<Leg, kNumLegs> by_side = kAllLegs;
  std::sort(by_side.begin(), by_side.end(),
            [&](Leg a, Leg b) { return left.dot(offset[index(a)]) > left.dot(offset[index(b)]); });
  auto hindFirst = [&](Leg a, Leg b) {
    return heading.dot(offset[index(a)]) < heading.dot(offset[index(b)]);
  };
  std::sort(by_side.begin(), by_side.begin() + 2, hindFirst);
  std::sort(by_side.begin() + 2, by_side.end(), hindFirst);
  const std::array<Leg, kNumLegs> order = {by_side[0], by_side[1], by_side[2], by_side[3]};

  // Plane coordinates for the ground support check.
  const Eigen::Vector3d u = heading, v = left;
  auto planar = [&](const Eigen::Vector3d& p) { return Eigen::Vector2d(u.dot(p), v.dot(p)); };
  const Eigen::Vector3d com_base = robot.rigidBodyAtNominalStance().com_base;

  const double stride = ground ? config.ground_stride_m : config.stride_m;
  if (!(stride > 0.0)) throw InputError("crawl: ground_stride_m must be > 0");
  const double quarter = stride / 4.0;
  auto along = [&](int k) { return std::clamp((k - 3) * quarter, 0.0, distance); };
  PlanStance current = start;
  const Eigen::Vector3d p_final = p0 + distance * heading;
  int k = 0;
  for (int cycle_step = 0;
       static_cast<int>(plan.steps.size()) < config.max_steps && cycle_step < 4 * config.max_steps;
       ++cycle_step) {
    const Leg leg = order[cycle_step % kNumLegs];
    const double a = along(cycle_step);
    const Eigen::Vector3d target =
        p0 + offset[index(leg)] + std::min(a + stride / 2.0, distance) * heading;
    const bool all_final = a >= distance - 1e-9 && [&] {
      for (Leg l : kAllLegs) {
        if ((current.feet[index(l)].p_world - (p_final + offset[index(l)])).norm() > 1e-6)
          return false;
      }
      return true;
    }();
    if (all_final) break;
    if ((current.feet[index(leg)].p_world - target).norm() < 1e-4) continue;

    PlanStep step;
    step.leg = leg;
    step.from = current.feet[index(leg)];
    step.to = step.from;
    step.to.p_world = target;
    step.T_world_base = T_world_base_start;
    step.T_world_base.translation() = p0 + a * heading;
    if (ground) {
      std::array<Eigen::Vector2d, 3> tri;
      int j = 0;
      for (Leg l : kAllLegs) {
        if (l != leg) tri[j++] = planar(current.feet[index(l)].p_world);
      }
      const Eigen::Vector3d com = step.T_world_base * com_base;
      double margin = 0.0;
      const Eigen::Vector2d c = planar(com);
      const Eigen::Vector2d moved = intoTriangle(c, tri, config.ground_support_margin_m, &margin);
      step.T_world_base.translation() += (moved - c).x() * u + (moved - c).y() * v;
      intoTriangle(moved, tri, 0.0, &margin);
      step.stability_margin = margin;
    }
    PlanStance during = current;
    during.T_world_base = step.T_world_base;
    solveStance(&during, "step " + std::to_string(k) + " (before the swing)");
    PlanStance after = during;
    after.feet[index(leg)] = step.to;
    solveStance(&after, "step " + std::to_string(k) + " (after the swing)");
    plan.steps.push_back(step);
    plan.stances.push_back(after);
    current = after;
    ++k;
  }
  plan.T_world_base_final = T_world_base_start;
  plan.T_world_base_final.translation() = p_final;
  PlanStance final_stance = current;
  final_stance.T_world_base = plan.T_world_base_final;
  solveStance(&final_stance, "final stance");
  for (const PlanStance& s : plan.stances) {
    plan.body_path_world.push_back(s.T_world_base);
  }
  plan.body_path_world.push_back(plan.T_world_base_final);
  return plan;
}

}  // namespace ferroclimb

#include "planner_checks.h"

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
    : robot_(robot), map_(map), config_(config) {}

LegEvaluation MapWorld::legAt(const Eigen::Isometry3d& T, Leg leg, const Foothold& f,
                              const Eigen::Vector3d* q_prev) const {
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
  const double limit = kin.geometry().ankle_tilt_limit_rad;
  const Eigen::Vector3d* chosen = nullptr;
  double tilt = 0.0;
  if (q_prev) {
    // A leg in stance keeps its branch: the valid solution nearest to where it was.
    double best = std::numeric_limits<double>::infinity();
    bool tilt_only = false;
    for (const IkSolution& s : ik.solutions) {
      if (!s.within_limits) continue;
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
    if (!chosen || best > config_.max_joint_jump_rad) {
      ev.reason = !chosen && tilt_only ? RejectReason::kTilt : RejectReason::kUnreachable;
      return ev;
    }
  } else {
    // The preferred branch first, then any other within limits whose tilt is fine.
    tilt = kin.ankleTilt_rad(ik.q, n_base);
    if (tilt <= limit) {
      chosen = &ik.q;
    } else {
      for (const IkSolution& s : ik.solutions) {
        if (!s.within_limits) continue;
        const double t = kin.ankleTilt_rad(s.q, n_base);
        if (t <= limit) {
          chosen = &s.q;
          tilt = t;
          break;
        }
      }
    }
  }
  if (!chosen) {
    ev.reason = RejectReason::kTilt;
    return ev;
  }
  ev.q = *chosen;
  ev.tilt_margin_rad = limit - tilt;
  const Eigen::Vector3d hip = T * kin.hipPitch_base(ev.q);
  const Eigen::Vector3d knee = T * kin.knee_base(ev.q);
  const Eigen::Vector3d ankle = T * kin.ankle_base(ev.q);
  if (!map_.segmentFree(hip, knee) || !map_.segmentFree(knee, ankle)) {
    ev.reason = RejectReason::kCollision;
    return ev;
  }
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
    if (s.within_limits && kin.ankleTilt_rad(s.q, n_base) <= kin.geometry().ankle_tilt_limit_rad)
      return true;
  }
  return false;
}

bool MapWorld::bodyFree(const Eigen::Isometry3d& T) const {
  return map_.boxFree(
      T, robot_.bodySize_m() + Eigen::Vector3d::Constant(2 * config_.body_clearance_m));
}

StanceEvaluation MapWorld::evaluateStance(const PlanStance& stance,
                                          const std::array<bool, kNumLegs>& support,
                                          const Eigen::Vector3d& gravity_world,
                                          const StaticStabilityChecker& stability,
                                          const std::array<bool, kNumLegs>& continuous) const {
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
  if (!f.feasible || f.stability_margin < config_.min_stability_margin) {
    ev.failure = RejectReason::kForce;
    ev.reason = "no static force distribution (" + toString(f.failure) + ", margin " +
                std::to_string(f.stability_margin) + ")";
    return ev;
  }
  ev.ok = true;
  return ev;
}

StanceEvaluation MapWorld::evaluateShift(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b,
                                         const PlanStance& feet,
                                         const Eigen::Vector3d& gravity_world,
                                         const StaticStabilityChecker& stability) const {
  const double dist = (b.translation() - a.translation()).norm();
  const double angle = rotationAngle(a, b);
  const int n =
      std::max(1, static_cast<int>(std::ceil(std::max(dist / 0.02, angle / (3.0 * kPi / 180)))));
  StanceEvaluation worst;
  worst.ok = true;
  worst.stability_margin = worst.adhesion_margin = worst.tilt_margin_rad =
      std::numeric_limits<double>::infinity();
  PlanStance s = feet;
  for (int k = 1; k <= n; ++k) {
    s.T_world_base = interpolateBodyPose(a, b, static_cast<double>(k) / n);
    const StanceEvaluation ev =
        evaluateStance(s, {true, true, true, true}, gravity_world, stability, kAllContinuous);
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
                                                   const Foothold& from, const Foothold& to) const {
  const double L = robot_.legGeometry().foot_length_m;
  const double h = config_.swing_clearance_m;
  const Eigen::Vector3d a0 = from.p_world + L * from.n_world;
  const Eigen::Vector3d a1 = a0 + h * from.n_world;
  const Eigen::Vector3d b0 = to.p_world + L * to.n_world;
  const Eigen::Vector3d b1 = b0 + h * to.n_world;
  // The magnet face clears the surfaces on the way across.
  if (!map_.segmentFree(from.p_world + h * from.n_world, to.p_world + h * to.n_world))
    return RejectReason::kCollision;
  const LegKinematics& kin = robot_.leg(leg);
  const Eigen::Isometry3d Tinv = T.inverse();
  const std::array<std::pair<Eigen::Vector3d, Eigen::Vector3d>, 3> segments = {
      std::make_pair(a0, a1), std::make_pair(a1, b1), std::make_pair(b1, b0)};
  for (const auto& [p, q] : segments) {
    if (!map_.segmentFree(p, q)) return RejectReason::kCollision;
    const int n = std::max(1, static_cast<int>(std::ceil((q - p).norm() / 0.02)));
    for (int k = 0; k <= n; ++k) {
      const Eigen::Vector3d x = p + (q - p) * (static_cast<double>(k) / n);
      if (kin.inverse(Tinv * x).status != IkStatus::kOk) return RejectReason::kUnreachable;
    }
  }
  return std::nullopt;
}

namespace {

// Crawl order: a hind leg, then the front leg on its side, then the other side.
constexpr std::array<Leg, kNumLegs> kCrawlOrder = {Leg::kLH, Leg::kLF, Leg::kRH, Leg::kRF};

}  // namespace

CrawlOutcome crawlAlongPath(const MapWorld& world, const StaticStabilityChecker& stability,
                            const PlanStance& start, const std::vector<Eigen::Isometry3d>& poses,
                            const Eigen::Vector3d& g, const FootholdPlannerConfig& cfg,
                            std::chrono::steady_clock::time_point t0,
                            std::vector<RejectedFoothold>& rejected) {
  CrawlOutcome out;
  if (poses.empty()) {
    out.reason = "empty body path";
    return out;
  }
  const RobotModel& robot = world.robot();
  const auto nominal = robot.nominalFeet_base();
  // Arc length along the path (position, plus heading turns at heading_radius_m per radian).
  std::vector<double> arc(poses.size(), 0.0);
  for (size_t i = 1; i < poses.size(); ++i) {
    arc[i] = arc[i - 1] + (poses[i].translation() - poses[i - 1].translation()).norm() +
             cfg.heading_radius_m * rotationAngle(poses[i - 1], poses[i]);
  }
  const int last = static_cast<int>(poses.size()) - 1;
  auto indexAt = [&](double s) {
    return static_cast<int>(std::lower_bound(arc.begin(), arc.end(), s) - arc.begin());
  };
  out.plan.stances.push_back(start);
  out.plan.swing_clearance_m = cfg.swing_clearance_m;
  const std::array<bool, kNumLegs> all = {true, true, true, true};
  std::vector<SurfaceVoxel> voxels;
  auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  int expansions = 0;
  int best_steps = 0;
  double best_progress = 0.0;
  std::string last_failure = "no leg can step";
  FootholdPlan best_partial = out.plan;

  // Depth-first search over steps: at each stance the legs in crawl order (from `next`), for each
  // its best few footholds; the first sequence that reaches the end of the path wins. Bounded by
  // max_search_expansions and the time budget.
  std::function<bool(const PlanStance&, int, int)> search = [&](const PlanStance& cur, int s,
                                                                int next) -> bool {
    const int step = static_cast<int>(out.plan.steps.size());
    if (arc[s] > best_progress || (arc[s] == best_progress && step > best_steps)) {
      best_progress = arc[s];
      best_steps = step;
      best_partial = out.plan;
    }
    if (elapsed() > cfg.time_budget_s) {
      out.out_of_time = true;
      return false;
    }
    if (step >= cfg.max_steps || ++expansions > cfg.max_search_expansions) return false;
    // Done when the body can shift to the end of the path with the feet where they are.
    if (arc[last] - arc[s] <= cfg.stride_m) {
      const StanceEvaluation fin =
          world.evaluateShift(cur.T_world_base, poses[last], cur, g, stability);
      if (fin.ok) {
        out.plan.T_world_base_final = poses[last];
        return true;
      }
    }
    for (int t = 0; t < kNumLegs; ++t) {
      const Leg leg = kCrawlOrder[(next + t) % kNumLegs];
      const int li = index(leg);
      std::array<bool, kNumLegs> support = all;
      support[li] = false;
      // 1. Shift the body as far as the feet allow, keeping three feet enough for the swing.
      const int j_max = std::min(last, indexAt(arc[s] + cfg.max_shift_per_step_m));
      int j_best = -1;
      StanceEvaluation shift_ev, swing_ev;
      for (int j = j_max; j >= s; j -= 1) {
        const StanceEvaluation sh =
            world.evaluateShift(cur.T_world_base, poses[j], cur, g, stability);
        if (!sh.ok) continue;
        PlanStance three = cur;
        three.T_world_base = poses[j];
        three.q = sh.q;
        const StanceEvaluation sw =
            world.evaluateStance(three, support, g, stability, kAllContinuous);
        if (!sw.ok) continue;
        j_best = j;
        shift_ev = sh;
        swing_ev = sw;
        break;
      }
      if (j_best < 0) {
        last_failure = "leg " + toString(leg) + ": no body shift leaves three feet holding";
        continue;
      }
      const Eigen::Isometry3d& T = poses[j_best];
      // 2. Where the leg should land: nearest to its nominal foot landing_lookahead_m further
      //    along the path, among the footholds reachable now that have a longer life than the
      //    current one (how far the body can go on along the path with the foot still reachable).
      const int k = std::min(last, indexAt(arc[j_best] + cfg.landing_lookahead_m));
      const Eigen::Vector3d target = poses[k] * nominal[li];
      auto life = [&](const Foothold& f) {
        double l = 0.0;
        for (int idx = j_best + 1; idx <= last && arc[idx] - arc[j_best] <= cfg.stride_m; ++idx) {
          if (!world.legReachable(poses[idx], leg, f)) break;
          l = arc[idx] - arc[j_best];
        }
        if (j_best == last || (l > 0 && arc[last] - arc[j_best] <= l + 1e-9)) l = cfg.stride_m;
        return l;
      };
      const double life_cur = life(cur.feet[li]);
      const Eigen::Vector3d half = Eigen::Vector3d::Constant(cfg.candidate_radius_m);
      world.map().surfaceVoxels(Eigen::AlignedBox3d(target - half, target + half), voxels);
      int recorded = 0;
      auto reject = [&](const Eigen::Vector3d& p, RejectReason r) {
        if (recorded++ < 300 && rejected.size() < 200000) rejected.push_back({leg, step, p, r});
      };
      struct Scored {
        double score;
        Foothold f;
        Eigen::Vector3d q;
      };
      std::vector<Scored> scored;
      const Eigen::Vector3d y_body = T.linear().col(1);
      const Eigen::Vector3d nominal_now = T * nominal[li];
      for (const SurfaceVoxel& v : voxels) {
        if (!v.hasNormal()) continue;
        const Eigen::Vector3d& p = v.surface_point_world;
        if (v.n_world.dot(T.translation() - p) <= 0.0) continue;  // faces away from the body
        if ((p - cur.feet[li].p_world).norm() < cfg.min_step_m) continue;
        if (v.quality < cfg.min_quality) {
          reject(p, RejectReason::kNonSteel);
          continue;
        }
        Foothold f;
        f.p_world = p;
        f.n_world = v.n_world;
        f.surface_id = world.map().resolvePlaneId(v.plane_id);
        f.quality = v.quality;
        const LegEvaluation le = world.legAt(T, leg, f);
        if (!le.ok) {
          reject(p, le.reason);
          continue;
        }
        const double l = life(f);
        if (l < life_cur + cfg.min_step_m) continue;  // no progress
        const double lateral = std::abs(y_body.dot(p - nominal_now));
        scored.push_back(
            {-(p - target).norm() - 0.5 * lateral + 0.05 * le.tilt_margin_rad, f, le.q});
      }
      std::sort(scored.begin(), scored.end(),
                [](const Scored& a, const Scored& b) { return a.score > b.score; });
      int tried = 0;
      std::vector<Foothold> taken;
      for (const Scored& c : scored) {
        if (tried >= cfg.search_branching) break;
        const Foothold& f = c.f;
        const Eigen::Vector3d& p = f.p_world;
        // Alternatives should differ: skip footholds next to one already tried.
        bool near_taken = false;
        for (const Foothold& o : taken) near_taken |= (o.p_world - p).norm() < 0.06;
        if (near_taken) continue;
        if (const auto problem = world.swingProblem(T, leg, cur.feet[li], f)) {
          reject(p, *problem);
          continue;
        }
        PlanStance after = cur;
        after.T_world_base = T;
        after.feet[li] = f;
        after.q = swing_ev.q;
        after.q[li] = c.q;
        std::array<bool, kNumLegs> continuous = kAllContinuous;
        continuous[li] = false;  // the swing leg lands on whichever branch fits
        const StanceEvaluation st = world.evaluateStance(after, all, g, stability, continuous);
        if (!st.ok) {
          reject(p, st.failure);
          continue;
        }
        ++tried;
        taken.push_back(f);
        PlanStep ps;
        ps.leg = leg;
        ps.from = cur.feet[li];
        ps.to = f;
        ps.T_world_base = T;
        ps.stability_margin =
            std::min({shift_ev.stability_margin, swing_ev.stability_margin, st.stability_margin});
        ps.adhesion_margin =
            std::min({shift_ev.adhesion_margin, swing_ev.adhesion_margin, st.adhesion_margin});
        ps.tilt_margin_rad = std::min({shift_ev.tilt_margin_rad, st.tilt_margin_rad});
        after.q = st.q;
        out.plan.steps.push_back(ps);
        out.plan.stances.push_back(after);
        const int after_next =
            (static_cast<int>(std::find(kCrawlOrder.begin(), kCrawlOrder.end(), leg) -
                              kCrawlOrder.begin()) +
             1) %
            kNumLegs;
        if (search(after, j_best, after_next)) return true;
        out.plan.steps.pop_back();
        out.plan.stances.pop_back();
        if (out.out_of_time || expansions > cfg.max_search_expansions) return false;
      }
      if (tried == 0) last_failure = "leg " + toString(leg) + ": no foothold that makes progress";
    }
    return false;
  };
  if (search(start, 0, 0)) {
    out.ok = true;
    return out;
  }
  out.plan = best_partial;
  const int pct = static_cast<int>(100.0 * best_progress / std::max(1e-9, arc[last]));
  if (out.out_of_time) {
    out.reason = "time budget spent; got " + std::to_string(pct) + " % along the body path";
  } else {
    out.reason = "no step sequence found (" + std::to_string(expansions) +
                 " stances expanded); got " + std::to_string(best_steps) + " steps, " +
                 std::to_string(pct) + " % along the body path (last: " + last_failure + ")";
  }
  return out;
}

}  // namespace ferroclimb::planner_detail

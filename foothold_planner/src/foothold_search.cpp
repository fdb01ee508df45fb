// The foothold search along a body path (foothold_planner.h, step 2): a depth-first search over
// crawl steps in which the leg that must move soonest steps, the body first shifts as far as the
// four feet allow, and the foot lands where it can stay longest.

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "ferroclimb/core/pad_landing.h"
#include "planner_checks.h"

namespace ferroclimb::planner_detail {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr std::array<bool, kNumLegs> kAllContinuous = {true, true, true, true};
constexpr std::array<bool, kNumLegs> kAllSupport = {true, true, true, true};
// Ties in need are broken in crawl order: a hind leg, then the front leg on its side, then the
// other side.
constexpr std::array<Leg, kNumLegs> kCrawlOrder = {Leg::kLH, Leg::kLF, Leg::kRH, Leg::kRF};

int crawlPosition(Leg leg) {
  return static_cast<int>(std::find(kCrawlOrder.begin(), kCrawlOrder.end(), leg) -
                          kCrawlOrder.begin());
}

double rotationAngle(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle();
}

std::string format3(const Eigen::Vector3d& v) {
  std::ostringstream o;
  o.precision(3);
  o << std::fixed << "(" << v.x() << ", " << v.y() << ", " << v.z() << ")";
  return o.str();
}

// How long a foot can stay: the way the body can advance along the path from a pose with the
// foot usable at every pose on the way (see CrawlSearch::life).
struct Life {
  double arc_m = 0.0;
  bool to_end = false;  ///< reachable up to the end of the path
};

// A concave transition under way (FootholdPlannerConfig::max_transition_steps).
struct Transition {
  int first_step = -1;                              ///< the step that began it; < 0: none
  Eigen::Vector3d n_old = Eigen::Vector3d::Zero();  ///< the normal of the surface being left
};

class CrawlSearch {
 public:
  CrawlSearch(const MapWorld& world, const StaticStabilityChecker& stability,
              const std::vector<Eigen::Isometry3d>& poses, const Eigen::Vector3d& g,
              const FootholdPlannerConfig& cfg, std::chrono::steady_clock::time_point t0,
              std::vector<RejectedFoothold>& rejected, int max_transition_steps, double budget_s)
      : world_(world),
        stability_(stability),
        poses_(poses),
        g_(g),
        cfg_(cfg),
        t0_(t0),
        rejected_(rejected),
        nominal_(world.robot().nominalFeet_base()),
        last_(static_cast<int>(poses.size()) - 1),
        cos_end_(std::cos(2.0 * cfg.goal_normal_tolerance_deg * kPi / 180.0)),
        max_transition_steps_(max_transition_steps),
        budget_s_(budget_s),
        arc_(poses.size(), 0.0) {
    for (size_t i = 1; i < poses.size(); ++i) {
      arc_[i] = arc_[i - 1] + (poses[i].translation() - poses[i - 1].translation()).norm() +
                cfg.search_turn_weight_m_per_rad * rotationAngle(poses[i - 1], poses[i]);
    }
  }

  CrawlOutcome run(const PlanStance& start) {
    const auto tc = std::chrono::steady_clock::now();
    out_.plan.stances.push_back(start);
    out_.plan.swing_clearance_m = cfg_.swing_clearance_m;
    best_partial_ = out_.plan;
    const bool found = search(start, 0, -1);
    out_.stats.time_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - tc).count();
    if (found) {
      out_.ok = true;
      return std::move(out_);
    }
    out_.plan = best_partial_;
    const int pct = static_cast<int>(100.0 * best_progress_ / std::max(1e-9, arc_[last_]));
    if (out_.out_of_time) {
      out_.reason = "time budget spent; got " + std::to_string(pct) + " % along the body path";
    } else if (stalled_) {
      out_.reason = "the search stalled (" + std::to_string(cfg_.max_stalled_expansions) +
                    " stances expanded or " + std::to_string(cfg_.max_stalled_checks) +
                    " footholds checked without getting further); got " +
                    std::to_string(best_steps_) + " steps, " + std::to_string(pct) +
                    " % along the body path (last: " + last_failure_ + ")";
    } else {
      out_.reason = "no step sequence found (" + std::to_string(out_.stats.expansions) +
                    " stances expanded); got " + std::to_string(best_steps_) + " steps, " +
                    std::to_string(pct) + " % along the body path (last: " + last_failure_ + ")";
    }
    return std::move(out_);
  }

 private:
  // The search stops on this path: out of time, out of expansions, or stalled; or it is backing
  // up to the step that began a transition which ran over its bound.
  bool halted() const {
    return out_.out_of_time || stalled_ || out_.stats.expansions > cfg_.max_search_expansions ||
           (backjump_to_ >= 0 && static_cast<int>(out_.plan.steps.size()) > backjump_to_);
  }
  double elapsed() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
  }
  int indexAt(double s) const {
    return std::min(last_,
                    static_cast<int>(std::lower_bound(arc_.begin(), arc_.end(), s) - arc_.begin()));
  }
  int indexAtMost(double s) const {
    return std::max(
        0, static_cast<int>(std::upper_bound(arc_.begin(), arc_.end(), s) - arc_.begin()) - 1);
  }
  void trace(const std::string& line) {
    if (cfg_.trace) out_.trace.push_back(line);
  }

  // The life of foot f of `leg` from pose index j, looked at up to stride_m: at every pose IK
  // within limits and tilt, and the top of the swing's lift in reach (the body never goes so far
  // that the foot can no longer lift). Given the leg's joint angles q_j at pose j, the leg must
  // also keep its IK branch and its segments clear of the structure (what a standing leg needs
  // during the shifts); without, reach only (cheap, for ranking candidates). A foot reachable to
  // the end of the path never has to move again.
  Life life(int j, Leg leg, const Foothold& f, const Eigen::Vector3d* q_j = nullptr) const {
    Life l;
    int idx = j + 1;
    Eigen::Vector3d q = q_j ? *q_j : Eigen::Vector3d::Zero();
    for (; idx <= last_ && arc_[idx] - arc_[j] <= cfg_.stride_m; ++idx) {
      if (q_j) {
        const LegEvaluation le = world_.legAt(poses_[idx], leg, f, &q);
        if (!le.ok) break;
        q = le.q;
      } else if (!world_.legReachable(poses_[idx], leg, f)) {
        break;
      }
      if (!world_.liftReachable(poses_[idx], leg, f)) break;
      l.arc_m = arc_[idx] - arc_[j];
    }
    l.to_end = idx > last_ && endsOnGoalSurface(f);
    return l;
  }
  // The plan ends with every foot on the goal's surface: its normal within twice the goal
  // tolerance of the last body pose's normal (a foot left on the wall below a ceiling goal must
  // still move).
  bool endsOnGoalSurface(const Foothold& f) const {
    return f.n_world.dot(poses_[last_].linear().col(2)) >= cos_end_;
  }
  // Lives compared as one number: reaching the end of the path beats any stride.
  double lifeValue(const Life& l) const { return l.to_end ? cfg_.stride_m + 0.1 : l.arc_m; }

  // The transition after step `step` moves the foot of leg index li from stance `cur` to `to`: the
  // one it begins, continues or ends (first_step < 0: none). `overrun`: the transition could then
  // no longer end within its bound (the steps it has taken plus one for each foot still on the
  // old surface).
  Transition transitionAfter(const PlanStance& cur, int li, const Foothold& to, int step,
                             bool& overrun) const {
    overrun = false;
    Transition next = transition_;
    if (max_transition_steps_ <= 0) return next;
    const double cos_turn = std::cos(kPi / 4.0);
    const Foothold& from = cur.feet[li];
    if (next.first_step < 0 && from.n_world.dot(to.n_world) < cos_turn) {
      next.first_step = step;
      next.n_old = from.n_world;
    }
    if (next.first_step < 0) return next;
    int old = 0;
    for (int i = 0; i < kNumLegs; ++i)
      old += (i == li ? to : cur.feet[i]).n_world.dot(next.n_old) >= cos_turn;
    if (old == 0) {
      next.first_step = -1;  // every foot is across
    } else if (step - next.first_step + 1 + old > max_transition_steps_) {
      overrun = true;
    }
    return next;
  }
  // A stance at which steps were cut for the transition bound found no way on: the search backs
  // up to the step that began the transition, where the choice that made it long was made (a
  // front foot that crossed while the hind feet were far from the corner, or one that landed so
  // near it that it had to step again).
  void backUpToTransitionStart(int step) {
    if (transition_.first_step < 0) return;
    if (cfg_.trace)
      trace("  cut: the transition begun at step " + std::to_string(transition_.first_step) +
            " cannot end within " + std::to_string(max_transition_steps_) + " steps from stance " +
            std::to_string(step) + "; backing up to it");
    if (backjump_to_ < 0 || transition_.first_step < backjump_to_)
      backjump_to_ = transition_.first_step;
  }

  void reject(Leg leg, int step, const Eigen::Vector3d& p, RejectReason r) {
    if (recorded_++ < 300 && rejected_.size() < 200000) rejected_.push_back({leg, step, p, r});
  }

  bool search(const PlanStance& cur, int s, int last_leg) {
    const int step = static_cast<int>(out_.plan.steps.size());
    if (arc_[s] > best_progress_) {
      last_progress_expansion_ = out_.stats.expansions;
      last_progress_checks_ = out_.stats.candidates_checked;
    }
    if (arc_[s] > best_progress_ || (arc_[s] == best_progress_ && step > best_steps_)) {
      best_progress_ = arc_[s];
      best_steps_ = step;
      best_partial_ = out_.plan;
    }
    if (elapsed() > budget_s_) {
      out_.out_of_time = true;
      return false;
    }
    if (step >= cfg_.max_steps || ++out_.stats.expansions > cfg_.max_search_expansions)
      return false;
    if (out_.stats.expansions - last_progress_expansion_ > cfg_.max_stalled_expansions ||
        (cfg_.max_stalled_checks > 0 &&
         out_.stats.candidates_checked - last_progress_checks_ > cfg_.max_stalled_checks)) {
      stalled_ = true;  // backtracking on this path has stopped paying: try another one
      return false;
    }
    // Done when the body can shift to the end of the path with the feet where they are.
    const bool feet_on_goal_surface = std::all_of(
        cur.feet.begin(), cur.feet.end(), [&](const Foothold& f) { return endsOnGoalSurface(f); });
    if (feet_on_goal_surface && arc_[last_] - arc_[s] <= cfg_.stride_m) {
      const StanceEvaluation fin =
          world_.evaluateShift(cur.T_world_base, poses_[last_], cur, g_, stability_);
      if (fin.ok) {
        out_.plan.T_world_base_final = poses_[last_];
        if (!out_.plan.steps.empty()) {
          PlanStep& landed = out_.plan.steps.back();
          landed.magnetise_before_shift = !shiftHoldsMagnetising(cur, poses_[last_], landed.leg);
        }
        trace("stance " + std::to_string(step) + ": the body shifts to the end of the path");
        return true;
      }
    }
    // Need: the leg whose foot can stay least long moves first (ties in crawl order after the
    // leg that moved last).
    std::array<Life, kNumLegs> lives;
    double min_life = std::numeric_limits<double>::infinity();
    for (int i = 0; i < kNumLegs; ++i) {
      lives[i] = life(s, kAllLegs[i], cur.feet[i], &cur.q[i]);
      min_life = std::min(
          min_life, lives[i].to_end ? std::numeric_limits<double>::infinity() : lives[i].arc_m);
    }
    std::array<Leg, kNumLegs> order;
    for (int t = 0; t < kNumLegs; ++t) order[t] = kCrawlOrder[(last_leg + 1 + t) % kNumLegs];
    std::stable_sort(order.begin(), order.end(), [&](Leg a, Leg b) {
      return lifeValue(lives[index(a)]) < lifeValue(lives[index(b)]) - 0.01;
    });
    if (cfg_.trace) {
      std::ostringstream o;
      o.precision(3);
      o << "stance " << step << " at " << arc_[s] << " m of " << arc_[last_] << ": lives";
      for (Leg leg : order)
        o << " " << toString(leg) << " "
          << (lives[index(leg)].to_end ? std::string("end")
                                       : std::to_string(lives[index(leg)].arc_m));
      trace(o.str());
    }
    // The body goes no further than the shortest life minus a reserve: a foot at the very edge
    // of its reach has no room left for the swing's lift.
    const int j_cap =
        indexAtMost(arc_[s] + std::min(cfg_.max_shift_per_step_m,
                                       std::max(0.0, min_life - cfg_.foot_life_reserve_m)));
    int cuts = 0;  // candidates cut for the transition bound at this stance
    for (const Leg leg : order) {
      // The longest shift first; when no foothold works after it, half of it, then none.
      int cap = std::max(s, j_cap);
      for (int attempt = 0; attempt < 3; ++attempt) {
        bool stepped = false;
        int j_used = -1;
        const int cuts_before = cuts;
        if (tryLeg(cur, s, leg, cap, stepped, j_used, cuts)) return true;
        if (cuts_before == 0 && cuts > 0) ++out_.stats.transition_cuts;
        if (halted()) return false;
        if (stepped || j_used <= s) break;
        cap = attempt == 0 ? s + (j_used - s) / 2 : s;
      }
    }
    if (cuts > 0) backUpToTransitionStart(step);
    ++out_.stats.backtracks;
    trace("backtrack from stance " + std::to_string(step));
    return false;
  }

  // The body shift before a step of `leg`: the furthest pose (at most j_cap) reached by a straight
  // shift with the four feet down after which the other three feet hold the robot.
  int shiftFor(const PlanStance& cur, int s, int li, int j_cap, StanceEvaluation& shift_ev,
               StanceEvaluation& swing_ev) {
    std::array<bool, kNumLegs> support = kAllSupport;
    support[li] = false;
    // The furthest shift with comfortable margins, else the furthest feasible one.
    const int stride = std::max(1, (j_cap - s) / 8);
    int fallback = -1;
    for (int j = j_cap;; j = std::max(s, j - stride)) {
      ++out_.stats.shift_checks;
      const StanceEvaluation sh =
          world_.evaluateShift(cur.T_world_base, poses_[j], cur, g_, stability_);
      if (sh.ok) {
        PlanStance three = cur;
        three.T_world_base = poses_[j];
        three.q = sh.q;
        const StanceEvaluation sw =
            world_.evaluateStance(three, support, g_, stability_, kAllContinuous);
        if (sw.ok && comfortable(sh) && comfortable(sw)) {
          shift_ev = sh;
          swing_ev = sw;
          return j;
        }
        if (sw.ok && fallback < 0) {
          fallback = j;
          shift_ev = sh;
          swing_ev = sw;
        }
      }
      if (j == s) break;
    }
    return fallback;
  }
  // Whether the shift from cur's pose to T also holds, with the preferred margins (the shift
  // moves: statics alone leave the MPC too little), while the foot that landed last (`landed`) is
  // pressed with its magnet still switching on; otherwise the body waits for that magnet
  // (PlanStep::magnetise_before_shift).
  bool shiftHoldsMagnetising(const PlanStance& cur, const Eigen::Isometry3d& T, Leg landed) {
    ++out_.stats.shift_checks;
    const StanceEvaluation ev =
        world_.evaluateShift(cur.T_world_base, T, cur, g_, stability_, index(landed));
    return ev.ok && comfortable(ev);
  }
  bool comfortable(const StanceEvaluation& ev) const {
    return ev.stability_margin >= cfg_.preferred_margin &&
           ev.adhesion_margin >= cfg_.preferred_margin;
  }

  // One step of `leg` after a body shift to at most pose j_cap, and the search on from there.
  // `stepped`: some foothold passed every check; `j_used`: the pose the body shifted to.
  // `cuts`: candidates left out for the transition bound are added to it.
  bool tryLeg(const PlanStance& cur, int s, Leg leg, int j_cap, bool& stepped, int& j_used,
              int& cuts) {
    const int step = static_cast<int>(out_.plan.steps.size());
    const int li = index(leg);
    StanceEvaluation shift_ev, swing_ev;
    const int j = shiftFor(cur, s, li, j_cap, shift_ev, swing_ev);
    j_used = j;
    if (j < 0) {
      last_failure_ = "leg " + toString(leg) + ": no body shift leaves three feet holding";
      trace("  " + toString(leg) + ": no shift leaves three feet holding");
      return false;
    }
    const Eigen::Isometry3d& T = poses_[j];
    // The step before this one landed a foot whose magnet may still be switching on when this
    // shift begins.
    const bool hold_before = step > 0 && !shiftHoldsMagnetising(cur, T, out_.plan.steps.back().leg);
    // Candidates: the map's surface voxels in the leg's workspace, ranked by the life they give
    // the foot (how far the body can go on along the path with the foot still reachable), then by
    // their distance to the leg's nominal foot landing_lookahead_m further on and their lateral
    // offset. Only reachability is tested for all of them; collisions, the swing and the new
    // stance for the best few.
    const Life life_cur = life(j, leg, cur.feet[li], &shift_ev.q[li]);
    const Eigen::Vector3d target =
        poses_[indexAt(arc_[j] + cfg_.landing_lookahead_m)] * nominal_[li];
    const Eigen::Vector3d nominal_now = T * nominal_[li];
    const Eigen::Vector3d y_body = T.linear().col(1);
    // The region: around the nominal foot from the lookahead out to a stride further on.
    const Eigen::Vector3d far = poses_[indexAt(arc_[j] + cfg_.stride_m)] * nominal_[li];
    const Eigen::Vector3d half = Eigen::Vector3d::Constant(cfg_.candidate_radius_m);
    Eigen::AlignedBox3d region(target - half, target + half);
    region.extend(far - half).extend(far + half);
    const Eigen::Vector3d centre = region.center();
    world_.map().surfaceVoxels(region, voxels_);
    recorded_ = 0;
    struct Scored {
      double score;
      double life;
      Foothold f;
      Eigen::Vector3d q;
      Eigen::Vector3d touchdown_ankle;  ///< where the swing ends (core/pad_landing.h)
      double clearance_m = 0.0;         ///< the swing's lift, once checked
    };
    std::vector<Scored> scored;
    int reachable = 0;
    for (const SurfaceVoxel& v : voxels_) {
      if (!v.hasNormal()) continue;
      const Eigen::Vector3d& p = v.surface_point_world;
      if (v.n_world.dot(T.translation() - p) <= 0.0) continue;  // faces away from the body
      if ((p - cur.feet[li].p_world).norm() < cfg_.min_step_m) continue;
      if (v.quality < cfg_.min_quality) {
        reject(leg, step, p, RejectReason::kNonSteel);
        continue;
      }
      Foothold f;
      f.p_world = p;
      f.n_world = v.n_world;
      f.surface_id = world_.map().resolvePlaneId(v.plane_id);
      f.quality = v.quality;
      bool overrun = false;
      transitionAfter(cur, li, f, step, overrun);
      if (overrun) {
        ++cuts;
        continue;
      }
      ++out_.stats.candidates;
      // On the branch the leg lifts off with: the swing keeps it (the controller's IK follows
      // the leg from where it is).
      const LegEvaluation le = world_.legKinematics(T, leg, f, nullptr, &shift_ev.q[li]);
      if (!le.ok) {
        reject(leg, step, p, le.reason);
        continue;
      }
      // The foot lands along its tibia, short of the foothold, and its pad is rolled flat onto it
      // (core/pad_landing.h): the leg must reach the touchdown, with the pad meeting the surface
      // within the landing tilt limit.
      const PadLanding landing = padLanding(world_.robot().leg(leg), T, f.p_world, f.n_world,
                                            world_.robot().magnet().pad_radius_m, le.q);
      if (!landing.ok || !world_.robot().leg(leg).withinPlanningLimits(landing.q)) {
        reject(leg, step, p, RejectReason::kUnreachable);
        continue;
      }
      if (landing.tilt_rad > world_.robot().legGeometry().landing_tilt_limit_rad) {
        reject(leg, step, p, RejectReason::kTilt);
        continue;
      }
      if (!world_.padSupported(f)) {
        reject(leg, step, p, RejectReason::kPadSupport);
        continue;
      }
      ++reachable;
      const Life l = life(j, leg, f);
      if (!l.to_end && l.arc_m < life_cur.arc_m + cfg_.min_step_m) continue;  // no progress
      if (life_cur.to_end) continue;  // this foot need not move
      const double lateral = std::abs(y_body.dot(p - nominal_now));
      const double value = lifeValue(l);
      scored.push_back(
          {value - 0.5 * lateral - 0.1 * (p - target).norm() + 0.05 * le.tilt_margin_rad, value, f,
           le.q, landing.ankle_world, 0.0});
    }
    std::sort(scored.begin(), scored.end(),
              [](const Scored& a, const Scored& b) { return a.score > b.score; });
    if (cfg_.trace) {
      std::ostringstream o;
      o.precision(3);
      o << "  " << toString(leg) << ": shift " << (arc_[j] - arc_[s]) << " m to "
        << format3(T.translation()) << " n " << format3(T.linear().col(2)) << " box "
        << format3(centre) << ", foot life " << lifeValue(life_cur) << ", " << voxels_.size()
        << " voxels, " << reachable << " reachable, " << scored.size() << " make progress";
      if (!scored.empty())
        o << ", best " << format3(scored.front().f.p_world) << " life " << scored.front().life;
      trace(o.str());
    }
    int tried = 0;
    std::array<int, 6> failed{};  // by RejectReason
    std::vector<Foothold> taken;
    // Footholds whose stance holds with less than the preferred margins wait until no better one
    // is left.
    std::vector<std::pair<const Scored*, StanceEvaluation>> deferred;
    // Footholds whose leg would hit the structure (or jump branch) before the life it was ranked
    // by: after the others, by their shorter life.
    std::vector<std::pair<const Scored*, StanceEvaluation>> shortened;
    bool done = false;
    // Takes the step and searches on; false when the search must stop.
    auto take = [&](const Scored& c, const StanceEvaluation& st) -> bool {
      const Foothold& f = c.f;
      PlanStance after = cur;
      after.T_world_base = T;
      after.feet[li] = f;
      after.q = st.q;
      const Transition saved = transition_;
      bool saved_hold = false;
      if (step > 0) {
        saved_hold = out_.plan.steps.back().magnetise_before_shift;
        out_.plan.steps.back().magnetise_before_shift = hold_before;
      }
      bool overrun = false;
      transition_ = transitionAfter(cur, li, f, step, overrun);
      ++tried;
      stepped = true;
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
      if (c.clearance_m > cfg_.swing_clearance_m) ps.swing_clearance_m = c.clearance_m;
      out_.plan.steps.push_back(ps);
      out_.plan.stances.push_back(after);
      if (cfg_.trace)
        trace("  step " + std::to_string(step) + ": " + toString(leg) + " to " +
              format3(f.p_world) + " (life " + std::to_string(c.life) + ")");
      if (search(after, j, crawlPosition(leg))) {
        done = true;
        return false;
      }
      out_.plan.steps.pop_back();
      out_.plan.stances.pop_back();
      if (step > 0) out_.plan.steps.back().magnetise_before_shift = saved_hold;
      transition_ = saved;
      if (backjump_to_ == step) backjump_to_ = -1;  // backed up to here: try the alternatives
      return !halted();
    };
    auto nearTaken = [&](const Eigen::Vector3d& p) {
      // Alternatives should differ: skip footholds next to one already tried.
      for (const Foothold& o : taken) {
        if ((o.p_world - p).norm() < 0.06) return true;
      }
      return false;
    };
    int checked = 0;
    for (Scored& c : scored) {
      if (tried >= cfg_.search_branching) break;
      // Enough alternatives that hold, none with the preferred margins so far: take those.
      if (static_cast<int>(deferred.size() + shortened.size()) >= cfg_.search_branching &&
          checked >= 20)
        break;
      ++checked;
      const Foothold& f = c.f;
      const Eigen::Vector3d& p = f.p_world;
      if (nearTaken(p)) continue;
      ++out_.stats.candidates_checked;
      if (!world_.legFree(T, leg, c.q) || !world_.padRoom(f)) {
        reject(leg, step, p, RejectReason::kCollision);
        ++failed[static_cast<int>(RejectReason::kCollision)];
        continue;
      }
      // The swing at the plan's clearance, else lifted higher over what it hits.
      double clearance = cfg_.swing_clearance_m;
      auto problem = world_.swingProblem(T, leg, cur.feet[li], f, c.touchdown_ankle, clearance,
                                         shift_ev.q[li]);
      while (problem == RejectReason::kCollision && cfg_.swing_clearance_step_m > 0.0 &&
             clearance + cfg_.swing_clearance_step_m <= cfg_.max_swing_clearance_m + 1e-9) {
        clearance += cfg_.swing_clearance_step_m;
        problem = world_.swingProblem(T, leg, cur.feet[li], f, c.touchdown_ankle, clearance,
                                      shift_ev.q[li]);
      }
      if (problem) {
        reject(leg, step, p, *problem);
        ++failed[static_cast<int>(*problem)];
        continue;
      }
      c.clearance_m = clearance;
      PlanStance after = cur;
      after.T_world_base = T;
      after.feet[li] = f;
      after.q = swing_ev.q;
      after.q[li] = c.q;
      std::array<bool, kNumLegs> continuous = kAllContinuous;
      continuous[li] = false;  // the swing leg lands on whichever branch fits
      // Just landed: the new foot is pressed, its magnet not yet on (the next shift, from this
      // pose, checks the stance with all four magnets holding).
      const StanceEvaluation st =
          world_.evaluateStance(after, kAllSupport, g_, stability_, continuous, li);
      if (!st.ok) {
        reject(leg, step, p, st.failure);
        ++failed[static_cast<int>(st.failure)];
        continue;
      }
      // The life ranked on was reach and tilt only; standing there the leg must also keep its
      // branch and clear the structure while the body moves on. A foothold whose leg would soon
      // hit the structure waits behind those that live as long as ranked.
      const Life full = life(j, leg, f, &st.q[li]);
      if (!full.to_end && full.arc_m < life_cur.arc_m + cfg_.min_step_m) {
        reject(leg, step, p, RejectReason::kCollision);
        ++failed[static_cast<int>(RejectReason::kCollision)];
        continue;
      }
      if (lifeValue(full) < c.life - 0.02) {
        c.score -= c.life - lifeValue(full);
        c.life = lifeValue(full);
        shortened.emplace_back(&c, st);
        continue;
      }
      if (!comfortable(st)) {
        deferred.emplace_back(&c, st);
        continue;
      }
      if (!take(c, st)) return done;
    }
    std::stable_sort(shortened.begin(), shortened.end(),
                     [](const auto& a, const auto& b) { return a.first->score > b.first->score; });
    for (const auto* list : {&deferred, &shortened}) {
      for (const auto& [c, st] : *list) {
        if (tried >= cfg_.search_branching) break;
        if (nearTaken(c->f.p_world)) continue;
        if (!take(*c, st)) return done;
      }
    }
    if (tried == 0) {
      last_failure_ = "leg " + toString(leg) + ": no foothold that makes progress";
      if (cfg_.trace) {
        std::string why;
        for (int r = 0; r < 5; ++r) {
          if (failed[r] > 0)
            why += " " + toString(static_cast<RejectReason>(r)) + " " + std::to_string(failed[r]);
        }
        trace("  " + toString(leg) + ": no foothold that makes progress; failed:" + why);
      }
    }
    return false;
  }

  const MapWorld& world_;
  const StaticStabilityChecker& stability_;
  const std::vector<Eigen::Isometry3d>& poses_;
  const Eigen::Vector3d g_;
  const FootholdPlannerConfig& cfg_;
  const std::chrono::steady_clock::time_point t0_;
  std::vector<RejectedFoothold>& rejected_;
  const std::array<Eigen::Vector3d, kNumLegs> nominal_;
  const int last_;
  const double cos_end_;
  const int max_transition_steps_;  ///< 0: unbounded
  const double budget_s_;           ///< the search stops this long after t0
  std::vector<double> arc_;
  std::vector<SurfaceVoxel> voxels_;
  CrawlOutcome out_;
  FootholdPlan best_partial_;
  double best_progress_ = 0.0;
  int best_steps_ = 0;
  int recorded_ = 0;
  int last_progress_expansion_ = 0;
  int last_progress_checks_ = 0;  ///< candidates_checked when the search last got further
  bool stalled_ = false;
  Transition transition_;  ///< under way at the stance being expanded
  int backjump_to_ = -1;   ///< backing up to this step (a transition ran over its bound)
  std::string last_failure_ = "no leg can step";
};

}  // namespace

CrawlOutcome crawlAlongPath(const MapWorld& world, const StaticStabilityChecker& stability,
                            const PlanStance& start, const std::vector<Eigen::Isometry3d>& poses,
                            const Eigen::Vector3d& gravity_world,
                            const FootholdPlannerConfig& config,
                            std::chrono::steady_clock::time_point t0,
                            std::vector<RejectedFoothold>& rejected, bool bounded_only) {
  if (poses.empty()) {
    CrawlOutcome out;
    out.reason = "empty body path";
    return out;
  }
  const double budget_s = config.time_budget_s;
  const int bound = std::max(0, config.max_transition_steps);
  // The path is searched with the transition bound and, when that cut something and found
  // nothing, again without it (a long transition beats none; unless bounded_only). Each search
  // has its own expansion budget (max_search_expansions); the wall-clock guard is shared.
  std::vector<int> bounds = {bound};
  if (bound > 0 && !bounded_only) bounds.push_back(0);
  CrawlOutcome out;
  FootholdSearchStats stats;
  std::vector<std::string> trace;
  for (size_t k = 0; k < bounds.size(); ++k) {
    const bool last = k + 1 == bounds.size();
    out = CrawlSearch(world, stability, poses, gravity_world, config, t0, rejected, bounds[k],
                      budget_s)
              .run(start);
    stats += out.stats;
    if (k > 0) ++stats.unbounded_searches;
    if (config.trace) trace.insert(trace.end(), out.trace.begin(), out.trace.end());
    // A bounded search that cut nothing was the unbounded search.
    if (out.ok || last || out.out_of_time || out.stats.transition_cuts == 0) break;
    if (config.trace)
      trace.push_back("the transition bound left no sequence: searching the path again without it");
  }
  out.stats = stats;
  out.trace = std::move(trace);
  if (out.ok) out.longest_transition = longestTransition(out.plan);
  return out;
}

int longestTransition(const FootholdPlan& plan) {
  if (plan.stances.empty()) return 0;
  const double cos_turn = std::cos(kPi / 4.0);
  std::array<Foothold, kNumLegs> feet = plan.stances.front().feet;
  int longest = 0, first = -1;
  Eigen::Vector3d n_old = Eigen::Vector3d::Zero();
  for (size_t k = 0; k < plan.steps.size(); ++k) {
    const PlanStep& st = plan.steps[k];
    Foothold& foot = feet[index(st.leg)];
    if (first < 0 && foot.n_world.dot(st.to.n_world) < cos_turn) {
      first = static_cast<int>(k);
      n_old = foot.n_world;
    }
    foot = st.to;
    if (first < 0) continue;
    longest = std::max(longest, static_cast<int>(k) - first + 1);
    if (std::none_of(feet.begin(), feet.end(),
                     [&](const Foothold& f) { return f.n_world.dot(n_old) >= cos_turn; }))
      first = -1;
  }
  return longest;
}

}  // namespace ferroclimb::planner_detail

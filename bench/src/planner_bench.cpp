// ferroclimb bench planner: per scene family, N seeded variants (datasets/scene_variants.h); on
// each, our foothold planner and the published heuristic plan on the same true-surface map from
// the same request, in this process, one after the other; every found plan is re-verified by the
// independent checker against the scene's mesh. Per family and planner: success on feasible
// variants, what infeasible ones were answered and how fast, planning time median and p95 (found
// plans), steps and steps per concave transition (docs/PLANNER.md: from the first foot onto the
// new surface to the last), the smallest stability and adhesion margins, checker rejections.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <iostream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "ferroclimb/bench/planner_bench.h"
#include "ferroclimb/core/atomic_file.h"
#include "ferroclimb/core/errors.h"
#include "ferroclimb/core/plan_transitions.h"
#include "ferroclimb/core/robot_model.h"
#include "ferroclimb/datasets/scene_mesh.h"
#include "ferroclimb/datasets/scene_variants.h"
#include "ferroclimb/foothold_planner/foothold_planner.h"
#include "ferroclimb/foothold_planner/heuristic_planner.h"
#include "ferroclimb/foothold_planner/plan_checker.h"
#include "ferroclimb/mapping/surface_map.h"
#include "variant_bench_options.h"

namespace ferroclimb::bench {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// Every family but floor_wall_ceiling (two corners; `bench climb`'s), which --families may name.
std::vector<std::string> defaultFamilies() {
  std::vector<std::string> out;
  for (const std::string& f : sceneVariantFamilies())
    if (f != "floor_wall_ceiling") out.push_back(f);
  return out;
}

struct Options : VariantOptions {
  Options() { families = defaultFamilies(); }
  int max_transition_steps = FootholdPlannerConfig{}.max_transition_steps;
  std::string planner = "bitstar";
  std::string out;
  std::string robot = FERROCLIMB_SOURCE_DIR "/config/magnecko.yaml";
  bool baseline = true;
};

const char* const kUsage =
    "usage: ferroclimb bench planner [--variants N] [--families a,b] [--seed N] [--time-budget S] "
    "[--max-transition-steps N] [--planner NAME] [--out DIR] [--robot FILE] [--no-baseline]";

Options parseOptions(const std::vector<std::string>& args) {
  Options o;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    const bool has_value = i + 1 < args.size();
    if (a == "--no-baseline") {
      o.baseline = false;
      continue;
    }
    if (!has_value)
      throw InputError("bench planner: unknown or incomplete argument '" + a + "'; " + kUsage);
    const std::string& value = args[++i];
    if (parseVariantOption("planner", a, value, &o)) continue;
    if (a == "--max-transition-steps") {
      const double n = parseBenchNumber("planner", a, value);
      if (n < 0 || n != std::floor(n))
        throw InputError(
            "bench planner: --max-transition-steps needs a non-negative integer (0: no bound), got "
            "'" +
            value + "'");
      o.max_transition_steps = static_cast<int>(n);
    } else if (a == "--planner") {
      if (value != "rrtconnect" && value != "rrtstar" && value != "prmstar" && value != "bitstar")
        throw InputError(
            "bench planner: --planner must be rrtconnect|rrtstar|prmstar|bitstar, got '" + value +
            "'");
      o.planner = value;
    } else if (a == "--out") {
      o.out = value;
    } else if (a == "--robot") {
      o.robot = value;
    } else if (a == "--data") {
      // The program forwards its data folder to every benchmark; variants need none.
    } else {
      throw InputError("bench planner: unknown argument '" + a + "'; " + kUsage);
    }
  }
  return o;
}

// Steps of the plan's longest concave transition (core/plan_transitions.h; the planner counts the
// same way for its max_transition_steps bound); -1 when the plan does not cross.
int transitionSteps(const FootholdPlan& plan) {
  int longest = -1;
  for (const PlanTransition& t : planTransitions(plan)) longest = std::max(longest, t.steps());
  return longest;
}

struct Attempt {
  PlanStatus status = PlanStatus::kNoPath;
  std::string message;
  double time_s = 0.0;
  int steps = 0;
  int transition_steps = -1;
  double min_stability = 0.0, min_adhesion = 0.0;
  bool checked = false, check_ok = false;
  std::string check_summary;
  FootholdSearchStats search;
  int body_paths = 0;
};

struct Tally {
  int feasible = 0, found_feasible = 0, infeasible = 0, refused_infeasible = 0;
  int found_infeasible = 0, rejected = 0;
  std::vector<double> time_found_s, time_infeasible_s, steps, transition_steps;
  double min_stability = std::numeric_limits<double>::infinity();
  double min_adhesion = std::numeric_limits<double>::infinity();
  std::map<std::string, int> statuses;

  void add(const Attempt& a, bool variant_feasible) {
    ++statuses[toString(a.status)];
    const bool found = a.status == PlanStatus::kFound;
    if (variant_feasible) {
      ++feasible;
      // Success: a plan the checker accepts.
      if (found && a.check_ok) ++found_feasible;
    } else {
      ++infeasible;
      if (found)
        ++found_infeasible;
      else {
        ++refused_infeasible;
        time_infeasible_s.push_back(a.time_s);
      }
    }
    if (!found) return;
    time_found_s.push_back(a.time_s);
    steps.push_back(a.steps);
    if (a.transition_steps >= 0) transition_steps.push_back(a.transition_steps);
    min_stability = std::min(min_stability, a.min_stability);
    min_adhesion = std::min(min_adhesion, a.min_adhesion);
    if (a.checked && !a.check_ok) ++rejected;
  }
};

Attempt judge(const PlanResult& r, double time_s, const SceneMesh& mesh, const RobotModel& robot,
              const SceneGoal& goal, const StaticStabilityConfig& stability) {
  Attempt a;
  a.status = r.status;
  a.message = r.message;
  a.time_s = time_s;
  a.search = r.search;
  a.body_paths = r.body_paths;
  if (r.status != PlanStatus::kFound) return a;
  a.steps = static_cast<int>(r.plan.steps.size());
  a.transition_steps = transitionSteps(r.plan);
  a.min_stability = r.plan.minStabilityMargin();
  a.min_adhesion = r.plan.minAdhesionMargin();
  PlanCheckConfig check;
  check.stability = stability;
  const PlanCheckReport report = checkPlan(
      mesh, robot, r.plan,
      PlanGoal{goal.base_position_world, goal.base_normal_world, goal.tolerance_m}, check);
  a.checked = true;
  a.check_ok = report.ok;
  a.check_summary = report.summary();
  return a;
}

nlohmann::json attemptJson(const Attempt& a) {
  nlohmann::json j = {{"status", toString(a.status)}, {"time_s", a.time_s}};
  if (!a.message.empty()) j["message"] = a.message;
  j["body_paths"] = a.body_paths;
  j["search"] = {{"expansions", a.search.expansions},
                 {"transition_cuts", a.search.transition_cuts},
                 {"unbounded_searches", a.search.unbounded_searches}};
  if (a.status == PlanStatus::kFound) {
    j["steps"] = a.steps;
    if (a.transition_steps >= 0) j["transition_steps"] = a.transition_steps;
    j["min_stability_margin"] = a.min_stability;
    j["min_adhesion_margin"] = a.min_adhesion;
    j["checker_ok"] = a.check_ok;
    j["checker"] = a.check_summary;
  }
  return j;
}

nlohmann::json tallyJson(const Tally& t, double budget_s) {
  nlohmann::json statuses = nlohmann::json::object();
  for (const auto& [k, v] : t.statuses) statuses[k] = v;
  const double max_refusal =
      t.time_infeasible_s.empty()
          ? std::nan("")
          : *std::max_element(t.time_infeasible_s.begin(), t.time_infeasible_s.end());
  return {{"feasible", t.feasible},
          {"succeeded_on_feasible", t.found_feasible},
          {"success_rate",
           t.feasible ? nlohmann::json(double(t.found_feasible) / t.feasible) : nlohmann::json()},
          {"infeasible", t.infeasible},
          {"not_found_on_infeasible", t.refused_infeasible},
          {"found_on_infeasible", t.found_infeasible},
          {"infeasible_answer_time_median_s", jsonNumber(percentile(t.time_infeasible_s, 0.5))},
          {"infeasible_answer_time_max_s", jsonNumber(max_refusal)},
          {"infeasible_answered_within_budget",
           t.time_infeasible_s.empty() || max_refusal <= budget_s * 1.05 + 0.5},
          {"planning_time_median_s", jsonNumber(percentile(t.time_found_s, 0.5))},
          {"planning_time_p95_s", jsonNumber(percentile(t.time_found_s, 0.95))},
          {"steps_median", jsonNumber(percentile(t.steps, 0.5))},
          {"steps_min", jsonNumber(percentile(t.steps, 0.0))},
          {"steps_max", jsonNumber(percentile(t.steps, 1.0))},
          {"transition_steps_median", jsonNumber(percentile(t.transition_steps, 0.5))},
          {"transition_steps_max", jsonNumber(percentile(t.transition_steps, 1.0))},
          {"min_stability_margin", jsonNumber(t.min_stability)},
          {"min_adhesion_margin", jsonNumber(t.min_adhesion)},
          {"checker_rejections", t.rejected},
          {"statuses", statuses}};
}

void printRow(const std::string& family, const std::string& planner, const Tally& t) {
  const std::string success = t.feasible ? std::to_string(t.found_feasible) + "/" +
                                               std::to_string(t.feasible) + " " +
                                               fixed(100.0 * t.found_feasible / t.feasible, 0) + "%"
                                         : "-";
  const std::string time = fixed(percentile(t.time_found_s, 0.5), 2) + " / " +
                           fixed(percentile(t.time_found_s, 0.95), 2);
  const std::string steps = t.steps.empty() ? "-"
                                            : fixed(percentile(t.steps, 0.5), 0) + " [" +
                                                  fixed(percentile(t.steps, 0.0), 0) + "-" +
                                                  fixed(percentile(t.steps, 1.0), 0) + "]";
  const std::string transition = t.transition_steps.empty()
                                     ? "-"
                                     : fixed(percentile(t.transition_steps, 0.5), 0) + " / " +
                                           fixed(percentile(t.transition_steps, 1.0), 0);
  const std::string margins =
      t.steps.empty() ? "-" : fixed(t.min_stability, 2) + " / " + fixed(t.min_adhesion, 2);
  const std::string infeasible =
      t.infeasible ? std::to_string(t.refused_infeasible) + "/" + std::to_string(t.infeasible) +
                         " in " + fixed(percentile(t.time_infeasible_s, 1.0), 1) + " s"
                   : "-";
  std::printf("%-16s %-9s %-13s %-13s %-14s %-9s %-11s %-5d %s\n", family.c_str(), planner.c_str(),
              success.c_str(), time.c_str(), steps.c_str(), transition.c_str(), margins.c_str(),
              t.rejected, infeasible.c_str());
}

using PlanFunction =
    std::function<PlanResult(const RobotModel&, const SurfaceMap&, const PlanRequest&)>;

}  // namespace

int runPlannerBench(const std::vector<std::string>& args) {
  const Options o = parseOptions(args);
  const RobotModel robot = RobotModel::load(o.robot);
  const SceneVariantConfig variant_config = SceneVariantConfig::forRobot(robot);
  if (!o.out.empty()) {
    std::error_code ec;
    fs::create_directories(fs::path(o.out) / "variants", ec);
    if (!ec) fs::create_directories(fs::path(o.out) / "traces", ec);
    if (ec) throw InputError(o.out + ": cannot create the output folder (" + ec.message() + ")");
  }

  FootholdPlannerConfig ours_config;
  ours_config.planner = o.planner;
  ours_config.time_budget_s = o.time_budget_s;
  ours_config.max_transition_steps = o.max_transition_steps;
  // With --out, the search trace of every plan of ours that fails goes to DIR/traces/.
  ours_config.trace = !o.out.empty();
  HeuristicPlannerConfig heuristic_config;
  std::vector<std::pair<std::string, PlanFunction>> planners;
  planners.emplace_back("ours",
                        [&](const RobotModel& r, const SurfaceMap& m, const PlanRequest& req) {
                          return FootholdPlanner(r, m, ours_config).plan(req);
                        });
  if (o.baseline) {
    planners.emplace_back("heuristic",
                          [&](const RobotModel& r, const SurfaceMap& m, const PlanRequest& req) {
                            return HeuristicPlanner(r, m, heuristic_config).plan(req);
                          });
  }

  nlohmann::json variants_json = nlohmann::json::array();
  std::map<std::string, std::map<std::string, Tally>> tallies;  // family -> planner
  std::map<std::string, Tally> totals;
  std::map<std::string, Tally> corner_totals;
  const auto t_start = Clock::now();
  const int total = o.variants * static_cast<int>(o.families.size());
  int done = 0;
  for (const std::string& family : o.families) {
    for (int i = 0; i < o.variants; ++i) {
      const SceneVariant v = makeSceneVariant(family, o.seed, i, variant_config);
      if (!o.out.empty()) {
        writeTextAtomically((fs::path(o.out) / "variants" / (v.scene.name + ".yaml")).string(),
                            v.yaml);
      }
      const SceneMesh mesh(v.scene);
      const SurfaceMap map = SurfaceMap::fromScene(mesh, robot.adhesion());
      const PlanRequest request = makePlanRequest(v.scene, map, robot, "start", "goal");
      const SceneGoal& goal = *v.scene.findGoal("goal");
      nlohmann::json vj = {{"family", family},
                           {"index", i},
                           {"scene", v.scene.name},
                           {"feasible", v.feasible},
                           {"reason", v.reason}};
      std::string progress;
      for (const auto& [name, plan] : planners) {
        const auto t0 = Clock::now();
        const PlanResult r = plan(robot, map, request);
        const double wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
        const Attempt a = judge(r, wall_s, mesh, robot, goal, ours_config.stability);
        if (!r.trace.empty() && v.feasible && !(a.status == PlanStatus::kFound && a.check_ok)) {
          std::string text = toString(r.status) + ": " + r.message + "\n";
          for (const std::string& line : r.trace) text += line + "\n";
          writeTextAtomically(
              (fs::path(o.out) / "traces" / (v.scene.name + "_" + name + ".txt")).string(), text);
        }
        tallies[family][name].add(a, v.feasible);
        totals[name].add(a, v.feasible);
        if (v.concave_transitions > 0) corner_totals[name].add(a, v.feasible);
        vj[name] = attemptJson(a);
        progress += " " + name + " " + toString(a.status) + " " + fixed(a.time_s, 2) + " s" +
                    (a.checked && !a.check_ok ? " (checker rejects)" : "");
      }
      variants_json.push_back(vj);
      ++done;
      std::cerr << "bench planner: " << done << "/" << total << " " << v.scene.name
                << (v.feasible ? "" : " (infeasible)") << ":" << progress << " ["
                << fixed(std::chrono::duration<double>(Clock::now() - t_start).count(), 0)
                << " s]\n";
    }
  }

  std::printf(
      "\nfoothold planner on %d seeded variants per family (seed %llu), true-surface maps; %s with "
      "a %.1f s budget and at most %d steps per transition (0: no bound) beside the published "
      "heuristic\n",
      o.variants, static_cast<unsigned long long>(o.seed), o.planner.c_str(), o.time_budget_s,
      o.max_transition_steps);
  std::printf("%-16s %-9s %-13s %-13s %-14s %-9s %-11s %-5s %s\n", "family", "planner", "success",
              "time med/p95", "steps med[rng]", "trans.", "stab/adh", "rej.",
              "infeasible: not found, slowest");
  for (const std::string& family : o.families)
    for (const auto& [name, plan] : planners) printRow(family, name, tallies[family][name]);
  for (const auto& [name, plan] : planners) printRow("all", name, totals[name]);
  if (!corner_totals.empty())
    for (const auto& [name, plan] : planners) printRow("corners", name, corner_totals[name]);

  // The targets, judged on our planner.
  const Tally& ours = totals["ours"];
  const double success = ours.feasible ? double(ours.found_feasible) / ours.feasible : std::nan("");
  std::printf("\ntargets (ours): success on feasible variants %s (>= 98%%)",
              fixed(100 * success, 1).c_str());
  if (corner_totals.count("ours")) {
    const Tally& c = corner_totals["ours"];
    std::printf(
        "; corner median planning time %s s (<= 1 s); steps per concave transition median %s, max "
        "%s (<= 6)",
        fixed(percentile(c.time_found_s, 0.5), 2).c_str(),
        fixed(percentile(c.transition_steps, 0.5), 0).c_str(),
        fixed(percentile(c.transition_steps, 1.0), 0).c_str());
  }
  std::printf("; checker rejections %d (0)\n", ours.rejected);

  if (!o.out.empty()) {
    nlohmann::json families = nlohmann::json::object();
    for (const std::string& family : o.families)
      for (const auto& [name, plan] : planners)
        families[family][name] = tallyJson(tallies[family][name], o.time_budget_s);
    nlohmann::json all = nlohmann::json::object(), corners = nlohmann::json::object();
    for (const auto& [name, plan] : planners) {
      all[name] = tallyJson(totals[name], o.time_budget_s);
      if (corner_totals.count(name))
        corners[name] = tallyJson(corner_totals[name], o.time_budget_s);
    }
    const nlohmann::json out = {{"benchmark", "planner"},
                                {"variants_per_family", o.variants},
                                {"seed", o.seed},
                                {"time_budget_s", o.time_budget_s},
                                {"max_transition_steps", o.max_transition_steps},
                                {"planner", o.planner},
                                {"baseline", o.baseline ? "heuristic" : "none"},
                                {"families", families},
                                {"all", all},
                                {"corners", corners},
                                {"variants", variants_json}};
    const std::string path = (fs::path(o.out) / "planner_bench.json").string();
    writeTextAtomically(path, out.dump(2) + "\n");
    std::printf("wrote %s\n", path.c_str());
  }
  return ours.rejected == 0 ? 0 : 1;
}

}  // namespace ferroclimb::bench

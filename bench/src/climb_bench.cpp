// ferroclimb bench climb: per family, N seeded variants; on each, an autonomous climb from an empty
// map (`ferroclimb climb`) and, as the baseline, the planner's plan on the true surfaces walked by
// the same MPC (`ferroclimb plan`, then `ferroclimb sim --plan`). Each run is a child process of
// this program, at most --jobs at a time, with its output in its own folder; the figures are read
// from the report.json files the commands write.

#include "ferroclimb/bench/climb_bench.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <deque>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "ferroclimb/core/atomic_file.h"
#include "ferroclimb/core/errors.h"
#include "ferroclimb/core/robot_model.h"
#include "ferroclimb/datasets/scene_variants.h"
#include "variant_bench_options.h"

extern char** environ;

namespace ferroclimb::bench {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
const double kNaN = std::numeric_limits<double>::quiet_NaN();

const std::vector<std::string> kDefaultFamilies = {
    "ground_to_wall", "wall_to_ceiling", "ceiling_to_wall", "wall_to_ground", "floor_wall_ceiling"};

struct Options : VariantOptions {
  Options() {
    families = kDefaultFamilies;
    variants = 20;
  }
  int jobs = 2;
  double time_limit_s = 120.0;
  double wall_limit_s = 1800.0;
  std::string latency = "measured";
  std::string state = "estimated";
  bool baseline = true;
  std::string out;
  std::string robot;
  std::string data = FERROCLIMB_SOURCE_DIR;
  bool help = false;
};

const char* const kUsage =
    "usage: ferroclimb bench climb [--variants N] [--families a,b] [--seed N] [--jobs J] "
    "[--time-limit S] [--latency measured|fixed] [--state estimated|truth] [--no-baseline] "
    "[--wall-limit S] [--robot FILE] --out DIR";

const char* const kHelp =
    "Climbs each seeded variant of each scene family autonomously from an empty map (ferroclimb\n"
    "climb) and, as the baseline, walks the planner's plan made on the variant's true surfaces\n"
    "with the same MPC (ferroclimb plan, then ferroclimb sim --plan). Prints a table per family\n"
    "on stdout and one progress line per finished run on stderr. Exit 0; 1 when a climb fell;\n"
    "2 on bad arguments.\n"
    "\n"
    "  --variants N      variants per family (default 20)\n"
    "  --families a,b    scene families (default: ground_to_wall, wall_to_ceiling,\n"
    "                    ceiling_to_wall, wall_to_ground, floor_wall_ceiling)\n"
    "  --seed N          variant seed (default 1); variant i is climbed with seed N + i\n"
    "  --jobs J          runs at once, each a child process (default 2)\n"
    "  --time-limit S    simulated seconds per climb and per baseline walk (default 120;\n"
    "                    floor_wall_ceiling gets twice that: two corners)\n"
    "  --latency L       the agent's jobs: measured (their CPU time, default) | fixed (20 ms per\n"
    "                    frame, 0.5 s per plan: the same runs on every machine)\n"
    "  --state S         estimated (default) | truth\n"
    "  --no-baseline     climbs only\n"
    "  --wall-limit S    a run still going after this many wall-clock seconds is killed and\n"
    "                    counted as crashed (default 1800)\n"
    "  --time-budget S   the baseline planner's wall-clock guard, s (default 30)\n"
    "  --out DIR         required: DIR/climb_bench.json, DIR/variants/, DIR/climb/, "
    "DIR/known_map/\n"
    "  --robot FILE      robot configuration (default config/magnecko.yaml)\n";

Options parseOptions(const std::vector<std::string>& args) {
  Options o;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--help" || a == "-h") {
      o.help = true;
      continue;
    }
    if (a == "--no-baseline") {
      o.baseline = false;
      continue;
    }
    if (i + 1 >= args.size())
      throw InputError("bench climb: unknown or incomplete argument '" + a + "'; " + kUsage);
    const std::string& value = args[++i];
    if (parseVariantOption("climb", a, value, &o)) continue;
    if (a == "--jobs") {
      const double j = parseBenchNumber("climb", a, value);
      if (j < 1 || j > 64 || j != std::floor(j))
        throw InputError("bench climb: --jobs needs an integer from 1 to 64, got '" + value + "'");
      o.jobs = static_cast<int>(j);
    } else if (a == "--time-limit" || a == "--wall-limit") {
      const double s = parseBenchNumber("climb", a, value);
      if (!(s > 0))
        throw InputError("bench climb: " + a + " must be a positive number of seconds, got '" +
                         value + "'");
      (a == "--time-limit" ? o.time_limit_s : o.wall_limit_s) = s;
    } else if (a == "--latency") {
      if (value != "measured" && value != "fixed")
        throw InputError("bench climb: --latency must be measured or fixed, got '" + value + "'");
      o.latency = value;
    } else if (a == "--state") {
      if (value != "estimated" && value != "truth")
        throw InputError("bench climb: --state must be estimated or truth, got '" + value + "'");
      o.state = value;
    } else if (a == "--out") {
      o.out = value;
    } else if (a == "--robot") {
      o.robot = value;
    } else if (a == "--data") {
      o.data = value;  // forwarded by the program: where config/ lives
    } else {
      throw InputError("bench climb: unknown argument '" + a + "'; " + kUsage);
    }
  }
  if (!o.help && o.out.empty())
    throw InputError(std::string("bench climb: --out DIR is required; ") + kUsage);
  if (o.robot.empty()) o.robot = o.data + "/config/magnecko.yaml";
  return o;
}

std::string num(double v) {
  std::ostringstream s;
  s.precision(17);
  s << v;
  return s.str();
}

nlohmann::json readJson(const std::string& path) {
  std::ifstream in(path);
  if (!in) return nullptr;
  try {
    return nlohmann::json::parse(in);
  } catch (const std::exception&) {
    return nullptr;
  }
}

/// One variant: its climb and its baseline, each a chain of commands run one after the other.
struct Variant {
  std::string family;
  int index = 0;
  std::uint64_t seed = 0;
  std::string name;
  std::string scene_file;
  double time_limit_s = 0.0;
  bool feasible = true;  ///< by construction (SceneVariant::feasible)
  // Results, filled as the runs end.
  nlohmann::json climb;     ///< the climb's row (null until it ended)
  nlohmann::json baseline;  ///< the baseline's row
};

/// A child process chain: `commands` in order, the next one started when the previous one exited
/// 0 (else the chain stops there).
struct Run {
  size_t variant = 0;
  bool is_climb = true;
  std::vector<std::vector<std::string>> commands;
  std::string log;
  size_t next = 0;
  pid_t pid = -1;
  Clock::time_point started;
  std::vector<int> exit_codes;  ///< per command run: exit code, or -signal
  bool killed = false;
};

pid_t spawn(const std::vector<std::string>& argv, const std::string& log) {
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log.c_str(),
                                   O_WRONLY | O_CREAT | O_APPEND, 0644);
  posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, "/proc/self/exe", &actions, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0)
    throw RunError("bench climb: cannot start a child process: " + std::string(strerror(rc)));
  return pid;
}

nlohmann::json climbRow(const Variant& v, const Run& run, const std::string& dir) {
  nlohmann::json row = {
      {"variant", v.name}, {"family", v.family}, {"index", v.index}, {"seed", v.seed}};
  const nlohmann::json r = readJson(dir + "/report.json");
  const int code = run.exit_codes.empty() ? -1 : run.exit_codes.back();
  if (r.is_null() || run.killed || code < 0 || code == 2) {
    row["status"] = "crashed";
    row["reason"] = run.killed ? "killed after the wall-clock limit"
                    : code < 0 ? "signal " + std::to_string(-code)
                               : "exit " + std::to_string(code) + " without a report";
    return row;
  }
  row["status"] = r.value("status", "");
  row["reason"] = r.value("reason", "");
  row["fell"] = r.value("fell", false);
  row["steps"] = r.value("steps", 0);
  row["sim_time_s"] = r.value("sim_time_s", kNaN);
  row["replans"] = r.value("replans", 0);
  row["frames"] = r.value("frames", 0);
  row["real_time_factor"] = r.value("real_time_factor", kNaN);
  row["transitions"] = r.value("transitions", nlohmann::json::array());
  nlohmann::json plans_ms = nlohmann::json::array();
  for (const auto& p : r.value("plans", nlohmann::json::array()))
    plans_ms.push_back(p.value("cpu_ms", kNaN));
  row["planning_ms"] = plans_ms;
  row["late_plans"] = r.contains("agent_latency") ? r["agent_latency"].value("late_plans", 0) : 0;
  row["walked_check_ok"] =
      r.contains("walked_check") ? r["walked_check"].value("ok", false) : false;
  if (r.contains("map")) {
    row["map_coverage"] = r["map"].value("coverage", kNaN);
    row["map_precision"] = r["map"].value("precision", kNaN);
  }
  if (r.contains("estimate"))
    row["estimate_error_max_m"] = r["estimate"].value("position_error_max_m", kNaN);
  return row;
}

nlohmann::json baselineRow(const Run& run, const std::string& dir) {
  nlohmann::json row;
  if (run.killed) return {{"status", "crashed"}, {"reason", "killed after the wall-clock limit"}};
  if (run.exit_codes.empty()) return {{"status", "crashed"}, {"reason", "not run"}};
  if (run.exit_codes.size() == 1) {
    const int code = run.exit_codes[0];
    if (code == 1) return {{"status", "no_plan"}, {"reason", "the planner found no plan"}};
    return {{"status", "crashed"}, {"reason", "plan exit " + std::to_string(code)}};
  }
  const nlohmann::json r = readJson(dir + "/report.json");
  if (r.is_null()) return {{"status", "crashed"}, {"reason", "sim wrote no report"}};
  const bool fell = r.value("fell", false);
  const std::string failure = r.value("failure", "");
  // time_limit only when nothing else ended the walk; a plan walked to its end short of the goal
  // is "stopped".
  std::string status = "stopped";
  if (r.value("goal_reached", false) && failure.empty()) {
    status = "goal";
  } else if (fell) {
    status = "fell";
  } else if (failure.rfind("safe hold", 0) == 0) {
    status = "hold";
  } else if (failure.empty()) {
    status = "time_limit";
  }
  return {{"status", status},
          {"reason", failure},
          {"fell", fell},
          {"steps", r.value("steps", 0)},
          {"sim_time_s", r.value("sim_time_s", kNaN)}};
}

struct FamilySummary {
  int variants = 0, goal = 0, fell = 0, hold = 0, no_path = 0, time_limit = 0, crashed = 0;
  int baseline_runs = 0, baseline_goal = 0, baseline_fell = 0;
  std::vector<double> transition_s, planning_ms, rtf, goal_time_s;
};

std::map<std::string, FamilySummary> summarize(const std::vector<Variant>& variants) {
  std::map<std::string, FamilySummary> out;
  for (const Variant& v : variants) {
    FamilySummary& f = out[v.family];
    if (!v.climb.is_null()) {
      ++f.variants;
      const std::string s = v.climb.value("status", "");
      if (s == "goal")
        ++f.goal;
      else if (s == "fell")
        ++f.fell;
      else if (s == "hold")
        ++f.hold;
      else if (s == "no_path")
        ++f.no_path;
      else if (s == "time_limit")
        ++f.time_limit;
      else
        ++f.crashed;
      for (const auto& t : v.climb.value("transitions", nlohmann::json::array()))
        if (t.value("complete", false)) f.transition_s.push_back(t.value("time_s", kNaN));
      for (const auto& ms : v.climb.value("planning_ms", nlohmann::json::array()))
        if (ms.is_number()) f.planning_ms.push_back(ms.get<double>());
      if (v.climb.contains("real_time_factor") && v.climb["real_time_factor"].is_number())
        f.rtf.push_back(v.climb["real_time_factor"].get<double>());
      if (s == "goal") f.goal_time_s.push_back(v.climb.value("sim_time_s", kNaN));
    }
    if (!v.baseline.is_null()) {
      ++f.baseline_runs;
      const std::string s = v.baseline.value("status", "");
      if (s == "goal") ++f.baseline_goal;
      if (s == "fell") ++f.baseline_fell;
    }
  }
  return out;
}

nlohmann::json benchJson(const Options& o, const std::vector<Variant>& variants, double wall_s) {
  nlohmann::json families = nlohmann::json::object();
  for (const auto& [name, f] : summarize(variants)) {
    families[name] = {{"variants", f.variants},
                      {"goal", f.goal},
                      {"fell", f.fell},
                      {"hold", f.hold},
                      {"no_path", f.no_path},
                      {"time_limit", f.time_limit},
                      {"crashed", f.crashed},
                      {"transition_median_s", jsonNumber(percentile(f.transition_s, 0.5))},
                      {"transitions_complete", f.transition_s.size()},
                      {"planning_median_ms", jsonNumber(percentile(f.planning_ms, 0.5))},
                      {"planning_p99_ms", jsonNumber(percentile(f.planning_ms, 0.99))},
                      {"real_time_factor_median", jsonNumber(percentile(f.rtf, 0.5))},
                      {"real_time_factor_max", jsonNumber(percentile(f.rtf, 1.0))},
                      {"goal_time_median_s", jsonNumber(percentile(f.goal_time_s, 0.5))},
                      {"baseline_runs", f.baseline_runs},
                      {"baseline_goal", f.baseline_goal},
                      {"baseline_fell", f.baseline_fell}};
  }
  nlohmann::json rows = nlohmann::json::array();
  for (const Variant& v : variants) {
    nlohmann::json row = v.climb.is_null() ? nlohmann::json{{"variant", v.name}} : v.climb;
    row["scene_file"] = v.scene_file;
    row["feasible"] = v.feasible;
    row["baseline"] = v.baseline;
    rows.push_back(row);
  }
  return {{"benchmark", "climb"},  {"seed", o.seed},       {"variants_per_family", o.variants},
          {"latency", o.latency},  {"state", o.state},     {"time_limit_s", o.time_limit_s},
          {"wall_time_s", wall_s}, {"families", families}, {"runs", rows}};
}

void printTable(const std::vector<Variant>& variants, const Options& o) {
  std::cout << "bench climb: autonomous climbs from an empty map (latency " << o.latency
            << ", state " << o.state << "), beside the planner's plan on the true surfaces walked "
            << "by the same MPC\n\n";
  std::cout << "| family | climbs | goal | fell | hold | no_path | time_limit | crashed | "
               "transition median s | planning median / p99 ms | rtf median / max | known map: "
               "goal / fell |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& [name, f] : summarize(variants)) {
    std::cout << "| " << name << " | " << f.variants << " | " << f.goal << " | " << f.fell << " | "
              << f.hold << " | " << f.no_path << " | " << f.time_limit << " | " << f.crashed
              << " | " << fixed(percentile(f.transition_s, 0.5), 1) << " (" << f.transition_s.size()
              << ") | " << fixed(percentile(f.planning_ms, 0.5), 0) << " / "
              << fixed(percentile(f.planning_ms, 0.99), 0) << " | "
              << fixed(percentile(f.rtf, 0.5), 2) << " / " << fixed(percentile(f.rtf, 1.0), 2)
              << " | ";
    if (f.baseline_runs > 0) {
      std::cout << f.baseline_goal << "/" << f.baseline_runs << " / " << f.baseline_fell;
    } else {
      std::cout << "-";
    }
    std::cout << " |\n";
  }
}

}  // namespace

int runClimbBench(const std::vector<std::string>& args) {
  const Options o = parseOptions(args);
  if (o.help) {
    std::cout << kUsage << "\n\n" << kHelp;
    return 0;
  }
  // Bad robot files are the user's input: named here, not in every child's log.
  (void)RobotModel::load(o.robot);
  const Clock::time_point t0 = Clock::now();
  std::error_code ec;
  fs::create_directories(o.out + "/variants", ec);
  if (ec) throw RunError("bench climb: cannot create " + o.out + "/variants: " + ec.message());
  const SceneVariantConfig config;
  std::vector<Variant> variants;
  for (const std::string& family : o.families) {
    for (int i = 0; i < o.variants; ++i) {
      const SceneVariant sv = makeSceneVariant(family, o.seed, i, config);
      Variant v;
      v.family = family;
      v.index = i;
      v.seed = o.seed + static_cast<std::uint64_t>(i);
      v.name = family + "_" + std::to_string(i);
      v.scene_file = o.out + "/variants/" + v.name + ".yaml";
      v.time_limit_s = o.time_limit_s * std::max(1, sv.concave_transitions);
      v.feasible = sv.feasible;
      writeTextAtomically(v.scene_file, sv.yaml);
      variants.push_back(v);
    }
  }
  // The runs: every climb first (the benchmark's figure), then the baselines.
  std::deque<Run> queue;
  for (size_t k = 0; k < variants.size(); ++k) {
    const Variant& v = variants[k];
    const std::string dir = o.out + "/climb/" + v.name;
    fs::create_directories(o.out + "/climb", ec);
    Run run;
    run.variant = k;
    run.is_climb = true;
    run.log = o.out + "/climb/" + v.name + ".log";
    run.commands.push_back({"ferroclimb", "climb", "--scene", v.scene_file, "--seed",
                            std::to_string(v.seed), "--latency", o.latency, "--state", o.state,
                            "--time-limit", num(v.time_limit_s), "--robot", o.robot, "--quiet",
                            "--out", dir});
    queue.push_back(run);
  }
  if (o.baseline) {
    for (size_t k = 0; k < variants.size(); ++k) {
      const Variant& v = variants[k];
      const std::string dir = o.out + "/known_map/" + v.name;
      fs::create_directories(dir, ec);
      if (ec) throw RunError("bench climb: cannot create " + dir + ": " + ec.message());
      Run run;
      run.variant = k;
      run.is_climb = false;
      run.log = dir + ".log";
      run.commands.push_back({"ferroclimb", "plan", "--scene", v.scene_file, "--seed",
                              std::to_string(v.seed), "--time-budget", num(o.time_budget_s),
                              "--robot", o.robot, "--out", dir + "/plan.json"});
      run.commands.push_back({"ferroclimb", "sim", "--scene", v.scene_file, "--plan",
                              dir + "/plan.json", "--controller", "mpc", "--state", o.state,
                              "--seed", std::to_string(v.seed), "--duration", num(v.time_limit_s),
                              "--robot", o.robot, "--quiet", "--out", dir + "/walk"});
      queue.push_back(run);
    }
  }
  const size_t total = queue.size();
  size_t done = 0;
  bool any_fell = false;
  std::map<pid_t, Run> running;
  auto startNext = [&](Run run) {
    if (run.next == 0) fs::remove(run.log, ec);  // a chain's commands share one log
    run.started = Clock::now();
    run.pid = spawn(run.commands[run.next], run.log);
    running.emplace(run.pid, std::move(run));
  };
  auto finish = [&](Run& run) {
    Variant& v = variants[run.variant];
    if (run.is_climb) {
      v.climb = climbRow(v, run, o.out + "/climb/" + v.name);
      if (v.climb.value("status", "") == "fell") any_fell = true;
    } else {
      v.baseline = baselineRow(run, o.out + "/known_map/" + v.name + "/walk");
    }
    ++done;
    const nlohmann::json& row = run.is_climb ? v.climb : v.baseline;
    std::fprintf(stderr, "bench climb [%zu/%zu] %s %s: %s%s%s\n", done, total,
                 run.is_climb ? "climb" : "known map", v.name.c_str(),
                 row.value("status", "").c_str(), row.value("reason", "").empty() ? "" : " (",
                 row.value("reason", "").empty() ? "" : (row.value("reason", "") + ")").c_str());
    writeTextAtomically(
        o.out + "/climb_bench.json",
        benchJson(o, variants, std::chrono::duration<double>(Clock::now() - t0).count()).dump(2) +
            "\n");
  };
  while (!queue.empty() || !running.empty()) {
    while (!queue.empty() && static_cast<int>(running.size()) < o.jobs) {
      Run run = std::move(queue.front());
      queue.pop_front();
      startNext(std::move(run));
    }
    int status = 0;
    const pid_t pid = waitpid(-1, &status, WNOHANG);
    if (pid <= 0) {
      // Nothing ended: kill what ran past the wall-clock limit, then wait a little.
      for (auto& [p, run] : running) {
        if (!run.killed &&
            std::chrono::duration<double>(Clock::now() - run.started).count() > o.wall_limit_s) {
          run.killed = true;
          kill(p, SIGKILL);
        }
      }
      usleep(50000);
      continue;
    }
    auto it = running.find(pid);
    if (it == running.end()) continue;
    Run run = std::move(it->second);
    running.erase(it);
    run.exit_codes.push_back(WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status));
    ++run.next;
    const bool go_on = !run.killed && run.exit_codes.back() == 0 && run.next < run.commands.size();
    if (go_on) {
      startNext(std::move(run));
    } else {
      finish(run);
    }
  }
  printTable(variants, o);
  std::cout << "\nwall time " << fixed(std::chrono::duration<double>(Clock::now() - t0).count(), 0)
            << " s; " << o.out << "/climb_bench.json\n";
  return any_fell ? 1 : 0;
}

}  // namespace ferroclimb::bench

// ferroclimb bench estimator: the closed loop on the robot's own state estimate beside the same
// runs on the simulator's truth. The 60 s MPC crawls on the ground, a wall and a ceiling, each with
// the body state from the truth (the filter running beside it), from the Kalman filter, from the
// filter without the surfaces' planes (IMU and legs alone) and from the leg-odometry baseline;
// then the planner's plans across the four stored corners (seeds 1..N), walked on the truth and on
// the estimate. Per run: outcome, speed, the estimate's drift and its errors along the surface
// normal, in tilt and in yaw; and the filter's CPU time per update over all runs.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "ferroclimb/bench/benchmarks.h"
#include "ferroclimb/closed_loop/sim_run.h"
#include "ferroclimb/core/errors.h"
#include "ferroclimb/core/robot_model.h"
#include "ferroclimb/datasets/scene.h"
#include "ferroclimb/datasets/scene_mesh.h"
#include "ferroclimb/foothold_planner/foothold_planner.h"
#include "variant_bench_options.h"

namespace ferroclimb::bench {
namespace {

struct Source {
  std::string name;
  SimStateSource state;
  bool surfaces;
};

const std::vector<Source>& crawlSources() {
  static const std::vector<Source> sources = {
      {"truth", SimStateSource::kTruth, true},
      {"estimated", SimStateSource::kEstimated, true},
      {"imu+legs", SimStateSource::kEstimated, false},
      {"legs (baseline)", SimStateSource::kLegs, false},
  };
  return sources;
}

struct Run {
  std::string kind, scene, source;
  int seed = 0;
  std::string outcome, reason;
  SimRunResult r;
};

std::string outcomeOf(const SimRunResult& r, bool walk_to_goal) {
  if (r.fell) return "fell";
  if (r.failure.rfind("safe hold", 0) == 0) return "held";
  if (!r.failure.empty()) return "failed";
  if (walk_to_goal) return r.goal_reached ? "goal" : "time_up";
  return "ok";
}

nlohmann::json runJson(const Run& run) {
  const EstimateErrors& e = run.r.estimate;
  return {{"kind", run.kind},
          {"scene", run.scene},
          {"seed", run.seed},
          {"source", run.source},
          {"outcome", run.outcome},
          {"reason", run.r.failure},
          {"sim_time_s", run.r.sim_time_s},
          {"mean_speed_mps", run.r.mean_speed_mps},
          {"path_length_m", run.r.path_length_m},
          {"steps", run.r.steps_completed},
          {"estimate",
           {{"position_error_final_m", e.position_error_final_m},
            {"position_error_rms_m", e.position_error_rms_m},
            {"position_error_max_m", e.position_error_max_m},
            {"orientation_error_max_deg", e.orientation_error_max_deg},
            {"normal_error_max_m", e.normal_error_max_m},
            {"tilt_error_max_deg", e.tilt_error_max_deg},
            {"heading_error_final_deg", e.heading_error_final_deg},
            {"yaw_error_final_deg", e.yaw_error_final_deg},
            {"drift_per_m", e.drift_per_m},
            {"slips_rejected", e.slips_rejected},
            {"gate_refusals", e.gate_refusals},
            {"force_refusals", e.force_refusals}}}};
}

void printRow(const Run& run, double truth_speed) {
  const EstimateErrors& e = run.r.estimate;
  const bool legs = run.source == "legs (baseline)";
  const double dv = truth_speed > 0.0 ? 100.0 * (run.r.mean_speed_mps / truth_speed - 1.0) : NAN;
  std::printf("%-16s %-5s %-16s %-8s %7.4f %7s %8.3f %8.2f %8.2f %8.3f %8.3f %5d\n",
              run.scene.c_str(), run.seed > 0 ? std::to_string(run.seed).c_str() : "-",
              run.source.c_str(), run.outcome.c_str(), run.r.mean_speed_mps,
              run.source == "truth" ? "-" : fixed(dv, 1).c_str(), 100.0 * e.drift_per_m,
              100.0 * e.position_error_max_m, 100.0 * e.normal_error_max_m,
              legs ? NAN : e.tilt_error_max_deg, e.yaw_error_final_deg, e.slips_rejected);
  std::fflush(stdout);
}

}  // namespace

int runEstimatorBench(const std::vector<std::string>& args) {
  double duration_s = 60.0;
  int corner_seeds = 3;
  std::string out;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    const auto value = [&]() -> std::string {
      if (i + 1 >= args.size()) throw InputError("bench estimator: " + a + " needs a value");
      return args[++i];
    };
    if (a == "--duration") {
      duration_s = parseBenchNumber("estimator", a, value());
      if (!(duration_s > 0.0) || duration_s > 3600.0)
        throw InputError("bench estimator: --duration must be in (0, 3600] s");
    } else if (a == "--corner-seeds") {
      const double n = parseBenchNumber("estimator", a, value());
      if (n < 0 || n > 50 || n != std::floor(n))
        throw InputError("bench estimator: --corner-seeds must be an integer 0..50");
      corner_seeds = static_cast<int>(n);
    } else if (a == "--quick") {
      duration_s = 20.0;
      corner_seeds = 1;
    } else if (a == "--out") {
      out = value();
    } else if (a == "--data") {
      value();  // forwarded by the program to every benchmark; not used here
    } else {
      throw InputError("bench estimator: unknown option '" + a +
                       "' (--duration S, --corner-seeds N, --quick, --out DIR)");
    }
  }
  const std::string root = FERROCLIMB_SOURCE_DIR;
  const RobotModel robot = RobotModel::load(root + "/config/magnecko.yaml");
  const auto scenePath = [&](const std::string& name) {
    return root + "/datasets/scenes/" + name + ".yaml";
  };

  std::vector<Run> runs;
  // CPU time per tick of the filter (every run but the baseline's) and of the leg-odometry
  // baseline, on the same scenes.
  std::vector<double> update_us, baseline_update_us;
  const auto costJson = [](std::vector<double>& us) {
    std::sort(us.begin(), us.end());
    return nlohmann::json{
        {"updates", us.size()},
        {"median", jsonNumber(percentile(us, 0.5))},
        {"p99", jsonNumber(percentile(us, 0.99))},
        {"max", us.empty() ? nlohmann::json(nullptr) : nlohmann::json(us.back())}};
  };
  nlohmann::json report = {{"duration_s", duration_s}, {"corner_seeds", corner_seeds}};
  const auto save = [&] {
    if (out.empty()) return;
    nlohmann::json j = report;
    j["runs"] = nlohmann::json::array();
    for (const Run& r : runs) j["runs"].push_back(runJson(r));
    j["update_us"] = costJson(update_us);
    j["baseline_update_us"] = costJson(baseline_update_us);
    std::filesystem::create_directories(out);
    const std::string file = out + "/estimator_bench.json";
    std::ofstream f(file + ".tmp");
    f << j.dump(2) << "\n";
    f.close();
    if (!f) throw RunError("bench estimator: cannot write " + file);
    std::filesystem::rename(file + ".tmp", file);
  };

  std::printf("%-16s %-5s %-16s %-8s %7s %7s %8s %8s %8s %8s %8s %5s\n", "scene", "seed", "state",
              "outcome", "m/s", "vs tru%", "drift%", "pmax cm", "nrm cm", "tilt deg", "yaw deg",
              "slips");
  const auto record = [&](Run run, double truth_speed) {
    run.outcome = outcomeOf(run.r, run.kind == "corner");
    std::vector<double>& cost = run.source != "legs (baseline)" ? update_us : baseline_update_us;
    cost.insert(cost.end(), run.r.estimate.update_us.begin(), run.r.estimate.update_us.end());
    run.r.samples.clear();
    run.r.estimate.update_us.clear();
    printRow(run, truth_speed);
    runs.push_back(std::move(run));
    save();
  };

  // One run: the scene with the body state from `source`, the built-in crawl or `plan`.
  const auto simulate = [&](const Scene& scene, const char* kind, const char* name, int seed,
                            const Source& source, double duration, const FootholdPlan* plan) {
    SimRunOptions options;
    options.duration_s = duration;
    options.progress = false;
    options.state = source.state;
    options.estimator_surfaces = source.surfaces;
    if (plan != nullptr) options.plan = *plan;
    Run run;
    run.kind = kind;
    run.scene = name;
    run.seed = seed;
    run.source = source.name;
    run.r = runSimulation(scene, robot, options);
    return run;
  };

  for (const char* name : {"flat_ground", "wall", "ceiling"}) {
    const Scene scene = loadScene(scenePath(name));
    double truth_speed = 0.0;
    for (const Source& source : crawlSources()) {
      std::fprintf(stderr, "bench estimator: %s, %s, %.0f s\n", name, source.name.c_str(),
                   duration_s);
      Run run = simulate(scene, "crawl", name, 0, source, duration_s, nullptr);
      if (source.state == SimStateSource::kTruth) truth_speed = run.r.mean_speed_mps;
      record(std::move(run), truth_speed);
    }
  }

  for (const char* name :
       {"ground_to_wall", "wall_to_ceiling", "ceiling_to_wall", "wall_to_ground"}) {
    const Scene scene = loadScene(scenePath(name));
    const SceneMesh mesh(scene);
    const SurfaceMap map = SurfaceMap::fromScene(mesh, robot.adhesion());
    for (int seed = 1; seed <= corner_seeds; ++seed) {
      FootholdPlannerConfig config;
      config.seed = seed;
      FootholdPlanner planner(robot, map, config);
      const PlanResult planned = planner.plan(makePlanRequest(scene, map, robot, "", ""));
      if (planned.status != PlanStatus::kFound) {
        std::fprintf(stderr, "bench estimator: %s seed %d: no plan (%s)\n", name, seed,
                     planned.message.c_str());
        continue;
      }
      double truth_speed = 0.0;
      for (const Source& source : {crawlSources()[0], crawlSources()[1]}) {
        std::fprintf(stderr, "bench estimator: %s seed %d, %s\n", name, seed, source.name.c_str());
        Run run = simulate(scene, "corner", name, seed, source, 30.0, &planned.plan);
        if (source.state == SimStateSource::kTruth) truth_speed = run.r.mean_speed_mps;
        record(std::move(run), truth_speed);
      }
    }
  }

  const auto printCost = [](const char* what, std::vector<double>& us) {
    std::sort(us.begin(), us.end());
    std::printf(
        "%s, CPU time per tick: median %.1f us, p99 %.1f us, max %.1f us over %zu updates\n", what,
        percentile(us, 0.5), percentile(us, 0.99), us.empty() ? NAN : us.back(), us.size());
  };
  std::printf("\n");
  printCost("filter update (IMU propagation + every foot's corrections)", update_us);
  printCost("leg odometry (the baseline)", baseline_update_us);
  int falls = 0;
  for (const Run& r : runs) {
    if (r.source != "legs (baseline)" && r.outcome == "fell") ++falls;
  }
  std::printf("falls on the estimate (filter): %d\n", falls);
  if (!out.empty()) std::printf("json: %s/estimator_bench.json\n", out.c_str());
  return 0;
}

}  // namespace ferroclimb::bench

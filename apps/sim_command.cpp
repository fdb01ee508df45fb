// ferroclimb sim --scene SCENE [--controller mpc|ik] [--duration S] [--payload-kg M] [--speed V]
// [--latency measured|fixed:MS] --out DIR: a closed-loop crawl in the MuJoCo simulation toward the
// scene's goal. DIR gets
// report.json (ARCHITECTURE.md keys) and the plots of the run (contact forces against their
// friction cones, joint torque and speed distributions, body trajectory, MPC solve times).

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>
#include <numeric>
#include <sstream>

#include "commands.h"
#include "ferroclimb/closed_loop/sim_plots.h"
#include "ferroclimb/closed_loop/sim_run.h"
#include "ferroclimb/core/atomic_file.h"
#include "ferroclimb/core/errors.h"
#include "ferroclimb/core/robot_model.h"
#include "ferroclimb/datasets/scene.h"
#include "json_output.h"
#include "plan_json.h"
#include "sim_report.h"

namespace ferroclimb::apps {
namespace {

struct SimArgs {
  std::string scene;
  std::string robot;
  std::string controller = "mpc";
  std::string goal;
  double duration_s = 60.0;
  double payload_kg = 0.0;
  double speed_m_s = 0.0;
  std::string out;
  bool quiet = false;
  std::string state = "estimated";
  bool exact_sensors = false;
  bool no_surface_updates = false;
  std::uint64_t seed = 1;
  std::string plan;
  std::string latency;
};

/// --latency measured | fixed:MS (empty: the default fixed latency).
void parseLatency(const std::string& text, SimRunOptions* options) {
  if (text.empty()) return;
  if (text == "measured") {
    options->mpc_latency = SimLatency::kMeasured;
    return;
  }
  const std::string prefix = "fixed:";
  double ms = std::nan("");
  if (text.rfind(prefix, 0) == 0) {
    const std::string number = text.substr(prefix.size());
    try {
      size_t used = 0;
      ms = std::stod(number, &used);
      if (used != number.size()) ms = std::nan("");
    } catch (const std::exception&) {
      ms = std::nan("");
    }
  }
  if (!(ms > 0.0) || !std::isfinite(ms)) {
    throw InputError("sim: --latency must be measured or fixed:MS with MS > 0 milliseconds, not '" +
                     text + "'");
  }
  options->mpc_latency = SimLatency::kFixed;
  options->mpc_fixed_latency_s = 1e-3 * ms;
}

void runSim(const SimArgs& args) {
  SimRunOptions options;
  if (args.controller == "mpc") {
    options.controller = ControllerKind::kMpc;
  } else if (args.controller == "ik") {
    options.controller = ControllerKind::kIk;
  } else {
    throw InputError("sim: --controller must be mpc or ik, not '" + args.controller + "'");
  }
  options.goal = args.goal;
  options.duration_s = args.duration_s;
  options.payload_kg = args.payload_kg;
  options.speed_m_s = args.speed_m_s;
  options.progress = !args.quiet;
  if (args.state == "estimated") {
    options.state = SimStateSource::kEstimated;
  } else if (args.state == "truth") {
    options.state = SimStateSource::kTruth;
  } else if (args.state == "legs") {
    options.state = SimStateSource::kLegs;
  } else {
    throw InputError("sim: --state must be estimated, truth or legs, not '" + args.state + "'");
  }
  options.robot_sensors = !args.exact_sensors;
  options.estimator_surfaces = !args.no_surface_updates;
  options.sensor_seed = args.seed;
  parseLatency(args.latency, &options);
  if (!args.plan.empty()) options.plan = readPlanFile(args.plan).plan;
  const std::string scene_file = resolveScene(args.scene);
  const Scene scene = loadScene(scene_file);
  const RobotModel robot = RobotModel::load(args.robot.empty() ? defaultRobotConfig() : args.robot);
  AtomicFolder folder(args.out, "report.json");
  const SimRunResult result = runSimulation(scene, robot, options);
  SimPlotLimits limits;
  limits.peak_torque_Nm = robot.actuator().peak_torque_Nm;
  limits.max_speed_rad_s = robot.actuator().max_speed_rad_s;
  limits.normal_hold_N = robot.magnet().normal_hold_N;
  const std::vector<std::string> plots = writeSimPlots(
      result, limits, std::filesystem::path(folder.file("report.json")).parent_path().string());
  nlohmann::json report = simReportJson(result, scene_file);
  nlohmann::json plot_names = nlohmann::json::array();
  for (const std::string& p : plots) plot_names.push_back(p.substr(p.find_last_of('/') + 1));
  report["plots"] = plot_names;
  writeTextAtomically(folder.file("trace.csv"), simTraceCsv(result));
  writeTextAtomically(folder.file("report.json"), report.dump(2) + "\n");
  folder.commit();
  std::cout << "sim: " << scene.name << " with " << args.controller << ": "
            << (result.success ? "ok" : "FAILED") << ", " << result.progress_m
            << " m toward the goal in " << result.sim_time_s << " s (" << result.mean_speed_mps
            << " m/s), path " << result.path_length_m << " m";
  if (!result.mpc_solve_ms.empty()) {
    std::cout << ", MPC median " << result.mpcSolvePercentile_ms(0.5) << " ms, latency "
              << toString(result.mpc_latency) << " "
              << (result.mpc_latency == SimLatency::kFixed ? result.mpc_fixed_latency_ms
                                                           : result.mpcLatencyPercentile_ms(0.5))
              << " ms, " << result.mpc_late_solves << " late";
  }
  std::cout << "\nbody state: " << toString(result.state) << "; the estimate "
            << 1e3 * result.estimate.position_error_final_m << " mm off the truth at the end ("
            << 100.0 * result.estimate.drift_per_m << " % of the path), at most "
            << 1e3 * result.estimate.position_error_max_m << " mm and "
            << result.estimate.orientation_error_max_deg << " deg";
  std::cout << "\nreport: " << folder.target() << "/report.json\n";
  for (const auto& p : plot_names) {
    std::cout << "plot: " << folder.target() << "/" << p.get<std::string>() << "\n";
  }
  if (!result.success) throw RunError("sim: " + result.failure);
}

}  // namespace

void addSimCommand(CLI::App& app) {
  auto args = std::make_shared<SimArgs>();
  CLI::App* cmd = app.add_subcommand(
      "sim", "closed-loop crawl in the MuJoCo simulation toward a scene's goal (report + plots)");
  cmd->add_option("--scene", args->scene, "scene file or stored scene name")->required();
  cmd->add_option("--controller", args->controller, "mpc (default) | ik (the baseline)");
  cmd->add_option("--goal", args->goal, "goal name (default: the scene's first goal)");
  cmd->add_option("--duration", args->duration_s, "simulated seconds (default 60)");
  cmd->add_option("--payload-kg", args->payload_kg, "payload on the body, kg (default 0)");
  cmd->add_option("--speed", args->speed_m_s,
                  "body speed limit, m/s (default 0: as fast as the controller sustains)");
  cmd->add_option("--plan", args->plan,
                  "walk this foothold plan (ferroclimb plan's JSON) instead of the built-in crawl");
  cmd->add_option("--robot", args->robot, "robot configuration (default config/magnecko.yaml)");
  cmd->add_option("--out", args->out, "output folder (report.json, plots)")->required();
  cmd->add_option("--state", args->state,
                  "body state for the controller: estimated (the robot's Kalman filter, default) "
                  "| truth (the simulator's, for diagnosis) | legs (the leg-odometry baseline)");
  cmd->add_flag("--exact-sensors", args->exact_sensors,
                "sensors without noise or biases (default: the robot config's sensor model)");
  cmd->add_flag("--no-surface-updates", args->no_surface_updates,
                "the estimator uses the IMU and the legs alone, not the planes the feet stand on");
  cmd->add_option("--seed", args->seed, "seed of the sensors' noise and biases (default 1)");
  cmd->add_option(
      "--latency", args->latency,
      "when an MPC solve's result is applied: fixed:MS after its start (default "
      "fixed:" +
          std::to_string(static_cast<int>(std::lround(1e3 * kDefaultMpcFixedLatency_s))) +
          ", reproducible) | measured (after its CPU time on this machine)");
  cmd->add_flag("--quiet", args->quiet, "no progress line");
  cmd->callback([args] { runSim(*args); });
}

}  // namespace ferroclimb::apps

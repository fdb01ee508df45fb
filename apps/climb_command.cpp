// ferroclimb climb --scene SCENE [--goal NAME] [--seed N] [--state estimated|truth]
// [--latency measured|fixed] [--time-limit S] --out DIR: an autonomous climb in the simulation —
// the robot's own camera, map, receding-horizon planning and MPC in one loop, from an empty map.
// DIR gets report.json (ARCHITECTURE.md keys), trace.csv, executed_plan.json, the executed
// footholds over the perceived map (climb_net.png), the final map (map.ot, drawn in map.png), a
// strip of the frames taken (frames.png) and the plots of the walk.

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <numeric>

#include "commands.h"
#include "ferroclimb/autonomy/climb.h"
#include "ferroclimb/closed_loop/sim_plots.h"
#include "ferroclimb/core/atomic_file.h"
#include "ferroclimb/core/errors.h"
#include "ferroclimb/core/robot_model.h"
#include "ferroclimb/datasets/scene.h"
#include "ferroclimb/foothold_planner/plan_image.h"
#include "ferroclimb/mapping/map_image.h"
#include "json_output.h"
#include "plan_json.h"
#include "sim_report.h"

namespace ferroclimb::apps {
namespace {

struct ClimbArgs {
  std::string scene;
  std::string robot;
  std::string goal;
  std::uint64_t seed = 1;
  std::string state = "estimated";
  std::string latency = "measured";
  double time_limit_s = 120.0;
  std::string out;
  bool quiet = false;
};

nlohmann::json stage(const std::vector<double>& ms) {
  const double total = std::accumulate(ms.begin(), ms.end(), 0.0);
  return {{"count", ms.size()},
          {"median", percentile(ms, 0.5)},
          {"p99", percentile(ms, 0.99)},
          {"total_s", 1e-3 * total}};
}

nlohmann::json climbReport(const ClimbResult& r, const std::string& scene_file) {
  const SimRunResult& w = r.walk;
  nlohmann::json holds = nlohmann::json::array();
  if (r.status == "hold") holds.push_back({{"cause", r.reason}, {"sim_time_s", w.sim_time_s}});
  nlohmann::json transitions = nlohmann::json::array();
  for (const ClimbTransition& t : r.transitions)
    transitions.push_back({{"steps", t.steps}, {"time_s", t.time_s}, {"complete", t.complete}});
  nlohmann::json plans = nlohmann::json::array();
  for (const ClimbPlanRecord& p : r.agent.plans) {
    plans.push_back({{"t_s", p.t_s},
                     {"cpu_ms", p.cpu_ms},
                     {"from_stance", p.from_stance},
                     {"to_goal", p.to_goal},
                     {"status", p.status},
                     {"message", p.message},
                     {"partial", p.partial},
                     {"targets_tried", p.targets_tried},
                     {"wall_clock_stops", p.wall_clock_stops},
                     {"steps", p.steps},
                     {"handed_over_steps", p.handed_over},
                     {"handed_over_s", p.handed_over_s}});
  }
  const nlohmann::json walk = simReportJson(w, scene_file);
  nlohmann::json issues = nlohmann::json::array();
  for (const PlanIssue& i : r.walked_check.issues) {
    if (issues.size() >= 10) break;
    issues.push_back({{"step", i.step}, {"what", i.what}});
  }
  return {{"success", r.success},
          {"reached_goal", r.reached_goal},
          {"status", r.status},
          {"reason", r.reason},
          {"fell", w.fell},
          {"holds", holds},
          {"scene", r.scene},
          {"scene_file", scene_file},
          {"goal", r.goal},
          {"state", toString(w.state)},
          {"sim_time_s", w.sim_time_s},
          {"path_length_m", w.path_length_m},
          {"progress_m", w.progress_m},
          {"steps", r.steps},
          {"replans", r.agent.replans},
          {"looks", r.agent.looks},
          {"frames", r.agent.frames},
          {"transitions", transitions},
          {"timing_ms",
           {{"perception", stage(r.agent.perception_ms)},
            {"mapping", stage(r.agent.mapping_ms)},
            {"planning", stage(r.agent.planning_ms)},
            {"mpc", stage(w.mpc_compute_ms)}}},
          {"agent_latency",
           {{"mode", toString(r.agent_latency)},
            {"fixed_frame_s", r.agent_fixed_frame_latency_s},
            {"fixed_plan_s", r.agent_fixed_plan_latency_s},
            {"late_frames", r.agent.late_frames},
            {"late_plans", r.agent.late_plans}}},
          {"robot_compute_s", r.robot_compute_s},
          {"real_time_factor", r.real_time_factor},
          {"sim_compute_s", r.sim_compute_s},
          {"render_s", r.render_s},
          {"map",
           {{"coverage", r.map_accuracy.coverage},
            {"precision", r.map_accuracy.precision},
            {"surface_voxels", r.map_accuracy.voxels},
            {"normal_error_median_deg", r.map_accuracy.normal_error_median_deg},
            {"support_voxels_from_contact", r.agent.support_voxels}}},
          {"estimate", walk["estimate"]},
          {"plans", plans},
          {"walked_check",
           {{"ok", r.walked_check.ok},
            {"summary", r.walked_check.summary()},
            {"issues", issues},
            {"min_stability_margin", r.walked_check.min_stability_margin},
            {"min_adhesion_margin", r.walked_check.min_adhesion_margin}}},
          {"walk", walk}};
}

void runClimbCommand(const ClimbArgs& args) {
  ClimbOptions options;
  options.goal = args.goal;
  options.seed = args.seed;
  options.time_limit_s = args.time_limit_s;
  options.progress = !args.quiet;
  if (args.state == "estimated") {
    options.state = SimStateSource::kEstimated;
  } else if (args.state == "truth") {
    options.state = SimStateSource::kTruth;
  } else {
    throw InputError("climb: --state must be estimated or truth, not '" + args.state + "'");
  }
  if (args.latency == "measured") {
    options.agent.latency = AgentLatency::kMeasured;
  } else if (args.latency == "fixed") {
    options.agent.latency = AgentLatency::kFixed;
  } else {
    throw InputError("climb: --latency must be measured or fixed, not '" + args.latency + "'");
  }
  const std::string scene_file = resolveScene(args.scene);
  const Scene scene = loadScene(scene_file);
  const RobotModel robot = RobotModel::load(args.robot.empty() ? defaultRobotConfig() : args.robot);
  AtomicFolder folder(args.out, "report.json");
  const ClimbResult result = runClimb(scene, robot, options);
  const std::string dir = std::filesystem::path(folder.file("report.json")).parent_path().string();
  nlohmann::json report = climbReport(result, scene_file);
  nlohmann::json pictures = nlohmann::json::array();
  if (!result.walk.samples.empty()) {
    SimPlotLimits limits;
    limits.peak_torque_Nm = robot.actuator().peak_torque_Nm;
    limits.max_speed_rad_s = robot.actuator().max_speed_rad_s;
    limits.normal_hold_N = robot.magnet().normal_hold_N;
    for (const std::string& p : writeSimPlots(result.walk, limits, dir))
      pictures.push_back(p.substr(p.find_last_of('/') + 1));
  }
  MapImageOptions map_options;
  map_options.title = "climb " + scene.name + ": the perceived map at the end";
  writeMapImage(*result.map, folder.file("map.png"), map_options);
  pictures.push_back("map.png");
  // The perceived map itself, as `map` and `run` write it: `plan --map` replans on it offline.
  result.map->save(folder.file("map.ot"));
  if (!result.strip.empty()) {
    std::vector<RgbImage> images;
    std::vector<std::string> captions;
    for (const ClimbFrame& f : result.strip) {
      images.push_back(f.image);
      char caption[96];
      std::snprintf(caption, sizeof(caption), "frame %d, t = %.1f s: %d planes, %d corners",
                    f.index + 1, f.t_s, f.planes, f.corners);
      captions.push_back(caption);
    }
    writeImageStrip(images, captions, 4,
                    "climb " + scene.name + ": camera frames with their planes (white outlines, " +
                        "ids) and corners (red concave, blue convex), evenly spaced",
                    folder.file("frames.png"));
    pictures.push_back("frames.png");
  }
  if (!result.executed.stances.empty()) {
    PlanRequest request;
    request.start = result.executed.stances.front();
    const SceneGoal* goal = args.goal.empty() ? &scene.goals.front() : scene.findGoal(args.goal);
    request.goal_position_world = goal->base_position_world;
    request.goal_normal_world = goal->base_normal_world;
    request.goal_tolerance_m = goal->tolerance_m;
    request.gravity_world = scene.gravity_world;
    PlanResult executed;
    executed.status = PlanStatus::kFound;
    executed.plan = result.executed;
    writePlanImage(folder.file("climb_net.png"), *result.map, request, executed);
    pictures.push_back("climb_net.png");
    // What was handed to the controller, as `plan` writes plans: `plan --check` and `sim --plan`
    // read it (e.g. to walk the same footholds on the simulator's truth).
    writeTextAtomically(folder.file("executed_plan.json"),
                        planJson(executed, request, scene_file, robot).dump(2) + "\n");
  }
  report["pictures"] = pictures;
  writeTextAtomically(folder.file("trace.csv"), simTraceCsv(result.walk));
  writeTextAtomically(folder.file("report.json"), report.dump(2) + "\n");
  folder.commit();
  std::cout << "climb: " << scene.name << " to " << result.goal << ": " << result.status
            << (result.reason.empty() ? "" : " (" + result.reason + ")") << ", " << result.steps
            << " steps in " << result.walk.sim_time_s << " s simulated, " << result.agent.frames
            << " frames, " << result.agent.plans.size() << " plans, real-time factor "
            << result.real_time_factor << "\nreport: " << folder.target() << "/report.json\n";
  if (!result.success) throw RunError("climb: " + result.status + ": " + result.reason);
}

}  // namespace

void addClimbCommand(CLI::App& app) {
  auto args = std::make_shared<ClimbArgs>();
  CLI::App* cmd = app.add_subcommand(
      "climb",
      "autonomous climb in the simulation: the robot's camera, map, replanning and MPC in one "
      "loop, from an empty map (report + pictures)");
  cmd->add_option("--scene", args->scene, "scene file or stored scene name")->required();
  cmd->add_option("--goal", args->goal, "scene goal name (default: the first)");
  cmd->add_option("--seed", args->seed, "noise and planner seed (default 1)");
  cmd->add_option("--state", args->state, "body state: estimated (default) | truth");
  cmd->add_option("--latency", args->latency,
                  "the agent's jobs take their CPU time (measured, default) or a fixed 20 ms per "
                  "frame and 0.5 s per plan (fixed: the same run on every machine)");
  cmd->add_option("--time-limit", args->time_limit_s, "simulated seconds (default 120)");
  cmd->add_option("--robot", args->robot, "robot configuration (default config/magnecko.yaml)");
  cmd->add_option("--out", args->out, "output folder (report.json, pictures)")->required();
  cmd->add_flag("--quiet", args->quiet, "no progress on stderr");
  cmd->callback([args]() { runClimbCommand(*args); });
}

}  // namespace ferroclimb::apps

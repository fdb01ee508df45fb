// ferroclimb plan --scene SCENE [--map MAP.ot] [--start NAME] [--goal NAME] --out plan.json
// [--image plan.png] [--image-3d plan3d.png] [--debug-dir DIR]: a foothold plan from a scene's
// stance to its goal over a SurfaceMap (the scene's true surfaces, or a saved map), as JSON
// (ARCHITECTURE.md), with pictures: the unfolded net of the surfaces the plan uses, a 3D
// perspective view, and one net picture per step (DIR/step_000.png, ...). ferroclimb plan --check
// PLAN.json [--scene SCENE]: re-verifies a written plan against the scene's true geometry.

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <memory>
#include <optional>

#include "commands.h"
#include "ferroclimb/core/atomic_file.h"
#include "ferroclimb/core/errors.h"
#include "ferroclimb/core/pad_landing.h"
#include "ferroclimb/datasets/scene_mesh.h"
#include "ferroclimb/foothold_planner/foothold_planner.h"
#include "ferroclimb/foothold_planner/plan_3d_image.h"
#include "ferroclimb/foothold_planner/plan_checker.h"
#include "ferroclimb/foothold_planner/plan_image.h"
#include "json_output.h"
#include "plan_json.h"

namespace ferroclimb::apps {
namespace {

struct PlanArgs {
  std::string scene;
  std::string map;
  std::string start;
  std::string goal;
  std::string out;
  std::string image;
  std::string image_3d;
  std::string debug_dir;
  std::string check;
  std::string trace;
  std::string robot;
  std::string planner = "bitstar";
  double time_budget_s = 30.0;
  double payload_kg = 0.0;
  double safety_factor = 2.0;
  unsigned int seed = 1;
  int max_transition_steps = FootholdPlannerConfig{}.max_transition_steps;
};

int runCheck(const PlanArgs& args) {
  const PlanFile file = readPlanFile(args.check);
  const FootholdPlan& plan = file.plan;
  const std::optional<PlanGoal> goal = file.goal;
  const std::string scene_file = args.scene.empty() ? file.scene : args.scene;
  const RobotModel robot = RobotModel::load(args.robot.empty() ? defaultRobotConfig() : args.robot);
  const Scene scene = loadScene(resolveScene(scene_file));
  const SceneMesh mesh(scene);
  PlanCheckConfig config;
  config.stability.payload_kg = args.payload_kg;
  config.stability.safety_factor = args.safety_factor;
  const PlanCheckReport report = checkPlan(mesh, robot, plan, goal, config);
  std::cout << report.summary() << "\n";
  for (const PlanIssue& i : report.issues)
    std::cout << "  step " << i.step << ": " << i.what << "\n";
  if (!report.ok) throw RunError(args.check + ": " + report.summary());
  return 0;
}

namespace fs = std::filesystem;

/// An output's folder must exist before the planning time goes into it.
void checkOutput(const std::string& flag, const std::string& path) {
  if (path.empty()) return;
  const fs::path parent = fs::absolute(path).parent_path();
  if (!fs::is_directory(parent))
    throw InputError("plan: " + flag + " " + path + ": folder " + parent.string() +
                     " does not exist");
  if (fs::is_directory(path)) throw InputError("plan: " + flag + " " + path + ": is a folder");
}

/// The debug folder is created now (a file in its place, or no permission, is bad input).
void prepareDebugDir(const std::string& dir) {
  if (dir.empty()) return;
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec))
    throw InputError("plan: --debug-dir " + dir + ": exists and is not a folder");
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir))
    throw InputError("plan: --debug-dir " + dir + ": cannot create the folder" +
                     (ec ? " (" + ec.message() + ")" : ""));
}

void runPlan(const PlanArgs& args) {
  if (!args.check.empty()) {
    runCheck(args);
    return;
  }
  if (args.scene.empty()) throw InputError("plan: --scene is required (or --check PLAN.json)");
  if (args.out.empty()) throw InputError("plan: --out is required");
  if (!(args.time_budget_s > 0) || !std::isfinite(args.time_budget_s))
    throw InputError("plan: --time-budget must be a positive number of seconds");
  if (args.safety_factor < 1.0) throw InputError("plan: --safety-factor must be at least 1");
  if (args.payload_kg < 0) throw InputError("plan: --payload must not be negative");
  if (args.max_transition_steps < 0)
    throw InputError("plan: --max-transition-steps must not be negative (0: no bound)");
  checkOutput("--out", args.out);
  checkOutput("--image", args.image);
  checkOutput("--image-3d", args.image_3d);
  checkOutput("--trace", args.trace);
  prepareDebugDir(args.debug_dir);
  const RobotModel robot = RobotModel::load(args.robot.empty() ? defaultRobotConfig() : args.robot);
  const std::string scene_file = resolveScene(args.scene);
  const Scene scene = loadScene(scene_file);
  std::unique_ptr<SurfaceMap> map;
  std::unique_ptr<SceneMesh> mesh;  // drawn in the 3D view when the plan is on the true surfaces
  if (args.map.empty()) {
    mesh = std::make_unique<SceneMesh>(scene);
    map = std::make_unique<SurfaceMap>(SurfaceMap::fromScene(*mesh, robot.adhesion()));
  } else {
    map = std::make_unique<SurfaceMap>(SurfaceMap::load(args.map));
  }
  FootholdPlannerConfig config;
  config.planner = args.planner;
  config.time_budget_s = args.time_budget_s;
  config.seed = args.seed;
  config.max_transition_steps = args.max_transition_steps;
  config.stability.payload_kg = args.payload_kg;
  config.stability.safety_factor = args.safety_factor;
  config.trace = !args.trace.empty();
  FootholdPlanner planner(robot, *map, config);
  const PlanRequest request = makePlanRequest(scene, *map, robot, args.start, args.goal);
  const PlanResult result = planner.plan(request);
  writeTextAtomically(args.out, planJson(result, request, scene_file, robot).dump(2) + "\n");
  if (!args.trace.empty()) {
    std::string text;
    for (const std::string& line : result.trace) text += line + "\n";
    writeTextAtomically(args.trace, text);
  }
  if (!args.image.empty()) writePlanImage(args.image, *map, request, result);
  if (!args.image_3d.empty())
    writePlan3dImage(args.image_3d, *map, request, result, mesh.get(), robot.bodySize_m());
  if (!args.debug_dir.empty()) {
    const int n = writePlanStepImages(args.debug_dir, *map, request, result, &std::cerr);
    std::cerr << "plan: " << n << " step pictures -> " << args.debug_dir << "\n";
  }
  std::cerr << "plan: " << toString(result.status) << ", " << result.plan.steps.size()
            << " steps in " << result.planning_time_s << " s -> " << args.out << "\n";
  if (result.status != PlanStatus::kFound)
    throw RunError(scene_file + ": " + toString(result.status) + ": " + result.message);
}

}  // namespace

void addPlanCommand(CLI::App& app) {
  auto args = std::make_shared<PlanArgs>();
  CLI::App* cmd = app.add_subcommand(
      "plan", "plan footholds from a scene's stance to its goal, or --check a written plan");
  cmd->add_option("--scene", args->scene, "scene file or stored scene name");
  cmd->add_option("--map", args->map, "a saved SurfaceMap (default: the scene's true surfaces)");
  cmd->add_option("--start", args->start, "start stance name (default: the scene's first)");
  cmd->add_option("--goal", args->goal, "goal name (default: the scene's first)");
  cmd->add_option("--out", args->out, "plan JSON to write");
  cmd->add_option("--image", args->image,
                  "picture (PNG) of the plan on the unfolded net of its surfaces");
  cmd->add_option("--image-3d", args->image_3d,
                  "3D perspective picture (PNG) of the scene (or the map) with the plan");
  cmd->add_option("--debug-dir", args->debug_dir,
                  "folder for one net picture per step (step_000.png, ...), created");
  cmd->add_option("--check", args->check, "re-verify this plan JSON against the true scene");
  cmd->add_option(
      "--trace", args->trace,
      "text file for the foothold search's trace (per stance: lives, shift, candidates)");
  cmd->add_option("--robot", args->robot, "robot configuration (default: config/magnecko.yaml)");
  cmd->add_option("--planner", args->planner, "rrtconnect | rrtstar | prmstar | bitstar");
  cmd->add_option("--time-budget", args->time_budget_s,
                  "wall-clock guard for the whole plan, s (default 30; the plan is bounded by work "
                  "budgets, and metrics.wall_clock_guard says whether this stopped it)");
  cmd->add_option("--payload", args->payload_kg, "payload mass, kg (at the base origin)");
  cmd->add_option("--safety-factor", args->safety_factor, "on the magnets' normal hold");
  cmd->add_option("--seed", args->seed, "OMPL random seed");
  cmd->add_option("--max-transition-steps", args->max_transition_steps,
                  "steps per concave transition the search tries to keep within (0: no bound)");
  cmd->callback([args] { runPlan(*args); });
}

}  // namespace ferroclimb::apps

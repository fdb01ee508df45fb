// ferroclimb bench mpc: the MPC's real-time iteration on standing and stepping problems on the
// ground, a wall and a ceiling, each rolled forward over a few hundred ticks through the MPC's
// own model. Per backend: solve-time distribution (median, p99, max), iterations per tick, fresh
// solves, tracking; for ours, the cost gap of one real-time iteration against a converged solve
// of the same tick's problem. The naive formulation (autodiff, Ceres' default options) runs in
// the same process as the baseline.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include "ferroclimb/bench/benchmarks.h"
#include "ferroclimb/closed_loop/sim_run.h"
#include "ferroclimb/core/errors.h"
#include "ferroclimb/core/robot_model.h"
#include "ferroclimb/core/thread_cpu_time.h"
#include "ferroclimb/locomotion/mpc.h"
#include "ferroclimb/locomotion/mpc_reference.h"

namespace ferroclimb::bench {
namespace {

struct Scenario {
  std::string name;
  MpcStance stance;
  bool stepping = false;
};

struct Variant {
  std::string name;
  MpcConfig config;
  bool measure_gap = false;
};

struct Figures {
  std::vector<double> solve_ms, cpu_ms, gap, iterations;
  int fresh = 0, ticks = 0;
  double max_base_error_m = 0.0, max_stance_error_m = 0.0;
};

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1) + 0.5))];
}

// CPU time of this thread: what one solve costs on one core, whatever else the machine runs.
double threadCpu_ms() { return 1e3 * threadCpu_s(); }

double mean(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s += x;
  return v.empty() ? std::nan("") : s / v.size();
}

// The step of the current crawl cycle: each 1 s cycle one leg (in turn) lifts at 0.2 s, lands
// 4 cm ahead along the body's x at 0.6 s and steps back in the next cycle of that leg.
MpcStep stepOfCycle(const MpcStance& stance, int cycle) {
  MpcStep step;
  step.leg = static_cast<Leg>(cycle % kNumLegs);
  const double sign = (cycle / kNumLegs) % 2 == 0 ? 1.0 : -1.0;
  step.step_world = sign * 0.04 * (stance.q_world_base * Eigen::Vector3d::UnitX());
  step.lift_off_s = cycle + 0.2;
  step.touch_down_s = cycle + 0.6;
  step.clearance_m = 0.04;
  return step;
}

Figures run(const RobotModel& robot, const Scenario& scenario, const Variant& variant, int ticks,
            double tick_s) {
  Mpc mpc(robot, variant.config);
  std::unique_ptr<Mpc> converged;
  if (variant.measure_gap) {
    MpcConfig c = variant.config;
    c.max_iterations = 50;
    c.time_limit_s = 10.0;
    converged = std::make_unique<Mpc>(robot, c);
  }
  MpcStance stance = scenario.stance;
  std::vector<MpcKnot> ref;
  MpcStep step = stepOfCycle(stance, 0);
  fillStanceReference(robot, stance, mpc.knotTimes_s(), 0.0, scenario.stepping ? &step : nullptr,
                      &ref);
  MpcState x = referenceState(ref[0]);
  Figures fig;
  int cycle = 0;
  for (int i = 0; i < ticks; ++i) {
    const double now = i * tick_s;
    if (scenario.stepping && now >= cycle + 1.0) {
      // The finished step's foot stays where it landed.
      stance.p_world_foot[index(step.leg)] += step.step_world;
      step = stepOfCycle(stance, ++cycle);
    }
    fillStanceReference(robot, stance, mpc.knotTimes_s(), now, scenario.stepping ? &step : nullptr,
                        &ref);
    const double cpu_before = threadCpu_ms();
    const MpcSolution& sol = mpc.solve(x, ref, tick_s);
    fig.cpu_ms.push_back(threadCpu_ms() - cpu_before);
    fig.solve_ms.push_back(sol.solve_time_ms);
    fig.iterations.push_back(sol.iterations);
    fig.fresh += isFresh(sol.status) ? 1 : 0;
    ++fig.ticks;
    if (converged && isFresh(sol.status)) {
      const MpcSolution& best = converged->solve(x, ref, tick_s);
      if (isFresh(best.status) && best.cost > 0.0) {
        fig.gap.push_back(std::max(0.0, (sol.cost - best.cost) / best.cost));
      }
    }
    fig.max_base_error_m =
        std::max(fig.max_base_error_m, (x.p_world_base - ref[0].p_world_base).norm());
    fig.max_stance_error_m = std::max(fig.max_stance_error_m, sol.violation.stance_foot_error_m);
    x = mpc.simulate(x, sol.f_world_foot, sol.dq_joints, ref[0], tick_s);
  }
  return fig;
}

void usage() {
  std::cerr << "usage: ferroclimb bench mpc [--ticks N] [--quick] [--no-baseline] [--robot FILE]\n";
}

}  // namespace

int runMpcBench(const std::vector<std::string>& args) {
  int ticks = 300;
  bool baseline = true;
  std::string robot_path = FERROCLIMB_SOURCE_DIR "/config/magnecko.yaml";
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--ticks" && i + 1 < args.size()) {
      try {
        ticks = std::stoi(args[++i]);
      } catch (const std::exception&) {
        ticks = 0;
      }
      if (ticks < 1) {
        std::cerr << "bench mpc: --ticks needs a positive integer, got '" << args[i] << "'\n";
        return 2;
      }
    } else if (a == "--quick") {
      ticks = 60;
    } else if (a == "--no-baseline") {
      baseline = false;
    } else if (a == "--robot" && i + 1 < args.size()) {
      robot_path = args[++i];
    } else if (a == "--data" && i + 1 < args.size()) {
      ++i;  // the program forwards its data folder to every benchmark
    } else {
      std::cerr << "bench mpc: unknown argument '" << a << "'\n";
      usage();
      return 2;
    }
  }
  RobotModel robot;
  try {
    robot = RobotModel::load(robot_path);
  } catch (const InputError& e) {
    std::cerr << e.what() << "\n";
    return 2;
  }
  const double adhesion = robot.magnet().normal_hold_N / 2.0;  // safety factor 2
  const MpcStance ground = nominalStance(robot, Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ(),
                                         Eigen::Vector3d::UnitX(), adhesion);
  const MpcStance wall = nominalStance(robot, Eigen::Vector3d(1, 0, 1), -Eigen::Vector3d::UnitX(),
                                       Eigen::Vector3d::UnitZ(), adhesion);
  const MpcStance ceiling =
      nominalStance(robot, Eigen::Vector3d(0, 0, 2), -Eigen::Vector3d::UnitZ(),
                    Eigen::Vector3d::UnitX(), adhesion);
  std::vector<Scenario> scenarios = {
      {"ground standing", ground, false},   {"ground stepping", ground, true},
      {"wall standing", wall, false},       {"wall stepping", wall, true},
      {"ceiling standing", ceiling, false}, {"ceiling stepping", ceiling, true}};

  std::vector<Variant> variants;
  MpcConfig ours;
  ours.time_limit_s = 10.0;  // measure every solve to its end; the guard is tested elsewhere
  variants.push_back({"structured analytic (ours)", ours, true});
  MpcConfig coarse = ours;
  coarse.near_horizon_s = 0.4;
  coarse.far_dt_s = 0.05;
  variants.push_back({"  same, 0.05 s knots after 0.4 s", coarse, true});
  MpcConfig one = ours;
  one.max_iterations = 1;
  variants.push_back({"  same, 1 iteration per tick", one, true});
  MpcConfig structured_ad = ours;
  structured_ad.backend = MpcBackend::kStructuredAutoDiff;
  variants.push_back({"structured autodiff", structured_ad, false});
  MpcConfig ceres_tuned = ours;
  ceres_tuned.backend = MpcBackend::kCeresTunedAnalytic;
  variants.push_back({"ceres SPARSE_SCHUR analytic", ceres_tuned, false});
  if (baseline) {
    MpcConfig naive = ours;
    naive.backend = MpcBackend::kCeresNaiveAutoDiff;
    variants.push_back({"baseline: ceres defaults autodiff", naive, false});
  }
  const double tick_s = 0.01;
  std::printf(
      "MPC real-time iteration, %d ticks of %.0f ms per scenario, %d iterations per tick "
      "unless said, one thread\n",
      ticks, 1e3 * tick_s, ours.max_iterations);
  std::printf(
      "wall: solve() wall-clock time; cpu: its thread's CPU time (one core, whatever "
      "else runs)\n");
  std::printf("%-36s %5s %8s %8s %8s %8s %8s %5s %6s %9s %9s %9s %9s\n", "backend", "knots",
              "wall_med", "wall_p99", "wall_max", "cpu_med", "cpu_p99", "iter", "fresh", "gap_med",
              "gap_p99", "base_err", "foot_err");
  double ours_worst_cpu_p99 = 0.0;
  for (const Scenario& s : scenarios) {
    std::printf("-- %s\n", s.name.c_str());
    double ours_median = 0.0;
    for (size_t v = 0; v < variants.size(); ++v) {
      const Variant& var = variants[v];
      const size_t knots = Mpc(robot, var.config).knotTimes_s().size();
      const Figures f = run(robot, s, var, ticks, tick_s);
      const double med = percentile(f.cpu_ms, 0.5);
      if (v == 0) {
        ours_median = med;
        ours_worst_cpu_p99 = std::max(ours_worst_cpu_p99, percentile(f.cpu_ms, 0.99));
      }
      std::printf(
          "%-36s %5zu %8.2f %8.2f %8.2f %8.2f %8.2f %5.2f %5.0f%% %9.2e %9.2e %7.1fmm %7.1fmm",
          var.name.c_str(), knots, percentile(f.solve_ms, 0.5), percentile(f.solve_ms, 0.99),
          *std::max_element(f.solve_ms.begin(), f.solve_ms.end()), med, percentile(f.cpu_ms, 0.99),
          mean(f.iterations), 100.0 * f.fresh / std::max(1, f.ticks), percentile(f.gap, 0.5),
          percentile(f.gap, 0.99), 1e3 * f.max_base_error_m, 1e3 * f.max_stance_error_m);
      if (v > 0) std::printf("  cpu x%.1f ours", med / ours_median);
      std::printf("\n");
      std::fflush(stdout);
    }
  }
  // `ferroclimb sim` applies each solve's result a fixed latency after its start by default; it
  // must not be shorter than what a solve takes here.
  const double fixed_ms = 1e3 * kDefaultMpcFixedLatency_s;
  std::printf(
      "ours, worst cpu p99 over the scenarios: %.2f ms; the default fixed latency of `ferroclimb "
      "sim` (--latency fixed:MS): %.1f ms: %s\n",
      ours_worst_cpu_p99, fixed_ms,
      fixed_ms >= ours_worst_cpu_p99 ? "no shorter, ok" : "SHORTER than the p99");
  return 0;
}

}  // namespace ferroclimb::bench

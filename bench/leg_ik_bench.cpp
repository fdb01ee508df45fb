// Closed-form leg IK against the generic alternative it replaces: damped least-squares iterations
// on the same Jacobian (what a general IK solver does for an arbitrary chain). Same random
// reachable targets for both.
//   build/bench/bench_leg_ik
#include <benchmark/benchmark.h>

#include <random>
#include <vector>

#include "ferroclimb/core/robot_model.h"

namespace {

using ferroclimb::Leg;
using ferroclimb::LegKinematics;

const ferroclimb::RobotModel& robot() {
  static const auto model =
      ferroclimb::RobotModel::load(FERROCLIMB_SOURCE_DIR "/config/magnecko.yaml");
  return model;
}

std::vector<Eigen::Vector3d> targets() {
  static std::vector<Eigen::Vector3d> out = [] {
    std::mt19937 rng(1);
    const LegKinematics& leg = robot().leg(Leg::kLF);
    const auto& lim = leg.geometry().limits;
    std::vector<Eigen::Vector3d> t;
    while (t.size() < 4096) {
      Eigen::Vector3d q;
      for (int i = 0; i < 3; ++i)
        q[i] = std::uniform_real_distribution<double>(lim.lower_rad[i], lim.upper_rad[i])(rng);
      t.push_back(leg.ankle_base(q));
    }
    return t;
  }();
  return out;
}

void BM_ClosedFormIk(benchmark::State& state) {
  const LegKinematics& leg = robot().leg(Leg::kLF);
  const auto& t = targets();
  size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(leg.inverse(t[i++ % t.size()]));
  }
  state.SetItemsProcessed(state.iterations());
}

// Baseline: damped least squares from the nominal posture until the error is below 1e-9 m or 100
// iterations.
void BM_DampedLeastSquaresIk(benchmark::State& state) {
  const LegKinematics& leg = robot().leg(Leg::kLF);
  const Eigen::Vector3d q0 = robot().nominalJoints()[0];
  const auto& t = targets();
  size_t i = 0, converged = 0, total = 0;
  for (auto _ : state) {
    const Eigen::Vector3d& target = t[i++ % t.size()];
    Eigen::Vector3d q = q0;
    for (int it = 0; it < 100; ++it) {
      const Eigen::Vector3d e = target - leg.ankle_base(q);
      if (e.norm() < 1e-9) {
        ++converged;
        break;
      }
      const Eigen::Matrix3d J = leg.jacobian(q);
      q += J.transpose() * (J * J.transpose() + 1e-4 * Eigen::Matrix3d::Identity()).ldlt().solve(e);
    }
    ++total;
    benchmark::DoNotOptimize(q);
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["converged_fraction"] =
      static_cast<double>(converged) / std::max<size_t>(total, 1);
}

BENCHMARK(BM_ClosedFormIk);
BENCHMARK(BM_DampedLeastSquaresIk);

}  // namespace

BENCHMARK_MAIN();

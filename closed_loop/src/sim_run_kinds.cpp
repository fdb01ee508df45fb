#include "ferroclimb/closed_loop/sim_run.h"

#include <algorithm>

namespace ferroclimb {

const char* toString(ControllerKind kind) {
  switch (kind) {
    case ControllerKind::kMpc:
      return "mpc";
    case ControllerKind::kIk:
      return "ik";
  }
  return "unknown";
}

const char* toString(SimStateSource source) {
  switch (source) {
    case SimStateSource::kEstimated:
      return "estimated";
    case SimStateSource::kTruth:
      return "truth";
    case SimStateSource::kLegs:
      return "legs";
  }
  return "unknown";
}

const char* toString(SimLatency latency) {
  switch (latency) {
    case SimLatency::kFixed:
      return "fixed";
    case SimLatency::kMeasured:
      return "measured";
  }
  return "unknown";
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double pos = std::clamp(p, 0.0, 1.0) * (v.size() - 1);
  const size_t i = static_cast<size_t>(pos);
  const double frac = pos - i;
  return i + 1 < v.size() ? v[i] * (1 - frac) + v[i + 1] * frac : v[i];
}

double SimRunResult::mpcSolvePercentile_ms(double p) const { return percentile(mpc_solve_ms, p); }
double EstimateErrors::updatePercentile_us(double p) const { return percentile(update_us, p); }
double SimRunResult::mpcComputePercentile_ms(double p) const {
  return percentile(mpc_compute_ms, p);
}
double SimRunResult::mpcLatencyPercentile_ms(double p) const {
  return percentile(mpc_latency_ms, p);
}

}  // namespace ferroclimb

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

double SimRunResult::mpcSolvePercentile_ms(double p) const {
  if (mpc_solve_ms.empty()) return 0.0;
  std::vector<double> v = mpc_solve_ms;
  std::sort(v.begin(), v.end());
  const double pos = std::clamp(p, 0.0, 1.0) * (v.size() - 1);
  const size_t i = static_cast<size_t>(pos);
  const double frac = pos - i;
  return i + 1 < v.size() ? v[i] * (1 - frac) + v[i + 1] * frac : v[i];
}

}  // namespace ferroclimb

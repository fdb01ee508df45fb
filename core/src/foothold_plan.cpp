#include "ferroclimb/core/foothold_plan.h"

#include <algorithm>
#include <limits>
#include <sstream>

namespace ferroclimb {

double FootholdPlan::minStabilityMargin() const {
  if (steps.empty()) return 0.0;
  double m = std::numeric_limits<double>::infinity();
  for (const auto& s : steps) m = std::min(m, s.stability_margin);
  return m;
}

double FootholdPlan::minAdhesionMargin() const {
  if (steps.empty()) return 0.0;
  double m = std::numeric_limits<double>::infinity();
  for (const auto& s : steps) m = std::min(m, s.adhesion_margin);
  return m;
}

double FootholdPlan::totalFootTravel_m() const {
  double d = 0.0;
  for (const auto& s : steps) d += (s.to.p_world - s.from.p_world).norm();
  return d;
}

Eigen::Isometry3d interpolateBodyPose(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b,
                                      double t) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = (1.0 - t) * a.translation() + t * b.translation();
  const Eigen::Quaterniond qa(a.linear()), qb(b.linear());
  T.linear() = qa.slerp(t, qb).normalized().toRotationMatrix();
  return T;
}

std::string FootholdPlan::consistencyError() const {
  std::ostringstream err;
  if (stances.size() != steps.size() + 1) {
    err << stances.size() << " stances for " << steps.size() << " steps (expected steps + 1)";
    return err.str();
  }
  constexpr double kTol = 1e-6;
  for (size_t k = 0; k < steps.size(); ++k) {
    const int leg = index(steps[k].leg);
    if ((stances[k].feet[leg].p_world - steps[k].from.p_world).norm() > kTol) {
      err << "step " << k << ": leg " << toString(steps[k].leg)
          << " does not lift from where stance " << k << " has it";
      return err.str();
    }
    if ((stances[k + 1].feet[leg].p_world - steps[k].to.p_world).norm() > kTol) {
      err << "step " << k << ": stance " << k + 1 << " does not have leg " << toString(steps[k].leg)
          << " where the step puts it";
      return err.str();
    }
    for (int i = 0; i < kNumLegs; ++i) {
      if (i != leg && (stances[k + 1].feet[i].p_world - stances[k].feet[i].p_world).norm() > kTol) {
        err << "step " << k << " moves leg " << toString(kAllLegs[i]) << " as well as "
            << toString(steps[k].leg);
        return err.str();
      }
    }
    if (!stances[k + 1].T_world_base.isApprox(steps[k].T_world_base, 1e-9)) {
      err << "stance " << k + 1 << ": body pose differs from that of step " << k;
      return err.str();
    }
  }
  return {};
}

}  // namespace ferroclimb

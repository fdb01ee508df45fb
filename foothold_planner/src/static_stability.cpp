#include "ferroclimb/foothold_planner/static_stability.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "ferroclimb/core/skew.h"

#include "ferroclimb/foothold_planner/linear_program.h"

namespace ferroclimb {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kFacets = 8;

// Terrain frame columns (t1, t2, n).
Eigen::Matrix3d terrainFrame(const Eigen::Vector3d& n_world) {
  const Eigen::Vector3d n = n_world.normalized();
  const Eigen::Vector3d ref =
      std::abs(n.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d t1 = (ref - ref.dot(n) * n).normalized();
  Eigen::Matrix3d R;
  R << t1, n.cross(t1), n;
  return R;
}

}  // namespace

std::string toString(StabilityFailure failure) {
  switch (failure) {
    case StabilityFailure::kNone:
      return "none";
    case StabilityFailure::kAdhesion:
      return "adhesion";
    case StabilityFailure::kTorque:
      return "torque";
  }
  return "unknown";
}

StaticStabilityChecker::StaticStabilityChecker(const RobotModel& robot,
                                               const StaticStabilityConfig& config)
    : robot_(&robot),
      config_(config),
      mu_(config.friction_coefficient >= 0.0 ? config.friction_coefficient
                                             : robot.stanceFrictionCoefficient()) {}

double StaticStabilityChecker::capacity_N(double quality) const {
  return robot_->magnet().normal_hold_N * std::clamp(quality, 0.0, 1.0) / config_.safety_factor;
}

std::pair<double, Eigen::Vector3d> StaticStabilityChecker::massAndCom_world(
    const Eigen::Isometry3d& T_world_base, const std::array<Eigen::Vector3d, kNumLegs>& q,
    const Eigen::Vector3d& n_base) const {
  const RigidBodyProperties rb = robot_->rigidBody(q, n_base);
  const double m = rb.mass_kg + config_.payload_kg;
  const Eigen::Vector3d com_base =
      (rb.mass_kg * rb.com_base + config_.payload_kg * config_.payload_com_base) / m;
  return {m, T_world_base * com_base};
}

StaticStabilityResult StaticStabilityChecker::evaluate(
    const Eigen::Isometry3d& T_world_base, const std::array<Eigen::Vector3d, kNumLegs>& q,
    const std::array<FootContact, kNumLegs>& feet, const std::array<bool, kNumLegs>& support,
    const Eigen::Vector3d& gravity_world) const {
  StaticStabilityResult result;
  std::vector<int> legs;
  Eigen::Vector3d n_mean_world = Eigen::Vector3d::Zero();
  for (int i = 0; i < kNumLegs; ++i) {
    if (support[i]) {
      legs.push_back(i);
      n_mean_world += feet[i].n_world;
    }
  }
  const Eigen::Matrix3d R_world_base = T_world_base.linear();
  const Eigen::Vector3d n_base = n_mean_world.norm() > 1e-9
                                     ? (R_world_base.transpose() * n_mean_world).normalized()
                                     : Eigen::Vector3d::UnitZ();
  const auto [mass, com_world] = massAndCom_world(T_world_base, q, n_base);
  const double weight = mass * gravity_world.norm();
  const int k = static_cast<int>(legs.size());
  if (k == 0) return result;

  std::vector<Eigen::Matrix3d> frames(k);
  std::vector<double> cap(k);
  for (int a = 0; a < k; ++a) {
    frames[a] = terrainFrame(feet[legs[a]].n_world);
    cap[a] = capacity_N(feet[legs[a]].quality);
  }
  const double c8 = std::cos(kPi / kFacets);
  const double tau_scale = config_.torque_limit_fraction;

  // Variables per foot: F_t1, F_t2, G = F_z + C (G >= 0 is the pull limit); then s.
  // with_margin: friction and pull tightened by s, maximise s. Otherwise: s is r, the largest
  // pull ratio, minimised with the untightened constraints.
  auto build = [&](bool with_margin, bool with_torques) {
    const int nv = 3 * k + 1;
    const int s = 3 * k;
    LinearProgram lp(nv);
    // Equilibrium: Σ frames·y = -m g + Σ n C; moments likewise.
    Eigen::MatrixXd E = Eigen::MatrixXd::Zero(6, nv);
    Eigen::VectorXd e = Eigen::VectorXd::Zero(6);
    e.head<3>() = -mass * gravity_world;
    for (int a = 0; a < k; ++a) {
      const Eigen::Vector3d r = feet[legs[a]].p_world - com_world;
      const Eigen::Vector3d n = frames[a].col(2);
      E.block<3, 3>(0, 3 * a) = frames[a];
      E.block<3, 3>(3, 3 * a) = skew(r) * frames[a];
      e.head<3>() += n * cap[a];
      e.tail<3>() += r.cross(n) * cap[a];
    }
    for (int i = 0; i < 6; ++i) lp.addEqual(E.row(i), e[i]);
    for (int a = 0; a < k; ++a) {
      const int t1 = 3 * a, t2 = 3 * a + 1, g = 3 * a + 2;
      if (!with_margin) lp.lower[g] = 0.0;  // with a margin, s <= G bounds it
      const double press = feet[legs[a]].min_push_N;
      if (press > 0.0) lp.lower[g] = std::max(lp.lower[g], press + cap[a]);  // F_z >= press
      for (int f = 0; f < kFacets; ++f) {
        const double th = 2.0 * kPi * f / kFacets;
        Eigen::RowVectorXd row = Eigen::RowVectorXd::Zero(nv);
        row[t1] = std::cos(th);
        row[t2] = std::sin(th);
        row[g] = -mu_ * c8;
        if (with_margin) row[s] = mu_ * c8;
        lp.addLessEqual(row, 0.0);
      }
      if (with_margin) {
        Eigen::RowVectorXd row = Eigen::RowVectorXd::Zero(nv);
        row[s] = 1.0;
        row[g] = -1.0;
        lp.addLessEqual(row, 0.0);  // s <= G: the pull leaves s of the capacity unused
      } else if (cap[a] > 0.0) {
        Eigen::RowVectorXd row = Eigen::RowVectorXd::Zero(nv);
        row[g] = -1.0 / cap[a];
        row[s] = -1.0;
        lp.addLessEqual(row, -1.0);  // (C - G)/C <= r
      }
      if (with_torques) {
        // τ = -Jᵀ R_wbᵀ (frames y - n C) = M y + Jᵀ R_wbᵀ n C
        const Leg leg = kAllLegs[legs[a]];
        const Eigen::Matrix3d Jt = robot_->leg(leg).jacobian(q[legs[a]]).transpose();
        const Eigen::Matrix3d M = -Jt * R_world_base.transpose() * frames[a];
        const Eigen::Vector3d tau0 = Jt * R_world_base.transpose() * frames[a].col(2) * cap[a];
        const Eigen::Vector3d lim = tau_scale * robot_->leg(leg).geometry().limits.max_torque_Nm;
        for (int j = 0; j < 3; ++j) {
          Eigen::RowVectorXd row = Eigen::RowVectorXd::Zero(nv);
          row.segment<3>(3 * a) = M.row(j);
          lp.addLessEqual(row, lim[j] - tau0[j]);
          lp.addLessEqual(-row, lim[j] + tau0[j]);
        }
      }
    }
    if (with_margin) {
      lp.cost[s] = -1.0;
      lp.lower[s] = -10.0 * weight - 1.0;
      lp.upper[s] = 10.0 * weight + 1.0;
    } else {
      lp.cost[s] = 1.0;
      lp.lower[s] = -1.0;
      lp.upper[s] = 1e3;
    }
    return lp;
  };

  const bool torques = config_.check_torques;
  const LpResult lp1 = solveLinearProgram(build(true, torques));
  double margin_N = lp1.status == LpStatus::kOptimal ? lp1.x[3 * k] : -10.0 * weight - 1.0;
  Eigen::VectorXd x = lp1.x;
  result.failure = StabilityFailure::kNone;
  if (margin_N < 0.0) {
    result.failure = StabilityFailure::kAdhesion;
    if (torques) {
      const LpResult free = solveLinearProgram(build(true, false));
      if (free.status == LpStatus::kOptimal && free.x[3 * k] >= 0.0)
        result.failure = StabilityFailure::kTorque;
    }
  }
  result.margin_N = margin_N;
  result.stability_margin = margin_N / weight;
  result.feasible = margin_N >= 0.0;
  if (result.feasible) {
    // The distribution found for the stability margin holds every pull within its capacity
    // (G >= s >= 0), so its largest pull ratio, at most 1, bounds the least one from above.
    double ratio = 0.0;
    for (int a = 0; a < k; ++a)
      if (cap[a] > 0.0) ratio = std::max(ratio, (cap[a] - x[3 * a + 2]) / cap[a]);
    const LpResult lp2 = solveLinearProgram(build(false, torques));
    if (lp2.status == LpStatus::kOptimal) ratio = std::min(ratio, lp2.x[3 * k]);
    result.adhesion_margin = 1.0 - std::clamp(ratio, 0.0, 1.0);
  }
  if (x.size() == 3 * k + 1) {
    for (int a = 0; a < k; ++a) {
      const Eigen::Vector3d y = x.segment<3>(3 * a);
      const Eigen::Vector3d f = frames[a] * y - frames[a].col(2) * cap[a];
      const int i = legs[a];
      result.f_world[i] = f;
      result.tau[i] = robot_->leg(kAllLegs[i]).jointTorques(q[i], R_world_base.transpose() * (-f));
      result.max_pull_N = std::max(result.max_pull_N, -(frames[a].col(2).dot(f)));
    }
  }
  return result;
}

}  // namespace ferroclimb

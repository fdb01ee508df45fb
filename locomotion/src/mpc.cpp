#include "ferroclimb/locomotion/mpc.h"

#include <ceres/manifold.h>
#include <ceres/problem.h>
#include <ceres/product_manifold.h>
#include <ceres/solver.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>

#include "ferroclimb/core/errors.h"
#include "mpc_costs.h"
#include "mpc_model.h"
#include "mpc_structured_solver.h"

namespace ferroclimb {

const char* toString(MpcBackend backend) {
  switch (backend) {
    case MpcBackend::kStructuredAnalytic:
      return "structured_analytic";
    case MpcBackend::kStructuredAutoDiff:
      return "structured_autodiff";
    case MpcBackend::kCeresTunedAnalytic:
      return "ceres_tuned_analytic";
    case MpcBackend::kCeresNaiveAutoDiff:
      return "ceres_naive_autodiff";
  }
  return "unknown";
}

const char* toString(MpcStatus status) {
  switch (status) {
    case MpcStatus::kSolved:
      return "solved";
    case MpcStatus::kIterationLimit:
      return "iteration_limit";
    case MpcStatus::kTimeLimit:
      return "time_limit";
    case MpcStatus::kFailedUsedPrevious:
      return "failed_used_previous";
    case MpcStatus::kFailedNoPrevious:
      return "failed_no_previous";
  }
  return "unknown";
}

namespace {

using namespace mpc;  // NOLINT: the part's private vocabulary
using Clock = std::chrono::steady_clock;
using StateManifold =
    ceres::ProductManifold<ceres::EuclideanManifold<3>, ceres::EigenQuaternionManifold,
                           ceres::EuclideanManifold<18>>;

void requirePositive(double v, const char* name) {
  if (!(v > 0.0) || !std::isfinite(v)) {
    throw InputError(std::string("MpcConfig.") + name + " must be a positive number, got " +
                     std::to_string(v));
  }
}
void requireNonNegative(double v, const char* name) {
  if (!(v >= 0.0) || !std::isfinite(v)) {
    throw InputError(std::string("MpcConfig.") + name + " must be >= 0, got " + std::to_string(v));
  }
}

const MpcConfig& validated(const MpcConfig& c) {
  requirePositive(c.horizon_s, "horizon_s");
  requirePositive(c.dt_s, "dt_s");
  requirePositive(c.far_dt_s, "far_dt_s");
  requirePositive(c.time_limit_s, "time_limit_s");
  requirePositive(c.tick_period_s, "tick_period_s");
  requireNonNegative(c.near_horizon_s, "near_horizon_s");
  requireNonNegative(c.payload_kg, "payload_kg");
  requireNonNegative(c.min_touchdown_force_N, "min_touchdown_force_N");
  requirePositive(c.max_accepted_foot_error_m, "max_accepted_foot_error_m");
  requirePositive(c.max_accepted_defect, "max_accepted_defect");
  requireNonNegative(c.defect_check_horizon_s, "defect_check_horizon_s");
  requireNonNegative(c.levenberg_damping, "levenberg_damping");
  if (c.max_iterations < 1) throw InputError("MpcConfig.max_iterations must be >= 1");
  if (c.dt_s > c.horizon_s) throw InputError("MpcConfig.dt_s is longer than horizon_s");
  if (!c.payload_position_base.allFinite()) {
    throw InputError("MpcConfig.payload_position_base must be finite");
  }
  const MpcWeights& w = c.weights;
  for (double v : {w.base_position, w.base_orientation, w.base_velocity, w.base_angular_velocity,
                   w.joint_position, w.contact_force, w.joint_velocity, w.stance_foot, w.swing_foot,
                   w.swing_force, w.terminal_factor, w.dynamics_position, w.dynamics_orientation,
                   w.dynamics_velocity, w.dynamics_angular_velocity, w.dynamics_joint}) {
    requireNonNegative(v, "weights");
  }
  const MpcBarriers& b = c.barriers;
  for (double v :
       {b.force_weight, b.force_margin_N, b.torque_weight, b.torque_margin_Nm, b.joint_speed_weight,
        b.joint_speed_margin_rad_s, b.joint_position_weight, b.joint_position_margin_rad}) {
    requireNonNegative(v, "barriers");
  }
  requirePositive(b.friction_smoothing_N, "barriers.friction_smoothing_N");
  return c;
}

std::vector<double> makeKnotTimes(const MpcConfig& c) {
  std::vector<double> t{0.0};
  const double eps = 1e-9;
  while (t.back() < c.horizon_s - eps) {
    const double step = t.back() < c.near_horizon_s - eps ? c.dt_s : c.far_dt_s;
    double next = t.back() + step;
    if (t.back() < c.near_horizon_s - eps && next > c.near_horizon_s + eps) next = c.near_horizon_s;
    // A last interval shorter than half a step is merged into the previous one.
    if (next > c.horizon_s - 0.5 * step) next = c.horizon_s;
    t.push_back(next);
  }
  return t;
}

StateVector packState(const MpcState& s) {
  StateVector x;
  x.segment<3>(kP) = s.p_world_base;
  x.segment<4>(kQuat) = s.q_world_base.normalized().coeffs();
  x.segment<3>(kV) = s.v_world_base;
  x.segment<3>(kW) = s.w_base;
  for (int j = 0; j < kNumJoints; ++j) x[kJ + j] = s.q_joints[j];
  return x;
}

void unpackState(const StateVector& x, MpcState* s) {
  s->p_world_base = x.segment<3>(kP);
  s->q_world_base.coeffs() = x.segment<4>(kQuat);
  s->v_world_base = x.segment<3>(kV);
  s->w_base = x.segment<3>(kW);
  for (int j = 0; j < kNumJoints; ++j) s->q_joints[j] = x[kJ + j];
}

bool finiteKnot(const MpcKnot& k) {
  if (!k.p_world_base.allFinite() || !k.q_world_base.coeffs().allFinite() ||
      !k.v_world_base.allFinite() || !k.w_base.allFinite() || !k.gravity_world.allFinite()) {
    return false;
  }
  if (k.q_world_base.norm() < 1e-6) return false;
  for (double q : k.q_joints) {
    if (!std::isfinite(q)) return false;
  }
  for (const MpcLegReference& leg : k.legs) {
    if (!leg.p_world_foot.allFinite() || !leg.n_world.allFinite() || leg.n_world.norm() < 1e-6 ||
        !std::isfinite(leg.adhesion_N) || !std::isfinite(leg.holding_N) ||
        !std::isfinite(leg.friction_coefficient)) {
      return false;
    }
  }
  return true;
}

bool finiteState(const MpcState& s) {
  if (!s.p_world_base.allFinite() || !s.q_world_base.coeffs().allFinite() ||
      !s.v_world_base.allFinite() || !s.w_base.allFinite() || s.q_world_base.norm() < 1e-6) {
    return false;
  }
  for (double q : s.q_joints) {
    if (!std::isfinite(q)) return false;
  }
  return true;
}

Eigen::Matrix3d pointInertia(double m, const Eigen::Vector3d& d) {
  return m * (d.squaredNorm() * Eigen::Matrix3d::Identity() - d * d.transpose());
}

}  // namespace

class Mpc::Impl {
 public:
  Impl(const RobotModel& robot, const MpcConfig& config)
      : robot_(robot), config_(validated(config)), times_(makeKnotTimes(config_)) {
    n_ = static_cast<int>(times_.size()) - 1;
    for (int i = 0; i < kNumLegs; ++i) {
      const LegKinematics& leg = robot_.leg(static_cast<Leg>(i));
      LegParams& p = model_.legs[i];
      p.p_base_hip = leg.p_base_hip();
      p.zero_yaw_rad = leg.zeroYaw_rad();
      p.coxa_m = leg.geometry().coxa_length_m;
      p.femur_m = leg.geometry().femur_length_m;
      p.tibia_m = leg.geometry().tibia_length_m;
      p.foot_m = leg.geometry().foot_length_m;
      const JointLimits& lim = leg.geometry().limits;
      const MpcBarriers& b = config_.barriers;
      for (int j = 0; j < 3; ++j) {
        model_.q_lower[3 * i + j] = lim.lower_rad[j] + b.joint_position_margin_rad;
        model_.q_upper[3 * i + j] = lim.upper_rad[j] - b.joint_position_margin_rad;
        model_.dq_max[3 * i + j] =
            std::max(0.0, lim.max_speed_rad_s[j] - b.joint_speed_margin_rad_s);
        model_.tau_max[3 * i + j] = std::max(0.0, lim.max_torque_Nm[j] - b.torque_margin_Nm);
      }
    }
    knots_.resize(n_ + 1);
    x_.assign(n_ + 1, StateVector::Zero());
    u_.assign(n_, InputVector::Zero());
    x_prev_ = x_;
    u_prev_ = u_;
    x_shift_ = x_;
    u_shift_ = u_;
    x_cold_ = x_;
    u_cold_ = u_;
    solution_.predicted.resize(n_ + 1);
    const bool analytic = config_.backend == MpcBackend::kStructuredAnalytic ||
                          config_.backend == MpcBackend::kCeresTunedAnalytic;
    for (int k = 0; k < n_; ++k) {
      dynamics_.push_back(makeDynamicsCost(&model_, &knots_[k], analytic));
      stage_.push_back(makeKnotCost(&model_, &knots_[k], analytic));
    }
    terminal_ = makeTerminalCost(&model_, &knots_[n_], analytic);
    std::vector<const ceres::CostFunction*> d, s;
    for (int k = 0; k < n_; ++k) {
      d.push_back(dynamics_[k].get());
      s.push_back(stage_[k].get());
    }
    structured_ = std::make_unique<StructuredSolver>(d, s, terminal_.get(), &manifold_,
                                                     config_.levenberg_damping);
    if (config_.backend == MpcBackend::kCeresTunedAnalytic ||
        config_.backend == MpcBackend::kCeresNaiveAutoDiff) {
      buildCeresProblem();
    }
  }

  const MpcConfig& config() const { return config_; }
  const std::vector<double>& times() const { return times_; }
  double modelMass() const { return robot_.totalMass_kg() + config_.payload_kg; }

  void reset() { have_previous_ = false; }

  const MpcSolution& solve(const MpcState& x0, const std::vector<MpcKnot>& reference,
                           double elapsed_s) {
    const Clock::time_point start = Clock::now();
    if (reference.size() != times_.size()) {
      throw InputError("Mpc::solve: the reference has " + std::to_string(reference.size()) +
                       " knots, knotTimes_s() has " + std::to_string(times_.size()));
    }
    if (elapsed_s < 0.0 || !std::isfinite(elapsed_s)) elapsed_s = config_.tick_period_s;
    bool inputs_ok = finiteState(x0);
    for (const MpcKnot& k : reference) inputs_ok = inputs_ok && finiteKnot(k);
    if (have_previous_) shiftPrevious(elapsed_s);

    bool fresh = false;
    bool iterate_finite = false;
    bool accepted = false;
    reference_mismatch_ = false;
    if (inputs_ok) {
      updateKnots(reference);
      if (!have_previous_) coldStart(reference);
      x_ = have_previous_ ? x_shift_ : x_;
      u_ = have_previous_ ? u_shift_ : u_;
      x_[0] = packState(x0);
      solution_.restarted = false;
      if (have_previous_ && config_.restart_from_reference) restartIfBetter(reference, x0);
      fresh = runSolver(start);
      iterate_finite = fresh;
      accepted = fresh && acceptable();
      // Refused after its steps: more steps, then, if it iterated from the warm start and time is
      // left, the same from the reference (a warm start carried into a poor region stays there).
      if (fresh && !accepted) fresh = iterateToAcceptance(start, &accepted);
      if (fresh && !accepted && have_previous_ && !solution_.restarted &&
          secondsSince(start) < config_.time_limit_s) {
        const int spent = solution_.iterations;
        coldStart(reference, &x_, &u_);
        x_[0] = packState(x0);
        solution_.restarted = true;
        fresh = runSolver(start);
        accepted = fresh && acceptable();
        if (fresh && !accepted) fresh = iterateToAcceptance(start, &accepted);
        solution_.iterations += spent;  // all the steps this solve took
        iterate_finite = fresh;
      }
    }
    const double elapsed = secondsSince(start);
    fresh = fresh && accepted;
    const bool late = fresh && elapsed > config_.time_limit_s;
    if (fresh) {
      solution_.status = late ? MpcStatus::kTimeLimit
                              : (last_converged_ ? MpcStatus::kSolved : MpcStatus::kIterationLimit);
      // A late solution is still the best warm start for the next tick; this tick's outputs
      // come from the previous one, as if the solve had not finished.
      x_prev_ = x_;
      u_prev_ = u_;
      if (late && have_previous_) {
        writeOutputs(x_shift_, u_shift_);
      } else {
        writeOutputs(x_, u_);
      }
      have_previous_ = true;
    } else if (have_previous_) {
      solution_.status = MpcStatus::kFailedUsedPrevious;
      // A finite iterate that failed the acceptance test still warm-starts the next tick (so
      // the iteration keeps converging instead of restarting from the same point); a failed
      // evaluation leaves the shifted previous solution.
      const bool keep = iterate_finite && !reference_mismatch_;
      x_prev_ = keep ? x_ : x_shift_;
      u_prev_ = keep ? u_ : u_shift_;
      if (finiteState(x0)) x_prev_[0] = packState(x0);
      writeOutputs(x_shift_, u_shift_);
      solution_.cost = std::numeric_limits<double>::quiet_NaN();
    } else {
      solution_.status = MpcStatus::kFailedNoPrevious;
      holdReference(x0, reference);
    }
    solution_.solve_time_ms = 1e3 * std::chrono::duration<double>(Clock::now() - start).count();
    return solution_;
  }

  MpcState simulate(const MpcState& s, const std::array<Eigen::Vector3d, kNumLegs>& f,
                    const std::array<double, kNumJoints>& dq, const MpcKnot& reference,
                    double dt_s) const {
    KnotData k;
    fillKnot(reference, dt_s, &k);
    const StateVector x = packState(s);
    InputVector u;
    for (int i = 0; i < kNumLegs; ++i) u.segment<3>(kUF + 3 * i) = f[i];
    for (int j = 0; j < kNumJoints; ++j) u[kUDq + j] = dq[j];
    // Forward step of the discretisation: the state whose defect from x is zero.
    const double t = dt_s;
    const Eigen::Matrix3d R = quatToMatrix(x.data() + kQuat);
    Eigen::Vector3d f_sum = Eigen::Vector3d::Zero(), torque = Eigen::Vector3d::Zero();
    for (int i = 0; i < kNumLegs; ++i) {
      f_sum += f[i];
      const Eigen::Vector3d lever = ankleBase(model_.legs[i], x.data() + kJ + 3 * i) -
                                    model_.legs[i].foot_m * k.legs[i].n_base_ref - k.com_base;
      torque += lever.cross(R.transpose() * f[i]);
    }
    const Eigen::Vector3d a = f_sum / k.mass_kg + k.gravity;
    const Eigen::Vector3d w = s.w_base;
    MpcState out;
    out.p_world_base = s.p_world_base + t * s.v_world_base + 0.5 * t * t * a;
    out.v_world_base = s.v_world_base + t * a;
    out.w_base = w + t * (k.inertia_inv * (torque - w.cross(k.inertia * w)));
    double e[4], q[4];
    quatExp<double>(t * w, e);
    quatMultiply(x.data() + kQuat, e, q);
    out.q_world_base.coeffs() << q[0], q[1], q[2], q[3];
    out.q_world_base.normalize();
    for (int j = 0; j < kNumJoints; ++j) out.q_joints[j] = s.q_joints[j] + t * dq[j];
    return out;
  }

  MpcDerivativeCheck checkDerivatives() const {
    MpcDerivativeCheck out;
    const bool analytic = config_.backend == MpcBackend::kStructuredAnalytic ||
                          config_.backend == MpcBackend::kCeresTunedAnalytic;
    auto compare = [&](const ceres::CostFunction& a, const ceres::CostFunction& b,
                       const std::vector<const double*>& params,
                       const std::vector<bool>& is_state) {
      const int rows = a.num_residuals();
      std::vector<double> ra(rows), rb(rows);
      std::vector<std::vector<double>> ja, jb;
      std::vector<double*> pa, pb;
      const auto& sizes = a.parameter_block_sizes();
      for (int size : sizes) {
        ja.emplace_back(static_cast<size_t>(rows) * size);
        jb.emplace_back(static_cast<size_t>(rows) * size);
      }
      for (size_t i = 0; i < sizes.size(); ++i) {
        pa.push_back(ja[i].data());
        pb.push_back(jb[i].data());
      }
      a.Evaluate(params.data(), ra.data(), pa.data());
      b.Evaluate(params.data(), rb.data(), pb.data());
      for (size_t i = 0; i < sizes.size(); ++i) {
        Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> A(
            ja[i].data(), rows, sizes[i]),
            B(jb[i].data(), rows, sizes[i]);
        Eigen::MatrixXd At = A, Bt = B;
        if (is_state[i]) {
          // Compare in the tangent: the ambient Jacobians may differ along the quaternion's norm.
          const Eigen::Matrix<double, 4, 3> P = quaternionPlusJacobian(params[i] + kQuat);
          At.resize(rows, kStateTangentSize);
          Bt.resize(rows, kStateTangentSize);
          At << A.leftCols<3>(), A.middleCols<4>(kQuat) * P, A.rightCols<18>();
          Bt << B.leftCols<3>(), B.middleCols<4>(kQuat) * P, B.rightCols<18>();
        }
        const double err = (At - Bt).cwiseAbs().maxCoeff();
        const double scale = std::max(1.0, Bt.cwiseAbs().maxCoeff());
        out.max_abs_error = std::max(out.max_abs_error, err);
        out.max_rel_error = std::max(out.max_rel_error, err / scale);
      }
      ++out.blocks;
    };
    for (int k = 0; k < n_; ++k) {
      const auto d_other = makeDynamicsCost(&model_, &knots_[k], !analytic);
      const auto s_other = makeKnotCost(&model_, &knots_[k], !analytic);
      const ceres::CostFunction& d_an = analytic ? *dynamics_[k] : *d_other;
      const ceres::CostFunction& d_ad = analytic ? *d_other : *dynamics_[k];
      const ceres::CostFunction& s_an = analytic ? *stage_[k] : *s_other;
      const ceres::CostFunction& s_ad = analytic ? *s_other : *stage_[k];
      compare(d_an, d_ad, {x_[k].data(), u_[k].data(), x_[k + 1].data()}, {true, false, true});
      compare(s_an, s_ad, {x_[k].data(), u_[k].data()}, {true, false});
    }
    const auto t_other = makeTerminalCost(&model_, &knots_[n_], !analytic);
    compare(analytic ? *terminal_ : *t_other, analytic ? *t_other : *terminal_, {x_[n_].data()},
            {true});
    return out;
  }

 private:
  void buildCeresProblem() {
    ceres::Problem::Options po;
    po.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    const bool tuned = config_.backend == MpcBackend::kCeresTunedAnalytic;
    if (tuned) {
      // The analytic cost functions were validated against autodiff (checkDerivatives, tests).
      po.disable_all_safety_checks = true;
      po.enable_fast_removal = true;
    }
    problem_ = std::make_unique<ceres::Problem>(po);
    for (int k = 0; k <= n_; ++k) {
      problem_->AddParameterBlock(x_[k].data(), kStateSize, &manifold_);
      if (k < n_) problem_->AddParameterBlock(u_[k].data(), kInputSize);
    }
    for (int k = 0; k < n_; ++k) {
      problem_->AddResidualBlock(dynamics_[k].get(), nullptr, x_[k].data(), u_[k].data(),
                                 x_[k + 1].data());
      problem_->AddResidualBlock(stage_[k].get(), nullptr, x_[k].data(), u_[k].data());
    }
    problem_->AddResidualBlock(terminal_.get(), nullptr, x_[n_].data());
    problem_->SetParameterBlockConstant(x_[0].data());
    options_.max_num_iterations = config_.max_iterations;
    options_.max_solver_time_in_seconds = config_.time_limit_s;
    options_.logging_type = ceres::SILENT;
    options_.minimizer_progress_to_stdout = false;
    options_.num_threads = 1;
    if (tuned) {
      options_.linear_solver_type = ceres::SPARSE_SCHUR;
      options_.sparse_linear_algebra_library_type = ceres::SUITE_SPARSE;
      auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
      for (int k = 0; k < n_; ++k) ordering->AddElementToGroup(u_[k].data(), 0);
      for (int k = 1; k <= n_; ++k) ordering->AddElementToGroup(x_[k].data(), 1);
      options_.linear_solver_ordering = ordering;
      options_.jacobi_scaling = false;
      options_.initial_trust_region_radius = 1e8;  // Gauss-Newton-like first step
      options_.use_nonmonotonic_steps = false;
      options_.function_tolerance = 1e-10;
      options_.gradient_tolerance = 1e-12;
      options_.parameter_tolerance = 1e-10;
    }
  }

  // Rewrites every knot's data from the reference.
  void updateKnots(const std::vector<MpcKnot>& reference) {
    for (int k = 0; k <= n_; ++k) {
      fillKnot(reference[k], k < n_ ? times_[k + 1] - times_[k] : 0.0, &knots_[k]);
    }
  }

  void fillKnot(const MpcKnot& ref, double dt, KnotData* out) const {
    KnotData& k = *out;
    const MpcWeights& w = config_.weights;
    const MpcBarriers& b = config_.barriers;
    k.dt = dt;
    const bool terminal = dt <= 0.0;
    const double scale = terminal ? w.terminal_factor : dt;
    const Eigen::Quaterniond q_ref = ref.q_world_base.normalized();
    const Eigen::Matrix3d R_ref = q_ref.toRotationMatrix();
    // Composite body at the reference joints, plus the payload.
    std::array<Eigen::Vector3d, kNumLegs> q_legs;
    Eigen::Vector3d n_mean = Eigen::Vector3d::Zero();
    for (int i = 0; i < kNumLegs; ++i) {
      q_legs[i] =
          Eigen::Vector3d(ref.q_joints[3 * i], ref.q_joints[3 * i + 1], ref.q_joints[3 * i + 2]);
      n_mean += R_ref.transpose() * ref.legs[i].n_world.normalized();
    }
    if (n_mean.norm() < 1e-6) n_mean = Eigen::Vector3d::UnitZ();
    const RigidBodyProperties body = robot_.rigidBody(q_legs, n_mean.normalized());
    const double mp = config_.payload_kg;
    k.mass_kg = body.mass_kg + mp;
    k.com_base = (body.mass_kg * body.com_base + mp * config_.payload_position_base) / k.mass_kg;
    k.inertia = body.inertia_com_base + pointInertia(body.mass_kg, body.com_base - k.com_base) +
                pointInertia(mp, config_.payload_position_base - k.com_base);
    k.inertia_inv = k.inertia.inverse();
    k.gravity = ref.gravity_world;
    k.p_ref = ref.p_world_base;
    k.q_ref = q_ref.coeffs();
    k.v_ref = ref.v_world_base;
    k.w_ref = ref.w_base;
    for (int j = 0; j < kNumJoints; ++j) k.qj_ref[j] = ref.q_joints[j];
    int stances = 0;
    for (const MpcLegReference& leg : ref.legs) stances += leg.stance ? 1 : 0;
    const Eigen::Vector3d f_share = stances > 0
                                        ? Eigen::Vector3d(-k.mass_kg * ref.gravity_world / stances)
                                        : Eigen::Vector3d::Zero();
    for (int i = 0; i < kNumLegs; ++i) {
      const MpcLegReference& r = ref.legs[i];
      KnotLeg& leg = k.legs[i];
      leg.stance = r.stance;
      leg.n_world = r.n_world.normalized();
      leg.n_base_ref = R_ref.transpose() * leg.n_world;
      leg.p_world_ankle_target = r.p_world_foot + model_.legs[i].foot_m * leg.n_world;
      leg.adhesion_N = std::max(0.0, r.adhesion_N);
      leg.cone_adhesion_N = std::max(leg.adhesion_N, r.holding_N);
      leg.mu = std::max(0.0, r.friction_coefficient);
      leg.min_push_N = config_.min_touchdown_force_N;
      leg.f_ref = r.stance ? f_share : Eigen::Vector3d::Zero();
      leg.s_force = std::sqrt((r.stance ? w.contact_force : w.swing_force) * scale);
      leg.s_foot = std::sqrt((r.stance ? w.stance_foot : w.swing_foot) * scale);
      leg.s_cone = r.stance && !terminal ? std::sqrt(b.force_weight * scale) : 0.0;
      leg.s_touchdown =
          r.stance && r.recent_touchdown && !terminal ? std::sqrt(b.force_weight * scale) : 0.0;
      if (terminal) leg.s_force = 0.0;
    }
    k.s_p = std::sqrt(w.base_position * scale);
    k.s_r = std::sqrt(w.base_orientation * scale);
    k.s_v = std::sqrt(w.base_velocity * scale);
    k.s_w = std::sqrt(w.base_angular_velocity * scale);
    k.s_j = std::sqrt(w.joint_position * scale);
    k.s_dq = terminal ? 0.0 : std::sqrt(w.joint_velocity * scale);
    k.s_tau = terminal ? 0.0 : std::sqrt(b.torque_weight * scale);
    k.s_speed = terminal ? 0.0 : std::sqrt(b.joint_speed_weight * scale);
    k.s_range = std::sqrt(b.joint_position_weight * scale);
    k.d_p = std::sqrt(w.dynamics_position);
    k.d_r = std::sqrt(w.dynamics_orientation);
    k.d_v = std::sqrt(w.dynamics_velocity);
    k.d_w = std::sqrt(w.dynamics_angular_velocity);
    k.d_j = std::sqrt(w.dynamics_joint);
    k.friction_eps_N = b.friction_smoothing_N;
    k.cone_margin_N = b.force_margin_N;
  }

  void coldStart(const std::vector<MpcKnot>& reference) { coldStart(reference, &x_, &u_); }

  // The reference as an iterate: states on it, forces spreading the weight over the stances.
  void coldStart(const std::vector<MpcKnot>& reference, std::vector<StateVector>* x_out,
                 std::vector<InputVector>* u_out) const {
    std::vector<StateVector>& x = *x_out;
    std::vector<InputVector>& u = *u_out;
    for (int k = 0; k <= n_; ++k) {
      MpcState s;
      s.p_world_base = reference[k].p_world_base;
      s.q_world_base = reference[k].q_world_base;
      s.v_world_base = reference[k].v_world_base;
      s.w_base = reference[k].w_base;
      s.q_joints = reference[k].q_joints;
      x[k] = packState(s);
      if (k < n_) {
        u[k].setZero();
        for (int i = 0; i < kNumLegs; ++i) u[k].segment<3>(kUF + 3 * i) = knots_[k].legs[i].f_ref;
      }
    }
  }

  // Real-time iteration takes two Gauss-Newton steps per tick from the shifted previous solution.
  // When that warm start has been carried into a poor region (a touchdown earlier or later than
  // the schedule, a measured state far from the prediction), its steps stay there: the solves
  // grow chaotic forces along the horizon and fail in a row. The reference itself, started from
  // the measured state, is then the better iterate; whichever costs less is iterated on.
  void restartIfBetter(const std::vector<MpcKnot>& reference, const MpcState& x0) {
    const double warm = structured_->cost(x_, u_);
    coldStart(reference, &x_cold_, &u_cold_);
    x_cold_[0] = packState(x0);
    const double cold = structured_->cost(x_cold_, u_cold_);
    if (cold < warm) {
      x_ = x_cold_;
      u_ = u_cold_;
      solution_.restarted = true;
    }
  }

  // The previous solution at times t_k + elapsed: states interpolated (slerp for the
  // orientation), inputs held over their interval, the last ones held beyond the horizon.
  void shiftPrevious(double elapsed_s) {
    int j = 0;
    for (int k = 0; k <= n_; ++k) {
      const double t = times_[k] + elapsed_s;
      while (j < n_ - 1 && times_[j + 1] <= t) ++j;
      if (t >= times_[n_]) {
        x_shift_[k] = x_prev_[n_];
      } else {
        const double s = std::clamp((t - times_[j]) / (times_[j + 1] - times_[j]), 0.0, 1.0);
        const StateVector& a = x_prev_[j];
        const StateVector& b = x_prev_[j + 1];
        x_shift_[k] = (1.0 - s) * a + s * b;
        Eigen::Quaterniond qa, qb;
        qa.coeffs() = a.segment<4>(kQuat);
        qb.coeffs() = b.segment<4>(kQuat);
        x_shift_[k].segment<4>(kQuat) = qa.slerp(s, qb).normalized().coeffs();
      }
      if (k < n_) u_shift_[k] = u_prev_[t >= times_[n_] ? n_ - 1 : j];
    }
  }

  bool runSolver(Clock::time_point start) {
    last_converged_ = false;
    if (problem_) {
      ceres::Solver::Summary summary;
      const double used = std::chrono::duration<double>(Clock::now() - start).count();
      options_.max_solver_time_in_seconds = std::max(1e-4, config_.time_limit_s - used);
      ceres::Solve(options_, problem_.get(), &summary);
      solution_.iterations = static_cast<int>(summary.iterations.size()) - 1;
      solution_.initial_cost = summary.initial_cost;
      solution_.cost = summary.final_cost;
      last_converged_ = summary.termination_type == ceres::CONVERGENCE;
      return summary.IsSolutionUsable() && std::isfinite(summary.final_cost);
    }
    const StructuredResult r =
        structured_->solve(x_, u_, config_.max_iterations, config_.time_limit_s, start);
    solution_.iterations = r.iterations;
    solution_.initial_cost = r.initial_cost;
    solution_.cost = r.final_cost;
    last_converged_ = r.converged;
    return r.ok && std::isfinite(r.final_cost);
  }

  static double secondsSince(Clock::time_point start) {
    return std::chrono::duration<double>(Clock::now() - start).count();
  }

  // A solution the acceptance test refuses after max_iterations steps (its near-horizon dynamics
  // still broken: a contact change the warm start did not foresee) takes further single steps, up
  // to max_iterations_to_accept in all and within the time limit, until it passes (*accepted).
  // False if a step fails.
  bool iterateToAcceptance(Clock::time_point start, bool* accepted) {
    if (problem_) return true;  // the Ceres backends: their iterations are Ceres's
    while (solution_.iterations < config_.max_iterations_to_accept &&
           secondsSince(start) <= config_.time_limit_s) {
      const StructuredResult r = structured_->solve(x_, u_, 1, config_.time_limit_s, start);
      if (!r.ok || !std::isfinite(r.final_cost)) return false;
      solution_.iterations += r.iterations;
      solution_.cost = r.final_cost;
      last_converged_ = r.converged;
      if (r.iterations == 0) break;
      *accepted = acceptable();
      if (*accepted) break;
    }
    return true;
  }

  // Physical constraint violations of (x, u), worst over the horizon.
  // `near_defect`: the largest defect of the intervals within defect_check_horizon_s.
  MpcViolation violations(const std::vector<StateVector>& x, const std::vector<InputVector>& u,
                          double* knot0_foot_error, double* near_defect) const {
    MpcViolation v;
    *knot0_foot_error = 0.0;
    *near_defect = 0.0;
    double r[kKnotRows];
    for (int k = 0; k <= n_; ++k) {
      const KnotData& kd = knots_[k];
      const Eigen::Matrix3d R = quatToMatrix(x[k].data() + kQuat);
      if (k < n_) {
        dynamicsResidual(model_, kd, x[k].data(), u[k].data(), x[k + 1].data(), r);
        const double scales[5] = {kd.d_p, kd.d_r, kd.d_v, kd.d_w, kd.d_j};
        for (int i = 0; i < kDynamicsRows; ++i) {
          const double s = scales[i < 12 ? i / 3 : 4];
          if (s > 0) v.dynamics_defect = std::max(v.dynamics_defect, std::abs(r[i]) / s);
          if (s > 0 && (k == 0 || times_[k] < config_.defect_check_horizon_s)) {
            *near_defect = std::max(*near_defect, std::abs(r[i]) / s);
          }
        }
      }
      for (int i = 0; i < kNumLegs; ++i) {
        const KnotLeg& leg = kd.legs[i];
        const double* qi = x[k].data() + kJ + 3 * i;
        const Eigen::Vector3d ankle = x[k].segment<3>(kP) + R * ankleBase(model_.legs[i], qi);
        const double e = (ankle - leg.p_world_ankle_target).norm();
        if (leg.stance) {
          v.stance_foot_error_m = std::max(v.stance_foot_error_m, e);
          if (k == 0) *knot0_foot_error = std::max(*knot0_foot_error, e);
        } else {
          v.swing_foot_error_m = std::max(v.swing_foot_error_m, e);
        }
        if (k == n_) continue;
        const Eigen::Vector3d f = u[k].segment<3>(kUF + 3 * i);
        const double f_n = f.dot(leg.n_world);
        const double f_t = (f - f_n * leg.n_world).norm();
        if (!leg.stance) {
          v.swing_force_N = std::max(v.swing_force_N, f.norm());
        } else {
          v.friction_cone_N =
              std::max(v.friction_cone_N, f_t - leg.mu * (f_n + leg.cone_adhesion_N));
          v.pull_N = std::max(v.pull_N, -f_n - leg.adhesion_N);
          if (leg.s_touchdown > 0.0) {
            v.touchdown_force_N = std::max(v.touchdown_force_N, leg.min_push_N - f_n);
          }
        }
        const Eigen::Vector3d tau =
            legTorques(model_.legs[i], qi, Eigen::Vector3d(-(R.transpose() * f)));
        const JointLimits& lim = robot_.leg(static_cast<Leg>(i)).geometry().limits;
        for (int j = 0; j < 3; ++j) {
          v.joint_torque_Nm = std::max(v.joint_torque_Nm, std::abs(tau[j]) - lim.max_torque_Nm[j]);
          v.joint_speed_rad_s = std::max(v.joint_speed_rad_s,
                                         std::abs(u[k][kUDq + 3 * i + j]) - lim.max_speed_rad_s[j]);
        }
      }
      for (int i = 0; i < kNumLegs; ++i) {
        const JointLimits& lim = robot_.leg(static_cast<Leg>(i)).geometry().limits;
        for (int j = 0; j < 3; ++j) {
          const double q = x[k][kJ + 3 * i + j];
          v.joint_position_rad =
              std::max(v.joint_position_rad, std::max(q - lim.upper_rad[j], lim.lower_rad[j] - q));
        }
      }
    }
    v.friction_cone_N = std::max(0.0, v.friction_cone_N);
    v.pull_N = std::max(0.0, v.pull_N);
    v.touchdown_force_N = std::max(0.0, v.touchdown_force_N);
    v.joint_torque_Nm = std::max(0.0, v.joint_torque_Nm);
    v.joint_speed_rad_s = std::max(0.0, v.joint_speed_rad_s);
    v.joint_position_rad = std::max(0.0, v.joint_position_rad);
    return v;
  }

  // Sets reference_mismatch_ when the measured state's stance feet are off their footholds (the
  // iterate then answers a reference the robot is not in, and is dropped).
  bool acceptable() {
    double foot0 = 0.0, near_defect = 0.0;
    solution_.violation = violations(x_, u_, &foot0, &near_defect);
    reference_mismatch_ = foot0 > config_.max_accepted_foot_error_m;
    return !reference_mismatch_ && near_defect <= config_.max_accepted_defect;
  }

  void writeOutputs(const std::vector<StateVector>& x, const std::vector<InputVector>& u) {
    const Eigen::Matrix3d R = quatToMatrix(x[0].data() + kQuat);
    for (int i = 0; i < kNumLegs; ++i) {
      const Eigen::Vector3d f = u[0].segment<3>(kUF + 3 * i);
      solution_.f_world_foot[i] = f;
      const Eigen::Vector3d q(x[0][kJ + 3 * i], x[0][kJ + 3 * i + 1], x[0][kJ + 3 * i + 2]);
      const Eigen::Vector3d tau =
          robot_.leg(static_cast<Leg>(i)).jointTorques(q, -(R.transpose() * f));
      for (int j = 0; j < 3; ++j) solution_.tau_joints[3 * i + j] = tau[j];
    }
    for (int j = 0; j < kNumJoints; ++j) {
      solution_.dq_joints[j] = u[0][kUDq + j];
      solution_.q_joints_next[j] = x[1][kJ + j];
    }
    for (int k = 0; k <= n_; ++k) unpackState(x[k], &solution_.predicted[k]);
  }

  // No solution at all: hold the reference (forces spread over the stances, joints still).
  void holdReference(const MpcState& x0, const std::vector<MpcKnot>& reference) {
    auto finite_or = [](double v, double fallback) { return std::isfinite(v) ? v : fallback; };
    const MpcKnot& r0 = reference[0];
    int stances = 0;
    for (const MpcLegReference& leg : r0.legs) stances += leg.stance ? 1 : 0;
    const double mass = modelMass();
    for (int i = 0; i < kNumLegs; ++i) {
      Eigen::Vector3d f = Eigen::Vector3d::Zero();
      if (r0.legs[i].stance && stances > 0 && r0.gravity_world.allFinite()) {
        f = -mass * r0.gravity_world / stances;
      }
      solution_.f_world_foot[i] = f;
    }
    for (int j = 0; j < kNumJoints; ++j) {
      solution_.dq_joints[j] = 0.0;
      solution_.tau_joints[j] = 0.0;
      solution_.q_joints_next[j] = finite_or(x0.q_joints[j], finite_or(r0.q_joints[j], 0.0));
    }
    for (int k = 0; k <= n_; ++k) {
      MpcState& s = solution_.predicted[k];
      s = MpcState();
      s.q_joints = solution_.q_joints_next;
      if (finiteState(x0)) {
        s.p_world_base = x0.p_world_base;
        s.q_world_base = x0.q_world_base.normalized();
      }
    }
    solution_.cost = std::numeric_limits<double>::quiet_NaN();
    solution_.iterations = 0;
  }

  RobotModel robot_;
  MpcConfig config_;
  std::vector<double> times_;
  int n_ = 0;
  ModelParams model_;
  std::vector<KnotData> knots_;
  std::vector<StateVector> x_, x_prev_, x_shift_, x_cold_;
  std::vector<InputVector> u_, u_prev_, u_shift_, u_cold_;
  bool have_previous_ = false;
  bool last_converged_ = false;
  bool reference_mismatch_ = false;
  StateManifold manifold_{ceres::EuclideanManifold<3>(), ceres::EigenQuaternionManifold(),
                          ceres::EuclideanManifold<18>()};
  std::vector<std::unique_ptr<ceres::CostFunction>> dynamics_, stage_;
  std::unique_ptr<ceres::CostFunction> terminal_;
  std::unique_ptr<StructuredSolver> structured_;
  std::unique_ptr<ceres::Problem> problem_;
  ceres::Solver::Options options_;
  MpcSolution solution_;
};

Mpc::Mpc(const RobotModel& robot, const MpcConfig& config)
    : impl_(std::make_unique<Impl>(robot, config)) {}
Mpc::~Mpc() = default;
const MpcConfig& Mpc::config() const { return impl_->config(); }
const std::vector<double>& Mpc::knotTimes_s() const { return impl_->times(); }
const MpcSolution& Mpc::solve(const MpcState& x0, const std::vector<MpcKnot>& reference,
                              double elapsed_s) {
  return impl_->solve(x0, reference, elapsed_s);
}
void Mpc::reset() { impl_->reset(); }
MpcState Mpc::simulate(const MpcState& x, const std::array<Eigen::Vector3d, kNumLegs>& f,
                       const std::array<double, kNumJoints>& dq, const MpcKnot& reference,
                       double dt_s) const {
  return impl_->simulate(x, f, dq, reference, dt_s);
}
double Mpc::modelMass_kg() const { return impl_->modelMass(); }
MpcDerivativeCheck Mpc::checkDerivatives() const { return impl_->checkDerivatives(); }

}  // namespace ferroclimb

#include "mpc_structured_solver.h"

#include <Eigen/Cholesky>
#include <cmath>
#include <limits>

#include "mpc_costs.h"

namespace ferroclimb::mpc {
namespace {

template <int Rows>
using TangentJacobian = Eigen::Matrix<double, Rows, kStateTangentSize>;

/// Ambient state Jacobian (Rows × 25) → tangent (Rows × 24) through the manifold's PlusJacobian,
/// whose only non-identity block is the quaternion's.
template <int Rows>
TangentJacobian<Rows> toTangent(const Eigen::Matrix<double, Rows, kStateSize, Eigen::RowMajor>& J,
                                const StateVector& x) {
  TangentJacobian<Rows> T;
  T.template leftCols<3>() = J.template leftCols<3>();
  T.template middleCols<3>(kTR) =
      J.template middleCols<4>(kQuat) * quaternionPlusJacobian(x.data() + kQuat);
  T.template rightCols<18>() = J.template rightCols<18>();
  return T;
}

bool finite(double v) { return std::isfinite(v); }

}  // namespace

StructuredSolver::StructuredSolver(std::vector<const ceres::CostFunction*> dynamics,
                                   std::vector<const ceres::CostFunction*> stage,
                                   const ceres::CostFunction* terminal,
                                   const ceres::Manifold* state_manifold, double damping)
    : n_(static_cast<int>(dynamics.size())),
      dynamics_(std::move(dynamics)),
      stage_(std::move(stage)),
      terminal_(terminal),
      manifold_(state_manifold),
      damping_(damping) {
  s_xx_.assign(n_ + 1, Mat24::Zero());
  s_xx1_.assign(n_ + 1, Mat24::Zero());
  g_x_.assign(n_ + 1, TangentVector::Zero());
  g_x_orig_.assign(n_ + 1, TangentVector::Zero());
  m_a_.assign(n_, Mat24::Zero());
  m_b_.assign(n_, Mat24::Zero());
  m_.assign(n_, InputVector::Zero());
  g_u_orig_.assign(n_, InputVector::Zero());
  y_mat_.assign(n_ + 1, Mat24::Zero());
  y_vec_.assign(n_ + 1, TangentVector::Zero());
  dx_.assign(n_ + 1, TangentVector::Zero());
  du_.assign(n_, InputVector::Zero());
  x_trial_.assign(n_ + 1, StateVector::Zero());
  u_trial_.assign(n_, InputVector::Zero());
  residual_buffer_.assign(kKnotRows, 0.0);
}

double StructuredSolver::cost(const std::vector<StateVector>& x,
                              const std::vector<InputVector>& u) {
  double total = 0.0;
  double* r = residual_buffer_.data();
  for (int k = 0; k < n_; ++k) {
    const double* pd[3] = {x[k].data(), u[k].data(), x[k + 1].data()};
    if (!dynamics_[k]->Evaluate(pd, r, nullptr)) return std::numeric_limits<double>::infinity();
    for (int i = 0; i < kDynamicsRows; ++i) total += r[i] * r[i];
    const double* pk[2] = {x[k].data(), u[k].data()};
    if (!stage_[k]->Evaluate(pk, r, nullptr)) return std::numeric_limits<double>::infinity();
    for (int i = 0; i < kKnotRows; ++i) total += r[i] * r[i];
  }
  const double* pt[1] = {x[n_].data()};
  if (!terminal_->Evaluate(pt, r, nullptr)) return std::numeric_limits<double>::infinity();
  for (int i = 0; i < kKnotRows; ++i) total += r[i] * r[i];
  total *= 0.5;
  return finite(total) ? total : std::numeric_limits<double>::infinity();
}

bool StructuredSolver::linearize(const std::vector<StateVector>& x,
                                 const std::vector<InputVector>& u) {
  double total = 0.0;
  for (int k = 0; k <= n_; ++k) {
    s_xx_[k].setZero();
    s_xx1_[k].setZero();
    g_x_[k].setZero();
    g_x_orig_[k].setZero();
  }
  for (int k = 0; k < n_; ++k) {
    // Dynamics block (x_k, u_k, x_k+1).
    const double* pd[3] = {x[k].data(), u[k].data(), x[k + 1].data()};
    double* jd[3] = {jd_x_.data(), jd_u_.data(), jd_x1_.data()};
    if (!dynamics_[k]->Evaluate(pd, rd_.data(), jd)) return false;
    const TangentJacobian<kDynamicsRows> A = toTangent<kDynamicsRows>(jd_x_, x[k]);
    const TangentJacobian<kDynamicsRows> C = toTangent<kDynamicsRows>(jd_x1_, x[k + 1]);
    const auto& B = jd_u_;
    // Stage block (x_k, u_k).
    const double* pk[2] = {x[k].data(), u[k].data()};
    double* jk[2] = {jk_x_.data(), jk_u_.data()};
    if (!stage_[k]->Evaluate(pk, rk_.data(), jk)) return false;
    const TangentJacobian<kKnotRows> Kx = toTangent<kKnotRows>(jk_x_, x[k]);
    const auto& Ku = jk_u_;
    total += rd_.squaredNorm() + rk_.squaredNorm();

    Mat24 h_uu;
    h_uu.noalias() = B.transpose() * B;
    h_uu.noalias() += Ku.transpose() * Ku;
    h_uu.diagonal().array() += damping_;
    Mat24 h_ux;
    h_ux.noalias() = B.transpose() * A;
    h_ux.noalias() += Ku.transpose() * Kx;
    Mat24 h_ux1;
    h_ux1.noalias() = B.transpose() * C;
    InputVector g_u;
    g_u.noalias() = B.transpose() * rd_;
    g_u.noalias() += Ku.transpose() * rk_;
    g_u_orig_[k] = g_u;
    s_xx_[k].noalias() += A.transpose() * A;
    s_xx_[k].noalias() += Kx.transpose() * Kx;
    s_xx_[k + 1].noalias() += C.transpose() * C;
    s_xx1_[k].noalias() += A.transpose() * C;
    TangentVector g_k;
    g_k.noalias() = A.transpose() * rd_;
    g_k.noalias() += Kx.transpose() * rk_;
    TangentVector g_k1;
    g_k1.noalias() = C.transpose() * rd_;
    g_x_[k] += g_k;
    g_x_[k + 1] += g_k1;
    g_x_orig_[k] += g_k;
    g_x_orig_[k + 1] += g_k1;

    // Eliminate u_k: it couples only x_k and x_k+1.
    const Eigen::LLT<Mat24> llt(h_uu);
    if (llt.info() != Eigen::Success) return false;
    m_a_[k] = llt.solve(h_ux);
    m_b_[k] = llt.solve(h_ux1);
    m_[k] = llt.solve(g_u);
    s_xx_[k].noalias() -= h_ux.transpose() * m_a_[k];
    s_xx_[k + 1].noalias() -= h_ux1.transpose() * m_b_[k];
    s_xx1_[k].noalias() -= h_ux.transpose() * m_b_[k];
    g_x_[k].noalias() -= h_ux.transpose() * m_[k];
    g_x_[k + 1].noalias() -= h_ux1.transpose() * m_[k];
  }
  const double* pt[1] = {x[n_].data()};
  double* jt[1] = {jk_x_.data()};
  if (!terminal_->Evaluate(pt, rk_.data(), jt)) return false;
  const TangentJacobian<kKnotRows> T = toTangent<kKnotRows>(jk_x_, x[n_]);
  s_xx_[n_].noalias() += T.transpose() * T;
  TangentVector g_t;
  g_t.noalias() = T.transpose() * rk_;
  g_x_[n_] += g_t;
  g_x_orig_[n_] += g_t;
  total += rk_.squaredNorm();
  cost_ = 0.5 * total;
  return finite(cost_);
}

bool StructuredSolver::solveStep() {
  // Block-tridiagonal Cholesky over x_1..x_N (x_0 is fixed): forward sweep, then back
  // substitution; finally the inputs from their elimination.
  for (int k = 1; k <= n_; ++k) {
    Mat24 d = s_xx_[k];
    d.diagonal().array() += damping_;
    TangentVector g = g_x_[k];
    if (k > 1) {
      d.noalias() -= s_xx1_[k - 1].transpose() * y_mat_[k - 1];
      g.noalias() -= s_xx1_[k - 1].transpose() * y_vec_[k - 1];
    }
    const Eigen::LLT<Mat24> llt(d);
    if (llt.info() != Eigen::Success) return false;
    if (k < n_) y_mat_[k] = llt.solve(s_xx1_[k]);
    y_vec_[k] = llt.solve(g);
  }
  dx_[0].setZero();
  dx_[n_] = -y_vec_[n_];
  for (int k = n_ - 1; k >= 1; --k) {
    dx_[k] = -y_vec_[k];
    dx_[k].noalias() -= y_mat_[k] * dx_[k + 1];
  }
  for (int k = 0; k < n_; ++k) {
    du_[k] = -m_[k];
    if (k > 0) du_[k].noalias() -= m_a_[k] * dx_[k];
    du_[k].noalias() -= m_b_[k] * dx_[k + 1];
  }
  for (int k = 0; k <= n_; ++k) {
    if (!dx_[k].allFinite()) return false;
    if (k < n_ && !du_[k].allFinite()) return false;
  }
  return true;
}

StructuredResult StructuredSolver::solve(std::vector<StateVector>& x, std::vector<InputVector>& u,
                                         int max_iterations, double time_limit_s,
                                         std::chrono::steady_clock::time_point start) {
  using Clock = std::chrono::steady_clock;
  StructuredResult result;
  result.initial_cost = std::numeric_limits<double>::infinity();
  for (int it = 0; it < max_iterations; ++it) {
    if (it > 0 && std::chrono::duration<double>(Clock::now() - start).count() > time_limit_s) {
      result.late = true;
      break;
    }
    if (!linearize(x, u)) return result;
    if (it == 0) result.initial_cost = cost_;
    result.final_cost = cost_;
    if (!solveStep()) return result;
    ++result.iterations;
    double slope = 0.0, step_max = 0.0;
    for (int k = 0; k <= n_; ++k) {
      slope += g_x_orig_[k].dot(dx_[k]);
      step_max = std::max(step_max, dx_[k].cwiseAbs().maxCoeff());
      if (k < n_) {
        slope += g_u_orig_[k].dot(du_[k]);
        step_max = std::max(step_max, du_[k].cwiseAbs().maxCoeff());
      }
    }
    // Backtracking on the cost (Armijo); the Gauss-Newton step is a descent direction.
    bool accepted = false;
    double alpha = 1.0;
    for (int ls = 0; ls < 6 && !accepted; ++ls, alpha *= 0.5) {
      x_trial_[0] = x[0];
      for (int k = 1; k <= n_; ++k) {
        const TangentVector delta = alpha * dx_[k];
        manifold_->Plus(x[k].data(), delta.data(), x_trial_[k].data());
      }
      for (int k = 0; k < n_; ++k) u_trial_[k] = u[k] + alpha * du_[k];
      const double c = cost(x_trial_, u_trial_);
      if (c <= cost_ + 1e-4 * alpha * std::min(slope, 0.0)) {
        accepted = true;
        for (int k = 1; k <= n_; ++k) x[k] = x_trial_[k];
        for (int k = 0; k < n_; ++k) u[k] = u_trial_[k];
        result.final_cost = c;
      }
    }
    result.ok = true;
    if (!accepted || step_max < 1e-7 || cost_ - result.final_cost < 1e-10 * cost_) {
      result.converged = true;
      break;
    }
  }
  return result;
}

}  // namespace ferroclimb::mpc

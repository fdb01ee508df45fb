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

/// Writes the ambient state Jacobian `J` (rows × 25, row-major) as its tangent (rows × 24) into
/// columns [col, col + 24) of the row-major buffer `out` of width `width`.
template <int Rows>
void writeTangent(const Eigen::Matrix<double, Rows, kStateSize, Eigen::RowMajor>& J,
                  const StateVector& x, int col, int width, double* out) {
  const Eigen::Matrix<double, 4, 3> P = quaternionPlusJacobian(x.data() + kQuat);
  for (int r = 0; r < Rows; ++r) {
    double* o = out + r * width + col;
    const double* j = J.data() + r * kStateSize;
    o[0] = j[0];
    o[1] = j[1];
    o[2] = j[2];
    for (int t = 0; t < 3; ++t) {
      o[3 + t] = j[3] * P(0, t) + j[4] * P(1, t) + j[5] * P(2, t) + j[6] * P(3, t);
    }
    for (int t = 6; t < kStateTangentSize; ++t) o[t] = j[t + 1];
  }
}

/// Adds Jᵀ J and Jᵀ r of the row-major `rows` × `width` block `J` into G and g, row by row over
/// the non-zero entries only: the MPC's rows touch a handful of variables each (tracking rows
/// one, foot and torque rows nine, inactive barrier rows none), so this costs a few hundred
/// multiply-adds per block instead of the dense product's hundreds of thousands.
template <int N>
void accumulateSparse(const double* J, const double* r, int rows, int width,
                      Eigen::Matrix<double, N, N>& G, Eigen::Matrix<double, N, 1>& g) {
  int idx[N];
  double val[N];
  for (int row = 0; row < rows; ++row) {
    const double* j = J + row * width;
    int n = 0;
    for (int c = 0; c < width; ++c) {
      if (j[c] != 0.0) {
        idx[n] = c;
        val[n] = j[c];
        ++n;
      }
    }
    const double rr = r[row];
    for (int a = 0; a < n; ++a) {
      g[idx[a]] += val[a] * rr;
      for (int b = a; b < n; ++b) G(idx[a], idx[b]) += val[a] * val[b];
    }
  }
}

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
  l_uu_.assign(n_, Mat24::Zero());
  dyn_local_.assign(kDynamicsRows * kLocal, 0.0);
  stage_local_.assign(kKnotRows * kLocalStage, 0.0);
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
  constexpr int kX = 0, kU = kStateTangentSize, kX1 = kStateTangentSize + kInputSize;
  double total = 0.0;
  for (int k = 0; k <= n_; ++k) {
    s_xx_[k].setZero();
    s_xx1_[k].setZero();
    g_x_[k].setZero();
    g_x_orig_[k].setZero();
  }
  for (int k = 0; k < n_; ++k) {
    // Dynamics block (x_k, u_k, x_k+1) and stage block (x_k, u_k), in tangent coordinates over
    // the local variables [x_k, u_k, x_k+1].
    const double* pd[3] = {x[k].data(), u[k].data(), x[k + 1].data()};
    double* jd[3] = {jd_x_.data(), jd_u_.data(), jd_x1_.data()};
    if (!dynamics_[k]->Evaluate(pd, rd_.data(), jd)) return false;
    const double* pk[2] = {x[k].data(), u[k].data()};
    double* jk[2] = {jk_x_.data(), jk_u_.data()};
    if (!stage_[k]->Evaluate(pk, rk_.data(), jk)) return false;
    total += rd_.squaredNorm() + rk_.squaredNorm();
    writeTangent<kDynamicsRows>(jd_x_, x[k], kX, kLocal, dyn_local_.data());
    writeTangent<kDynamicsRows>(jd_x1_, x[k + 1], kX1, kLocal, dyn_local_.data());
    for (int r = 0; r < kDynamicsRows; ++r) {
      for (int c = 0; c < kInputSize; ++c) dyn_local_[r * kLocal + kU + c] = jd_u_(r, c);
    }
    writeTangent<kKnotRows>(jk_x_, x[k], kX, kLocalStage, stage_local_.data());
    for (int r = 0; r < kKnotRows; ++r) {
      for (int c = 0; c < kInputSize; ++c) stage_local_[r * kLocalStage + kU + c] = jk_u_(r, c);
    }
    gram_.setZero();
    grad_.setZero();
    accumulateSparse<kLocal>(dyn_local_.data(), rd_.data(), kDynamicsRows, kLocal, gram_, grad_);
    accumulateSparse<kLocal>(stage_local_.data(), rk_.data(), kKnotRows, kLocalStage, gram_, grad_);
    // Only the upper triangle was accumulated.
    gram_.triangularView<Eigen::StrictlyLower>() = gram_.transpose();

    Mat24 h_uu = gram_.block<kInputSize, kInputSize>(kU, kU);
    h_uu.diagonal().array() += damping_;
    const Mat24 h_ux = gram_.block<kInputSize, kStateTangentSize>(kU, kX);
    const Mat24 h_ux1 = gram_.block<kInputSize, kStateTangentSize>(kU, kX1);
    const InputVector g_u = grad_.segment<kInputSize>(kU);
    g_u_orig_[k] = g_u;
    s_xx_[k] += gram_.block<kStateTangentSize, kStateTangentSize>(kX, kX);
    s_xx_[k + 1] += gram_.block<kStateTangentSize, kStateTangentSize>(kX1, kX1);
    s_xx1_[k] += gram_.block<kStateTangentSize, kStateTangentSize>(kX, kX1);
    g_x_[k] += grad_.segment<kStateTangentSize>(kX);
    g_x_[k + 1] += grad_.segment<kStateTangentSize>(kX1);
    g_x_orig_[k] += grad_.segment<kStateTangentSize>(kX);
    g_x_orig_[k + 1] += grad_.segment<kStateTangentSize>(kX1);

    // Eliminate u_k (it couples only x_k and x_k+1) with Huu = L Lᵀ: W = L⁻¹ Hux, w = L⁻¹ g_u,
    // S −= Wᵀ W, g_x −= Wᵀ w.
    llt_.compute(h_uu);
    if (llt_.info() != Eigen::Success) return false;
    m_a_[k] = h_ux;
    m_b_[k] = h_ux1;
    m_[k] = g_u;
    llt_.matrixL().solveInPlace(m_a_[k]);
    llt_.matrixL().solveInPlace(m_b_[k]);
    llt_.matrixL().solveInPlace(m_[k]);
    l_uu_[k] = llt_.matrixL();
    s_xx_[k].noalias() -= m_a_[k].transpose() * m_a_[k];
    s_xx_[k + 1].noalias() -= m_b_[k].transpose() * m_b_[k];
    s_xx1_[k].noalias() -= m_a_[k].transpose() * m_b_[k];
    g_x_[k].noalias() -= m_a_[k].transpose() * m_[k];
    g_x_[k + 1].noalias() -= m_b_[k].transpose() * m_[k];
  }
  const double* pt[1] = {x[n_].data()};
  double* jt[1] = {jk_x_.data()};
  if (!terminal_->Evaluate(pt, rk_.data(), jt)) return false;
  writeTangent<kKnotRows>(jk_x_, x[n_], 0, kLocalStage, stage_local_.data());
  gram_.setZero();
  grad_.setZero();
  // The terminal block has no input: its columns [24, 48) stay zero.
  for (int r = 0; r < kKnotRows; ++r) {
    for (int c = 0; c < kInputSize; ++c) stage_local_[r * kLocalStage + kU + c] = 0.0;
  }
  accumulateSparse<kLocal>(stage_local_.data(), rk_.data(), kKnotRows, kLocalStage, gram_, grad_);
  gram_.triangularView<Eigen::StrictlyLower>() = gram_.transpose();
  s_xx_[n_] += gram_.block<kStateTangentSize, kStateTangentSize>(0, 0);
  g_x_[n_] += grad_.segment<kStateTangentSize>(0);
  g_x_orig_[n_] += grad_.segment<kStateTangentSize>(0);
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
    l_uu_[k].transpose().triangularView<Eigen::Upper>().solveInPlace(du_[k]);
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

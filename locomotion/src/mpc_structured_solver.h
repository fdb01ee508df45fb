#pragma once
// Gauss-Newton on the MPC's least-squares problem, exploiting its structure: every residual
// touches at most (x_k, u_k, x_k+1), so the normal equations are eliminated input by input (each
// u_k only couples x_k and x_k+1) and the remaining block-tridiagonal system over the states is
// factored by a block Cholesky sweep, a Riccati recursion in all but name. Residuals and
// Jacobians come from the Ceres cost functions, the step is applied through the state's Ceres
// manifold. Every buffer is sized at construction: an iteration does not allocate.

#include <ceres/cost_function.h>
#include <ceres/manifold.h>

#include <Eigen/Cholesky>

#include <chrono>
#include <vector>

#include "mpc_model.h"

namespace ferroclimb::mpc {

using StateVector = Eigen::Matrix<double, kStateSize, 1>;
using InputVector = Eigen::Matrix<double, kInputSize, 1>;
using TangentVector = Eigen::Matrix<double, kStateTangentSize, 1>;

struct StructuredResult {
  bool ok = false;  ///< a finite, factorisable problem
  bool converged = false;
  int iterations = 0;  ///< steps accepted or tried
  double initial_cost = 0.0;
  double final_cost = 0.0;
  bool late = false;  ///< stopped by the time limit
};

class StructuredSolver {
 public:
  /// `dynamics[k]` has parameters (x_k, u_k, x_k+1), `stage[k]` (x_k, u_k) for k < N,
  /// `terminal` (x_N). None is owned.
  StructuredSolver(std::vector<const ceres::CostFunction*> dynamics,
                   std::vector<const ceres::CostFunction*> stage,
                   const ceres::CostFunction* terminal, const ceres::Manifold* state_manifold,
                   double damping);

  /// Cost ½ Σ r² at (x, u); +inf if an evaluation fails or is not finite.
  double cost(const std::vector<StateVector>& x, const std::vector<InputVector>& u);

  /// Up to `max_iterations` Gauss-Newton steps with x[0] held fixed.
  StructuredResult solve(std::vector<StateVector>& x, std::vector<InputVector>& u,
                         int max_iterations, double time_limit_s,
                         std::chrono::steady_clock::time_point start);

 private:
  using Mat24 = Eigen::Matrix<double, kStateTangentSize, kStateTangentSize>;
  bool linearize(const std::vector<StateVector>& x, const std::vector<InputVector>& u);
  bool solveStep();

  int n_;  // intervals
  std::vector<const ceres::CostFunction*> dynamics_, stage_;
  const ceres::CostFunction* terminal_;
  const ceres::Manifold* manifold_;
  double damping_;
  double cost_ = 0.0;
  // Jacobian buffers (row-major ambient) and residuals.
  Eigen::Matrix<double, kDynamicsRows, kStateSize, Eigen::RowMajor> jd_x_, jd_x1_;
  Eigen::Matrix<double, kDynamicsRows, kInputSize, Eigen::RowMajor> jd_u_;
  Eigen::Matrix<double, kKnotRows, kStateSize, Eigen::RowMajor> jk_x_;
  Eigen::Matrix<double, kKnotRows, kInputSize, Eigen::RowMajor> jk_u_;
  Eigen::Matrix<double, kDynamicsRows, 1> rd_;
  Eigen::Matrix<double, kKnotRows, 1> rk_;
  // Normal equations, per knot.
  std::vector<Mat24> s_xx_, s_xx1_;  // state diagonal and (x_k, x_k+1) blocks
  std::vector<TangentVector> g_x_, g_x_orig_;
  // Local variables of one interval: [x_k, u_k, x_k+1] (tangent); the stage block uses the first
  // two.
  static constexpr int kLocal = kStateTangentSize + kInputSize + kStateTangentSize;
  static constexpr int kLocalStage = kStateTangentSize + kInputSize;
  std::vector<double> dyn_local_, stage_local_;  // row-major tangent Jacobians
  Eigen::Matrix<double, kLocal, kLocal> gram_;
  Eigen::Matrix<double, kLocal, 1> grad_;
  Eigen::LLT<Mat24> llt_;
  std::vector<Mat24> l_uu_;                // Cholesky factor of Huu
  std::vector<Mat24> m_a_, m_b_;           // L⁻¹ Hux_k, L⁻¹ Hux_k+1
  std::vector<InputVector> m_, g_u_orig_;  // L⁻¹ g_u
  std::vector<Mat24> y_mat_;
  std::vector<TangentVector> y_vec_;
  // Step and trial point.
  std::vector<TangentVector> dx_;
  std::vector<InputVector> du_;
  std::vector<StateVector> x_trial_;
  std::vector<InputVector> u_trial_;
  std::vector<double> residual_buffer_;
};

}  // namespace ferroclimb::mpc

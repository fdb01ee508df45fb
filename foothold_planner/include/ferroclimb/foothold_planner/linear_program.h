#pragma once
// A small dense linear-programming solver (two-phase primal simplex with Bland's rule) for the
// planner's static force problems: a dozen variables and a hundred constraints, solved thousands of
// times per plan, where a general solver's setup would cost more than the solve.

#include <Eigen/Core>
#include <limits>

namespace ferroclimb {

/// minimize cost·x subject to A_eq x = b_eq, A_le x <= b_le, lower <= x <= upper (entries may be
/// ±infinity).
struct LinearProgram {
  Eigen::VectorXd cost;
  Eigen::MatrixXd A_eq;
  Eigen::VectorXd b_eq;
  Eigen::MatrixXd A_le;
  Eigen::VectorXd b_le;
  Eigen::VectorXd lower;
  Eigen::VectorXd upper;

  /// An empty problem over n free variables with zero cost.
  explicit LinearProgram(int n = 0);
  int numVariables() const { return static_cast<int>(cost.size()); }
  /// Appends the row a·x <= b (or = b).
  void addLessEqual(const Eigen::RowVectorXd& a, double b);
  void addEqual(const Eigen::RowVectorXd& a, double b);
};

/// kNumericalFailure: the simplex ended with an answer that breaks the constraints by more than
/// round-off (1e-6 of the largest right-hand side); no answer is given.
enum class LpStatus { kOptimal, kInfeasible, kUnbounded, kIterationLimit, kNumericalFailure };

struct LpResult {
  LpStatus status = LpStatus::kInfeasible;
  Eigen::VectorXd x;
  double objective = std::numeric_limits<double>::quiet_NaN();
};

/// Solves `lp`. Deterministic; `tolerance` is the feasibility and optimality tolerance in the
/// problem's units.
LpResult solveLinearProgram(const LinearProgram& lp, double tolerance = 1e-9);

}  // namespace ferroclimb

#include "ferroclimb/foothold_planner/linear_program.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace ferroclimb {

LinearProgram::LinearProgram(int n)
    : cost(Eigen::VectorXd::Zero(n)),
      A_eq(0, n),
      b_eq(0),
      A_le(0, n),
      b_le(0),
      lower(Eigen::VectorXd::Constant(n, -std::numeric_limits<double>::infinity())),
      upper(Eigen::VectorXd::Constant(n, std::numeric_limits<double>::infinity())) {}

namespace {
void appendRow(Eigen::MatrixXd& A, Eigen::VectorXd& b, const Eigen::RowVectorXd& a, double v) {
  A.conservativeResize(A.rows() + 1, a.size());
  A.row(A.rows() - 1) = a;
  b.conservativeResize(b.size() + 1);
  b[b.size() - 1] = v;
}
}  // namespace

void LinearProgram::addLessEqual(const Eigen::RowVectorXd& a, double b) {
  appendRow(A_le, b_le, a, b);
}
void LinearProgram::addEqual(const Eigen::RowVectorXd& a, double b) { appendRow(A_eq, b_eq, a, b); }

namespace {

// Smallest pivot element: round-off leaves entries of 1e-12..1e-8 in columns that are zero in exact
// arithmetic (the force problems' equilibrium rows are dependent on flat ground), and pivoting on
// one of them blew the tableau up: an "optimal" answer that broke the equality constraints by 15 N.
constexpr double kPivotTolerance = 1e-7;

// Dense simplex tableau over columns y >= 0: rows are constraints, the last row the reduced costs,
// the last column the right-hand side.
class Tableau {
 public:
  Tableau(int rows, int cols) : T_(Eigen::MatrixXd::Zero(rows + 1, cols + 1)), basis_(rows, -1) {}
  Eigen::MatrixXd& T() { return T_; }
  std::vector<int>& basis() { return basis_; }
  int rows() const { return static_cast<int>(basis_.size()); }
  int cols() const { return static_cast<int>(T_.cols()) - 1; }

  void pivot(int r, int c) {
    T_.row(r) /= T_(r, c);
    for (int i = 0; i < T_.rows(); ++i) {
      if (i != r && T_(i, c) != 0.0) T_.row(i) -= T_(i, c) * T_.row(r);
    }
    basis_[r] = c;
  }

  /// Runs the simplex on the current objective row over columns [0, allowed_cols). Returns false
  /// when unbounded.
  LpStatus run(int allowed_cols, double tol, int max_iterations) {
    const int m = rows();
    const int rhs = cols();
    for (int it = 0; it < max_iterations; ++it) {
      int enter = -1;
      for (int j = 0; j < allowed_cols; ++j) {
        if (T_(m, j) < -tol) {
          enter = j;  // Bland: the first improving column
          break;
        }
      }
      if (enter < 0) return LpStatus::kOptimal;
      int leave = -1;
      double best = 0.0;
      for (int i = 0; i < m; ++i) {
        const double a = T_(i, enter);
        if (a > kPivotTolerance) {
          // Round-off leaves degenerate basics slightly negative; a negative ratio would step
          // backwards and make the basis infeasible.
          const double ratio = std::max(T_(i, rhs), 0.0) / a;
          if (leave < 0 || ratio < best - 1e-12 ||
              (std::abs(ratio - best) <= 1e-12 && basis_[i] < basis_[leave])) {
            leave = i;
            best = ratio;
          }
        }
      }
      if (leave < 0) return LpStatus::kUnbounded;
      pivot(leave, enter);
    }
    return LpStatus::kIterationLimit;
  }

 private:
  Eigen::MatrixXd T_;
  std::vector<int> basis_;
};

}  // namespace

LpResult solveLinearProgram(const LinearProgram& lp, double tol) {
  const int n = lp.numVariables();
  // Each variable x_j = offset_j + Σ sign·y (y >= 0): one column for a bounded-below or
  // bounded-above variable, two for a free one; a doubly bounded variable adds a row.
  struct Map {
    double offset = 0.0;
    int col = -1;
    double sign = 1.0;
    int col_neg = -1;
  };
  std::vector<Map> maps(n);
  int ncols = 0;
  std::vector<std::pair<int, double>> bound_rows;  // column, y upper bound
  for (int j = 0; j < n; ++j) {
    const double lo = lp.lower[j], hi = lp.upper[j];
    if (lo > hi) return {};
    if (std::isfinite(lo)) {
      maps[j] = {lo, ncols++, 1.0, -1};
      if (std::isfinite(hi)) bound_rows.push_back({maps[j].col, hi - lo});
    } else if (std::isfinite(hi)) {
      maps[j] = {hi, ncols++, -1.0, -1};
    } else {
      maps[j].col = ncols++;
      maps[j].col_neg = ncols++;
    }
  }
  const int n_eq = static_cast<int>(lp.A_eq.rows());
  const int n_le = static_cast<int>(lp.A_le.rows()) + static_cast<int>(bound_rows.size());
  const int m = n_eq + n_le;
  // Rows in y: coefficient matrix and right-hand side.
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(m, ncols);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(m);
  auto fill = [&](int r, const Eigen::RowVectorXd& a, double rhs) {
    double shift = 0.0;
    for (int j = 0; j < n; ++j) {
      if (a[j] == 0.0) continue;
      shift += a[j] * maps[j].offset;
      A(r, maps[j].col) += a[j] * maps[j].sign;
      if (maps[j].col_neg >= 0) A(r, maps[j].col_neg) -= a[j];
    }
    b[r] = rhs - shift;
  };
  for (int r = 0; r < n_eq; ++r) fill(r, lp.A_eq.row(r), lp.b_eq[r]);
  for (int r = 0; r < lp.A_le.rows(); ++r) fill(n_eq + r, lp.A_le.row(r), lp.b_le[r]);
  for (size_t k = 0; k < bound_rows.size(); ++k) {
    const int r = n_eq + static_cast<int>(lp.A_le.rows()) + static_cast<int>(k);
    A(r, bound_rows[k].first) = 1.0;
    b[r] = bound_rows[k].second;
  }
  // Columns: y, slacks of the <= rows, artificials of rows that have no feasible slack.
  const int slack0 = ncols;
  const int art0 = ncols + n_le;
  std::vector<int> art_rows;
  for (int r = 0; r < m; ++r) {
    if (r < n_eq || b[r] < 0.0) art_rows.push_back(r);
  }
  const int total = art0 + static_cast<int>(art_rows.size());
  Tableau tab(m, total);
  Eigen::MatrixXd& T = tab.T();
  for (int r = 0; r < m; ++r) {
    const double s = b[r] < 0.0 ? -1.0 : 1.0;
    T.row(r).head(ncols) = s * A.row(r);
    if (r >= n_eq) T(r, slack0 + (r - n_eq)) = s;
    T(r, total) = s * b[r];
  }
  int a = 0;
  std::vector<bool> has_art(m, false);
  for (int r : art_rows) {
    T(r, art0 + a) = 1.0;
    tab.basis()[r] = art0 + a;
    has_art[r] = true;
    ++a;
  }
  for (int r = n_eq; r < m; ++r) {
    if (!has_art[r]) tab.basis()[r] = slack0 + (r - n_eq);
  }
  const int max_it = 50 * (m + total) + 1000;
  // Phase 1: minimise the sum of artificials.
  if (!art_rows.empty()) {
    for (int r : art_rows) T.row(m) -= T.row(r);
    for (int c = art0; c < total; ++c) T(m, c) = 0.0;
    const LpStatus s1 = tab.run(total, tol, max_it);
    if (s1 == LpStatus::kIterationLimit) return {LpStatus::kIterationLimit, {}, {}};
    const double scale = 1.0 + b.cwiseAbs().maxCoeff();
    if (-T(m, total) > tol * 1e3 * scale) return {LpStatus::kInfeasible, {}, {}};
    // Drive zero-level artificials out of the basis on the row's largest entry; a row without
    // one is redundant and its artificial stays at zero.
    for (int r = 0; r < m; ++r) {
      if (tab.basis()[r] < art0) continue;
      int pivot_col = -1;
      double largest = kPivotTolerance;
      for (int c = 0; c < art0; ++c) {
        if (std::abs(T(r, c)) > largest) {
          largest = std::abs(T(r, c));
          pivot_col = c;
        }
      }
      if (pivot_col >= 0) tab.pivot(r, pivot_col);
    }
  }
  // Phase 2: the real objective over y and slacks.
  Eigen::VectorXd cy = Eigen::VectorXd::Zero(total);
  double c_offset = 0.0;
  for (int j = 0; j < n; ++j) {
    c_offset += lp.cost[j] * maps[j].offset;
    cy[maps[j].col] += lp.cost[j] * maps[j].sign;
    if (maps[j].col_neg >= 0) cy[maps[j].col_neg] -= lp.cost[j];
  }
  T.row(m).setZero();
  T.row(m).head(total) = cy.transpose();
  for (int r = 0; r < m; ++r) {
    const double cb = cy[tab.basis()[r]];
    if (cb != 0.0) T.row(m) -= cb * T.row(r);
  }
  const LpStatus s2 = tab.run(art0, tol, max_it);
  if (s2 != LpStatus::kOptimal) return {s2, {}, {}};
  Eigen::VectorXd y = Eigen::VectorXd::Zero(total);
  for (int r = 0; r < m; ++r) y[tab.basis()[r]] = T(r, total);
  LpResult result;
  result.status = LpStatus::kOptimal;
  result.x.resize(n);
  for (int j = 0; j < n; ++j) {
    double v = maps[j].offset + maps[j].sign * y[maps[j].col];
    if (maps[j].col_neg >= 0) v -= y[maps[j].col_neg];
    result.x[j] = v;
  }
  result.objective = lp.cost.dot(result.x);
  (void)c_offset;
  // The answer must satisfy the problem it claims to solve: a tableau damaged by round-off is a
  // failed solve, not an optimum.
  const double scale = 1.0 + b.cwiseAbs().maxCoeff();
  const double allowed = 1e-6 * scale;
  double violation = 0.0;
  if (lp.A_eq.rows() > 0) violation = (lp.A_eq * result.x - lp.b_eq).cwiseAbs().maxCoeff();
  if (lp.A_le.rows() > 0)
    violation = std::max(violation, (lp.A_le * result.x - lp.b_le).maxCoeff());
  for (int j = 0; j < n; ++j)
    violation = std::max({violation, lp.lower[j] - result.x[j], result.x[j] - lp.upper[j]});
  if (!(violation <= allowed)) return {LpStatus::kNumericalFailure, {}, {}};
  return result;
}

}  // namespace ferroclimb

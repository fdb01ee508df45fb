#include "ferroclimb/foothold_planner/linear_program.h"

#include <gtest/gtest.h>

namespace ferroclimb {
namespace {

TEST(LinearProgram, SolvesATextbookMaximisation) {
  // max 3x + 5y s.t. x <= 4, 2y <= 12, 3x + 2y <= 18, x, y >= 0: optimum (2, 6), value 36.
  LinearProgram lp(2);
  lp.cost << -3, -5;
  lp.lower.setZero();
  lp.addLessEqual(Eigen::RowVector2d(1, 0), 4);
  lp.addLessEqual(Eigen::RowVector2d(0, 2), 12);
  lp.addLessEqual(Eigen::RowVector2d(3, 2), 18);
  const LpResult r = solveLinearProgram(lp);
  ASSERT_EQ(r.status, LpStatus::kOptimal);
  EXPECT_NEAR(r.x[0], 2.0, 1e-9);
  EXPECT_NEAR(r.x[1], 6.0, 1e-9);
  EXPECT_NEAR(r.objective, -36.0, 1e-9);
}

TEST(LinearProgram, HandlesFreeVariablesEqualitiesAndNegativeRightHandSides) {
  // min x + y s.t. x - y = -3, x >= -5 (as a row), y <= 10, x, y free: x = -5, y = -2.
  LinearProgram lp(2);
  lp.cost << 1, 1;
  lp.addEqual(Eigen::RowVector2d(1, -1), -3);
  lp.addLessEqual(Eigen::RowVector2d(-1, 0), 5);
  lp.upper[1] = 10;
  const LpResult r = solveLinearProgram(lp);
  ASSERT_EQ(r.status, LpStatus::kOptimal);
  EXPECT_NEAR(r.x[0], -5.0, 1e-9);
  EXPECT_NEAR(r.x[1], -2.0, 1e-9);
}

TEST(LinearProgram, ReportsInfeasibleAndUnbounded) {
  LinearProgram infeasible(1);
  infeasible.addLessEqual(Eigen::RowVectorXd::Constant(1, 1.0), 1.0);
  infeasible.addLessEqual(Eigen::RowVectorXd::Constant(1, -1.0), -2.0);  // x >= 2
  EXPECT_EQ(solveLinearProgram(infeasible).status, LpStatus::kInfeasible);

  LinearProgram unbounded(1);
  unbounded.cost << -1.0;
  unbounded.lower << 0.0;
  EXPECT_EQ(solveLinearProgram(unbounded).status, LpStatus::kUnbounded);
}

TEST(LinearProgram, DoublyBoundedVariablesStayInTheirBox) {
  LinearProgram lp(2);
  lp.cost << -1, 1;
  lp.lower << -1, -2;
  lp.upper << 3, 4;
  const LpResult r = solveLinearProgram(lp);
  ASSERT_EQ(r.status, LpStatus::kOptimal);
  EXPECT_NEAR(r.x[0], 3.0, 1e-12);
  EXPECT_NEAR(r.x[1], -2.0, 1e-12);
}

}  // namespace
}  // namespace ferroclimb

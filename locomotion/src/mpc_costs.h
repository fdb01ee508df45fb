#pragma once
// Ceres cost functions of the MPC: the dynamics defect of one interval, the stage cost of one knot
// and the terminal cost, each either with hand-written Jacobians or by autodiff of the same
// templated residuals (mpc_model.h). They read their knot's data through a pointer, so the
// problem is built once and only the data changes between ticks.

#include <ceres/cost_function.h>

#include <memory>

#include "mpc_model.h"

namespace ferroclimb::mpc {

/// Parameters (x_k, u_k, x_k+1) → kDynamicsRows residuals.
std::unique_ptr<ceres::CostFunction> makeDynamicsCost(const ModelParams* model,
                                                      const KnotData* knot, bool analytic);
/// Parameters (x_k, u_k) → kKnotRows residuals.
std::unique_ptr<ceres::CostFunction> makeKnotCost(const ModelParams* model, const KnotData* knot,
                                                  bool analytic);
/// Parameter x_N → kKnotRows residuals (the input rows are zero).
std::unique_ptr<ceres::CostFunction> makeTerminalCost(const ModelParams* model,
                                                      const KnotData* knot, bool analytic);

/// EigenQuaternionManifold::PlusJacobian at q (x, y, z, w): 4 × 3, orthonormal columns. Analytic
/// Jacobians are written in the tangent and stored as J_tangent · Pᵀ, which Ceres maps back to
/// J_tangent exactly.
Eigen::Matrix<double, 4, 3> quaternionPlusJacobian(const double* q);

}  // namespace ferroclimb::mpc

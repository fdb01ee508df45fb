#pragma once
// Simple MPC references on one flat surface: holding a stance and one leg's step. They give the
// MPC a consistent target (body at the nominal height, feet on the nominal square, joints from
// IK) for tests, benchmarks and a safe hold; walking references come from the gait.

#include <Eigen/Geometry>
#include <array>
#include <vector>

#include "ferroclimb/core/legs.h"
#include "ferroclimb/core/robot_model.h"
#include "ferroclimb/locomotion/mpc_types.h"

namespace ferroclimb {

/// The robot's nominal stance on a plane: the body's z along the plane normal, its x along
/// `forward_world` (projected onto the plane), the base origin nominalHeight_m() above
/// `p_world_surface`.
struct MpcStance {
  Eigen::Vector3d p_world_base = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q_world_base = Eigen::Quaterniond::Identity();
  Eigen::Vector3d n_world = Eigen::Vector3d::UnitZ();
  std::array<Eigen::Vector3d, kNumLegs> p_world_foot{};  ///< magnet face centres
  double adhesion_N = 0.0;
  double friction_coefficient = 160.0 / 280.0;
};

/// Throws InputError if `n_world` and `forward_world` are parallel or zero.
MpcStance nominalStance(const RobotModel& robot, const Eigen::Vector3d& p_world_surface,
                        const Eigen::Vector3d& n_world, const Eigen::Vector3d& forward_world,
                        double adhesion_N);

/// One leg's swing within a stance: from its foothold to foothold + step_world, lifting
/// clearance_m along the normal; the foot touched down recently for touchdown_window_s after.
struct MpcStep {
  Leg leg = Leg::kLF;
  Eigen::Vector3d step_world = Eigen::Vector3d::Zero();
  double lift_off_s = 0.0;
  double touch_down_s = 0.5;
  double clearance_m = 0.05;
  double touchdown_window_s = 0.2;
};

/// Reference knots at `now_s + knot_times_s[k]`: the stance held, and, if `step` is given, its
/// swing (joint references from IK of the swing foot; a target IK cannot reach keeps the stance
/// joints).
std::vector<MpcKnot> stanceReference(const RobotModel& robot, const MpcStance& stance,
                                     const std::vector<double>& knot_times_s, double now_s,
                                     const MpcStep* step = nullptr);

/// Fills `out` (resized to knot_times_s.size() on first use only) like stanceReference.
void fillStanceReference(const RobotModel& robot, const MpcStance& stance,
                         const std::vector<double>& knot_times_s, double now_s, const MpcStep* step,
                         std::vector<MpcKnot>* out);

/// The reference's base pose, velocities and joints as a state.
MpcState referenceState(const MpcKnot& knot);

}  // namespace ferroclimb

#pragma once
// Static force feasibility of a stance: do contact forces exist at the supporting feet that hold
// the robot (plus payload) still, inside friction cones that include the magnets' adhesion, with
// every magnet's pull within its derated capacity and every joint torque within its limit?
//
// Model, per supporting foot i in its terrain frame (t1, t2, n = surface normal out of the steel):
//   f_i = F_t1 t1 + F_t2 t2 + F_z n   (force of the surface on the robot)
//   C_i = normal_hold_N × quality_i ÷ safety_factor   (derated adhesion; 0 on non-steel)
//   pull:     F_z >= -C_i                     (the magnet may be pulled by at most C_i)
//   press:    F_z >= P_i                      (a landed foot pressed while it magnetises; P_i = 0
//                                              otherwise)
//   friction: |F_t| <= μ (F_z + C_i)         (the interface is pressed by F_z plus the magnet)
//   torques:  |Jᵢᵀ (R_base_worldᵀ (-f_i))| <= τ_max   (the foot pushes -f_i on the surface)
//   equilibrium: Σ f_i + m g = 0,  Σ (p_i - c) × f_i = 0   (c = centre of mass of robot + payload)
// The friction cone is replaced by its inscribed octagonal pyramid, so a feasible answer is
// feasible for the true cone. Leg weight torques on the joints are neglected.
//
// Margins (both ≥ 0 exactly when the stance is feasible):
// - stability margin: the largest s (N) by which every support foot's derated capacity C_i could
//   fall (moving the apex of its cone with it) with equilibrium still possible, divided by the
//   total weight m|g|. Negative: |s| more newtons of adhesion per foot would be needed.
// - adhesion margin: 1 - max_i pull_i / C_i for the force distribution that minimises that
//   largest ratio (1 when no magnet is pulled). 0.6 means the worst magnet uses 40 % of its
//   derated capacity (20 % of its hold with safety factor 2).

#include <Eigen/Geometry>
#include <array>
#include <string>

#include "ferroclimb/core/legs.h"
#include "ferroclimb/core/robot_model.h"

namespace ferroclimb {

struct StaticStabilityConfig {
  double safety_factor = 2.0;  ///< on the magnets' normal hold
  double payload_kg = 0.0;
  Eigen::Vector3d payload_com_base = Eigen::Vector3d::Zero();
  /// Friction coefficient of the foot's ring; negative: RobotModel::stanceFrictionCoefficient()
  /// (the magnet's lateral/normal hold, or the pad's tipping limit r / L where that is lower).
  double friction_coefficient = -1.0;
  /// Fraction of each joint's peak torque the static stance may use.
  double torque_limit_fraction = 1.0;
  bool check_torques = true;
};

/// One foot of a stance: where it is, the surface under it, and how well it holds there.
struct FootContact {
  Eigen::Vector3d p_world = Eigen::Vector3d::Zero();  ///< magnet face centre
  Eigen::Vector3d n_world = Eigen::Vector3d::UnitZ();
  double quality = 1.0;  ///< adhesion factor 0..1 (0: not magnetic)
  /// The foot pushes at least this hard along n (a landed pad pressed while its magnet switches
  /// on: F_z >= min_push_N).
  double min_push_N = 0.0;
};

/// A foot that has just landed, as the controller keeps it until its magnet holds: no adhesion
/// (quality 0), pressed with MagnetParams::touchdown_press_N.
inline FootContact landedUnmagnetised(FootContact c, const MagnetParams& magnet) {
  c.quality = 0.0;
  c.min_push_N = magnet.touchdown_press_N;
  return c;
}

enum class StabilityFailure { kNone, kAdhesion, kTorque };

struct StaticStabilityResult {
  bool feasible = false;
  StabilityFailure failure = StabilityFailure::kAdhesion;
  double stability_margin = -1.0;  ///< see the header comment
  double adhesion_margin = -1.0;
  double margin_N = 0.0;  ///< s before normalising by the weight
  /// Force of the surface on the robot at each foot (zero for feet not in support) and joint
  /// torques, for the distribution that maximises the stability margin.
  std::array<Eigen::Vector3d, kNumLegs> f_world{};
  std::array<Eigen::Vector3d, kNumLegs> tau{};
  double max_pull_N = 0.0;
};

class StaticStabilityChecker {
 public:
  StaticStabilityChecker(const RobotModel& robot, const StaticStabilityConfig& config = {});

  const StaticStabilityConfig& config() const { return config_; }
  double mu() const { return mu_; }
  /// Derated adhesion capacity C of a foot on a surface of `quality`.
  double capacity_N(double quality) const;

  /// Evaluates the stance with body pose T_world_base, joint angles q (all four legs, for the mass
  /// distribution and the Jacobians), feet and the legs in `support`.
  StaticStabilityResult evaluate(const Eigen::Isometry3d& T_world_base,
                                 const std::array<Eigen::Vector3d, kNumLegs>& q,
                                 const std::array<FootContact, kNumLegs>& feet,
                                 const std::array<bool, kNumLegs>& support,
                                 const Eigen::Vector3d& gravity_world) const;

  /// Total mass (robot + payload) and centre of mass in the world frame for that pose.
  std::pair<double, Eigen::Vector3d> massAndCom_world(
      const Eigen::Isometry3d& T_world_base, const std::array<Eigen::Vector3d, kNumLegs>& q,
      const Eigen::Vector3d& n_base) const;

 private:
  const RobotModel* robot_;
  StaticStabilityConfig config_;
  double mu_;
};

std::string toString(StabilityFailure failure);

}  // namespace ferroclimb

#pragma once
// Kinematics of one insect-style 3-DOF leg: hip yaw (axis = base z), hip pitch and knee (parallel
// axes, horizontal in the leg's plane), then a passive 3-DOF ankle and a magnet-faced foot.
//
// Joint convention. q = (hip yaw, hip pitch, knee). At q = 0 the leg points straight out along the
// hip's zero-yaw direction, level with the base plane. Hip pitch and knee rotate about the leg
// plane's y axis (y = z_base × x_leg), so a positive angle turns the link downward. The insect
// posture lifts the femur (hip pitch < 0) and folds the tibia down (knee > 0): the knee sits above
// the hip.
//
// Positions are of the ankle centre unless a name says foot: the magnet face sits foot_length_m
// from the ankle centre along -n, where n is the surface normal (out of the steel), because the
// passive ankle aligns the foot with the surface.

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

namespace ferroclimb {

struct JointLimits {
  Eigen::Vector3d lower_rad = Eigen::Vector3d::Constant(-3.14);
  Eigen::Vector3d upper_rad = Eigen::Vector3d::Constant(3.14);
  Eigen::Vector3d max_speed_rad_s = Eigen::Vector3d::Constant(10.47);
  Eigen::Vector3d max_torque_Nm = Eigen::Vector3d::Constant(40.0);
};

/// Dimensions shared by the four identical legs.
struct LegGeometry {
  double coxa_length_m = 0.07;                          ///< hip yaw axis to hip pitch axis
  double femur_length_m = 0.20;                         ///< hip pitch to knee
  double tibia_length_m = 0.20;                         ///< knee to ankle centre
  double foot_length_m = 0.06;                          ///< ankle centre to magnet face
  double ankle_tilt_limit_rad = 0.7853981633974483;     ///< ±45° of the universal joint
  double ankle_bearing_limit_rad = 1.5707963267948966;  ///< ±90° of the bearing
  double ankle_centring_stiffness_Nm_per_rad = 0.5;  ///< springs that re-centre the foot in swing
  /// Largest ankle tilt a foot may land with. In swing the springs hold the foot along the tibia,
  /// so the pad meets the surface on an edge, tilted by the ankle tilt of the landing posture;
  /// the stance can press it flat only while the tilt stays below the pad's flip angle,
  /// atan(pad radius / foot length) (26.6° for the reference robot): beyond it pressing rolls the
  /// pad further. The planner and the checker plan every landing within this.
  double landing_tilt_limit_rad = 0.3490658503988659;  ///< 20°
  /// Joints are planned at least this far inside their limits: the MPC's joint-position barrier
  /// starts there (MpcBarriers::joint_position_margin_rad takes this value).
  double joint_limit_margin_rad = 0.05;
  /// Collision shapes, the same for the simulator and the planner: capsules along the femur
  /// (hip pitch to knee) and the tibia (knee to ankle), and spheres of the actuators at the hip
  /// pitch and knee joints.
  double femur_radius_m = 0.02;
  double tibia_radius_m = 0.015;
  double joint_actuator_radius_m = 0.037;
  /// The planner and the checker keep these shapes this much further from the structure than their
  /// radii (the simulator's shapes have the bare radii): a walk follows its plan to about a
  /// centimetre, and knee actuators planned a few millimetres clear touched.
  double collision_clearance_m = 0.0;
  JointLimits limits;
};

/// One collision shape of a leg: a capsule from a to b (a sphere when a == b) of this radius.
struct LegCollisionShape {
  Eigen::Vector3d a = Eigen::Vector3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  double radius_m = 0.0;
};

enum class IkStatus {
  kOk,           ///< a solution within the joint limits
  kUnreachable,  ///< no solution at all: too far, too close
  kOutOfLimits,  ///< solutions exist but every one violates a joint limit
  kSingular,     ///< target on the hip yaw axis: yaw undetermined
};
std::string toString(IkStatus status);

struct IkSolution {
  Eigen::Vector3d q = Eigen::Vector3d::Zero();
  bool knee_up = true;      ///< the insect branch
  bool reach_over = false;  ///< yaw turned by π, leg reaching back over the hip
  bool within_limits = false;
};

struct IkResult {
  IkStatus status = IkStatus::kUnreachable;
  Eigen::Vector3d q = Eigen::Vector3d::Zero();  ///< the chosen solution (valid when status == kOk)
  std::vector<IkSolution> solutions;  ///< every branch that reaches the target, in or out of limits
};

class LegKinematics {
 public:
  LegKinematics() = default;
  /// `p_base_hip`: hip yaw axis in the base frame (on the base plane); `zero_yaw_rad`: direction of
  /// the leg at q1 = 0.
  LegKinematics(const LegGeometry& geometry, const Eigen::Vector3d& p_base_hip,
                double zero_yaw_rad);

  const LegGeometry& geometry() const { return geometry_; }
  const Eigen::Vector3d& p_base_hip() const { return p_base_hip_; }
  double zeroYaw_rad() const { return zero_yaw_rad_; }

  /// Ankle centre in the base frame.
  Eigen::Vector3d ankle_base(const Eigen::Vector3d& q) const;
  /// Knee and hip pitch joint positions in the base frame (for drawing, collision and mass
  /// distribution).
  Eigen::Vector3d hipPitch_base(const Eigen::Vector3d& q) const;
  Eigen::Vector3d knee_base(const Eigen::Vector3d& q) const;
  /// Magnet face centre for a foot flat on a surface of normal n_base.
  Eigen::Vector3d foot_base(const Eigen::Vector3d& q, const Eigen::Vector3d& n_base) const;
  /// d ankle_base / d q.
  Eigen::Matrix3d jacobian(const Eigen::Vector3d& q) const;

  /// Every closed-form branch for an ankle target; chooses the insect posture (knee up, no
  /// reach-over) within limits, else any branch within limits. Never clamps: an out-of-limit or
  /// unreachable target is reported as such.
  IkResult inverse(const Eigen::Vector3d& p_base_ankle) const;
  /// IK for a foothold: the ankle sits foot_length_m above the contact point along the surface
  /// normal.
  IkResult inverseFoot(const Eigen::Vector3d& p_base_foot, const Eigen::Vector3d& n_base) const;
  /// The IK branch joint angles q lie on (IkSolution's knee_up and reach_over). A leg moving
  /// continuously keeps its branch unless it passes a singularity (fully stretched, or the ankle
  /// on the yaw axis): a swing lands on the branch it lifted off with.
  bool kneeUp(const Eigen::Vector3d& q) const;
  bool reachesOver(const Eigen::Vector3d& q) const;
  bool sameBranch(const Eigen::Vector3d& q, const IkSolution& s) const;
  /// inverse() restricted to the branch of q_branch: its q is that branch's solution (kOk within
  /// the joint limits, kOutOfLimits beyond them; kUnreachable where the branch has none).
  IkResult inverseOnBranch(const Eigen::Vector3d& p_base_ankle,
                           const Eigen::Vector3d& q_branch) const;
  /// The joints on the branch of q_branch (its knee side and reach-over) whose ankle comes
  /// nearest p_base_ankle with the knee bent by at least min_knee_bend_rad: the branch's exact IK
  /// where the target lies within that reach, else the knee at that bend with the leg pointed at
  /// the target (a stretched leg's knee may fall to either side; this one stays on its branch).
  /// Joint limits are not applied. On the yaw axis the yaw of q_branch is kept.
  Eigen::Vector3d reachOnBranch(const Eigen::Vector3d& p_base_ankle,
                                const Eigen::Vector3d& q_branch, double min_knee_bend_rad) const;

  bool withinLimits(const Eigen::Vector3d& q) const;
  /// Within the limits shrunk by joint_limit_margin_rad: what the planner plans with.
  bool withinPlanningLimits(const Eigen::Vector3d& q) const;
  /// The leg's collision shapes at joint angles q in the base frame: femur capsule, tibia
  /// capsule, hip pitch actuator, knee actuator.
  std::array<LegCollisionShape, 4> collisionShapes_base(const Eigen::Vector3d& q) const;
  /// Unit direction of the tibia (knee to ankle) in the base frame.
  Eigen::Vector3d tibiaDirection_base(const Eigen::Vector3d& q) const;
  /// Tilt of the passive ankle: angle between the tibia's axis and the foot's axis (-n) when the
  /// foot lies flat on a surface of normal n_base.
  double ankleTilt_rad(const Eigen::Vector3d& q, const Eigen::Vector3d& n_base) const;
  bool ankleTiltOk(const Eigen::Vector3d& q, const Eigen::Vector3d& n_base) const;
  /// Joint torques that produce the force f_base the foot exerts on the environment: τ = Jᵀ f.
  Eigen::Vector3d jointTorques(const Eigen::Vector3d& q, const Eigen::Vector3d& f_base) const;
  bool torquesWithinLimits(const Eigen::Vector3d& tau) const;

 private:
  LegGeometry geometry_;
  Eigen::Vector3d p_base_hip_ = Eigen::Vector3d::Zero();
  double zero_yaw_rad_ = 0.0;
};

}  // namespace ferroclimb

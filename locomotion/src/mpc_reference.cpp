#include "ferroclimb/locomotion/mpc_reference.h"

#include <algorithm>
#include <cmath>

#include "ferroclimb/core/errors.h"

namespace ferroclimb {

MpcStance nominalStance(const RobotModel& robot, const Eigen::Vector3d& p_world_surface,
                        const Eigen::Vector3d& n_world, const Eigen::Vector3d& forward_world,
                        double adhesion_N) {
  if (!(n_world.norm() > 1e-9)) throw InputError("nominalStance: the surface normal is zero");
  const Eigen::Vector3d z = n_world.normalized();
  const Eigen::Vector3d x_raw = forward_world - forward_world.dot(z) * z;
  if (!(x_raw.norm() > 1e-9)) {
    throw InputError("nominalStance: the forward direction is parallel to the surface normal");
  }
  Eigen::Matrix3d R;
  R.col(0) = x_raw.normalized();
  R.col(2) = z;
  R.col(1) = z.cross(R.col(0));
  MpcStance s;
  s.n_world = z;
  s.q_world_base = Eigen::Quaterniond(R).normalized();
  s.p_world_base = p_world_surface + robot.nominalHeight_m() * z;
  const auto feet = robot.nominalFeet_base();
  for (int i = 0; i < kNumLegs; ++i) s.p_world_foot[i] = s.p_world_base + R * feet[i];
  s.adhesion_N = adhesion_N;
  s.friction_coefficient = robot.stanceFrictionCoefficient();
  return s;
}

void fillStanceReference(const RobotModel& robot, const MpcStance& stance,
                         const std::vector<double>& knot_times_s, double now_s, const MpcStep* step,
                         std::vector<MpcKnot>* out) {
  if (out->size() != knot_times_s.size()) out->resize(knot_times_s.size());
  const Eigen::Matrix3d R = stance.q_world_base.toRotationMatrix();
  const auto q_nominal = robot.nominalJoints();
  for (size_t k = 0; k < knot_times_s.size(); ++k) {
    const double t = now_s + knot_times_s[k];
    MpcKnot& knot = (*out)[k];
    knot.p_world_base = stance.p_world_base;
    knot.q_world_base = stance.q_world_base;
    knot.v_world_base.setZero();
    knot.w_base.setZero();
    for (int i = 0; i < kNumLegs; ++i) {
      MpcLegReference& leg = knot.legs[i];
      leg.stance = true;
      leg.p_world_foot = stance.p_world_foot[i];
      leg.v_world_foot.setZero();
      leg.n_world = stance.n_world;
      leg.adhesion_N = stance.adhesion_N;
      leg.friction_coefficient = stance.friction_coefficient;
      leg.recent_touchdown = false;
      Eigen::Vector3d q = q_nominal[i];
      if (step != nullptr && index(step->leg) == i) {
        const double duration = step->touch_down_s - step->lift_off_s;
        if (t >= step->lift_off_s && t < step->touch_down_s && duration > 0.0) {
          // Lift and lower along the normal (half a sine), move across with a smooth profile.
          const double s = (t - step->lift_off_s) / duration;
          const double across = 0.5 - 0.5 * std::cos(M_PI * s);
          const double lift = step->clearance_m * std::sin(M_PI * s);
          const double d_across = 0.5 * M_PI * std::sin(M_PI * s) / duration;
          const double d_lift = step->clearance_m * M_PI * std::cos(M_PI * s) / duration;
          leg.stance = false;
          leg.p_world_foot =
              stance.p_world_foot[i] + across * step->step_world + lift * stance.n_world;
          leg.v_world_foot = d_across * step->step_world + d_lift * stance.n_world;
        } else if (t >= step->touch_down_s) {
          leg.p_world_foot = stance.p_world_foot[i] + step->step_world;
          leg.recent_touchdown = t < step->touch_down_s + step->touchdown_window_s;
        }
        const Eigen::Vector3d p_base_foot =
            R.transpose() * (leg.p_world_foot - stance.p_world_base);
        const IkResult ik =
            robot.leg(step->leg).inverseFoot(p_base_foot, R.transpose() * stance.n_world);
        if (ik.status == IkStatus::kOk) q = ik.q;
      }
      for (int j = 0; j < 3; ++j) knot.q_joints[3 * i + j] = q[j];
    }
  }
}

std::vector<MpcKnot> stanceReference(const RobotModel& robot, const MpcStance& stance,
                                     const std::vector<double>& knot_times_s, double now_s,
                                     const MpcStep* step) {
  std::vector<MpcKnot> out;
  fillStanceReference(robot, stance, knot_times_s, now_s, step, &out);
  return out;
}

MpcState referenceState(const MpcKnot& knot) {
  MpcState s;
  s.p_world_base = knot.p_world_base;
  s.q_world_base = knot.q_world_base;
  s.v_world_base = knot.v_world_base;
  s.w_base = knot.w_base;
  s.q_joints = knot.q_joints;
  return s;
}

}  // namespace ferroclimb

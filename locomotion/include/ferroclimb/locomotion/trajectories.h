#pragma once
// Reference trajectories of the crawl: the body's shift between two poses and a foot's swing from
// one foothold to the next, both smooth (minimum jerk in time: zero velocity and acceleration at
// both ends), with their velocities. Used by both controllers (MPC and the IK baseline).

#include <Eigen/Geometry>
#include <array>

#include "ferroclimb/core/swing_path.h"

namespace ferroclimb {

/// Minimum-jerk progress s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ on τ ∈ [0, 1] (clamped) and ds/dτ.
struct MinJerk {
  double s = 0.0;
  double ds_dtau = 0.0;
};
MinJerk minJerk(double tau);

/// Smooth trapezoidal progress on τ ∈ [0, 1] (clamped): the rate rises as a raised cosine over
/// the first `ramp` of the time, stays constant, and falls symmetrically over the last `ramp`
/// (ramp in (0, 0.5]). Rate and its derivative are zero at both ends, like minimum jerk, but the
/// rate peaks at 1 / (1 − ramp) of the mean instead of 1.875 (1.43 for ramp 0.3).
MinJerk smoothTrapezoid(double tau, double ramp);

/// A body pose and its twist, world frame.
struct BodyReference {
  Eigen::Isometry3d T_world_base = Eigen::Isometry3d::Identity();
  Eigen::Vector3d v_world_base = Eigen::Vector3d::Zero();
  Eigen::Vector3d w_world_base = Eigen::Vector3d::Zero();
};

/// Body shift from `from` to `to` over `duration_s`: position lerp, orientation slerp, both with
/// minimum-jerk timing. `t_s` is time since the start of the shift.
BodyReference bodyShift(const Eigen::Isometry3d& from, const Eigen::Isometry3d& to,
                        double duration_s, double t_s);

/// A point's position and velocity.
struct PointReference {
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  Eigen::Vector3d v = Eigen::Vector3d::Zero();
};

/// How a swing's path is timed.
enum class SwingTiming {
  /// Minimum-jerk timing of the Bézier parameter: slow at both ends, where the curve itself is
  /// slow too (the foot's speed peaks at about 2.8 × step ÷ duration). Walls and ceilings.
  kMinJerkParameter,
  /// The arc length timed by smoothTrapezoid (ramp 0.2): the foot's speed peaks at
  /// 1.25 × length ÷ duration, so fast ground steps stay within the motors' 100 rpm.
  kTrapezoidArcLength,
};

/// The swing of one ankle centre: it leaves `p_from` along `n_from` (the old surface's normal),
/// peaks about `clearance_m` off the surfaces and comes down onto `p_to` along `n_to`: a cubic
/// Bézier curve whose end tangents are the normals, timed as `timing` says. With an approach
/// (`approach_m` > 0), that timing takes the foot to rest `approach_m` of arc short of `p_to` in
/// `duration_s`, and the rest of the path follows in `approach_s` (minimum jerk in arc length):
/// the same path, slowly at its end. Then, with a roll set,
/// the pad that touched tilted at `p_to` is rolled flat onto its foothold (core/pad_landing.h): the
/// ankle turns about the pivot (minimum jerk in angle). Past the end (a late touchdown) the ankle
/// keeps descending along −n_to at `search_speed_m_s`, for at most `search_depth_m`.
class SwingTrajectory {
 public:
  SwingTrajectory() = default;
  SwingTrajectory(const Eigen::Vector3d& p_from, const Eigen::Vector3d& n_from,
                  const Eigen::Vector3d& p_to, const Eigen::Vector3d& n_to, double clearance_m,
                  double duration_s, SwingTiming timing = SwingTiming::kMinJerkParameter,
                  double approach_m = 0.0, double approach_s = 0.0);

  /// The roll after the curve: by `angle_rad` about the unit `axis` through `pivot`, over
  /// `duration_s`.
  void setRoll(const Eigen::Vector3d& pivot, const Eigen::Vector3d& axis, double angle_rad,
               double duration_s);

  /// `t_s` since lift-off; beyond duration_s() the touchdown search.
  PointReference at(double t_s, double search_speed_m_s = 0.05, double search_depth_m = 0.03) const;
  /// The curve's (with its approach) and the roll's time together.
  double duration_s() const { return duration_s_ + approach_s_ + roll_s_; }
  /// The curve's end, where the foot touches down: the roll's duration before duration_s().
  double touchdown_s() const { return duration_s_ + approach_s_; }
  /// How long the approach at the curve's end takes (0: none).
  double approach_s() const { return approach_s_; }
  double roll_s() const { return roll_s_; }
  const Eigen::Vector3d& target() const { return path_.controlPoints()[3]; }
  const Eigen::Vector3d& targetNormal() const { return n_to_; }
  /// Length of the swing's path (the Bézier curve), m.
  double length_m() const { return arc_m_[kArcSamples]; }

 private:
  static constexpr int kArcSamples = 48;
  static constexpr double kSwingRamp = 0.2;
  /// Curve parameter at arc length `l_m` (linear between the tabulated samples) and its
  /// derivative by arc length there.
  double parameterAt(double l_m, double* du_dl) const;
  /// The curve at arc length l_m, moving at dl_dt along it.
  PointReference onCurve(double l_m, double dl_dt) const;

  SwingPath path_;  ///< the curve (core/swing_path.h)
  /// Arc length from the start to parameter i / kArcSamples, by Simpson's rule per interval.
  std::array<double, kArcSamples + 1> arc_m_{};
  Eigen::Vector3d n_to_ = Eigen::Vector3d::UnitZ();
  double duration_s_ = 1.0;  ///< of the curve up to its approach
  double approach_m_ = 0.0;  ///< arc length of the approach, at most the curve's
  double approach_s_ = 0.0;
  SwingTiming timing_ = SwingTiming::kMinJerkParameter;
  Eigen::Vector3d roll_pivot_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d roll_axis_ = Eigen::Vector3d::UnitZ();
  double roll_angle_rad_ = 0.0;
  double roll_s_ = 0.0;
  /// Where the ankle stands when the roll is done (the curve's end without one).
  Eigen::Vector3d end_ = Eigen::Vector3d::Zero();
};

}  // namespace ferroclimb

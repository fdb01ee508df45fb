#pragma once
// First and second moments of a point set: enough to fit its least-squares plane in closed form and
// to merge sets by addition. Private to perception.

#include <Eigen/Eigenvalues>
#include <cmath>

namespace ferroclimb::perception_internal {

struct Moments {
  double n = 0.0;
  double sx = 0.0, sy = 0.0, sz = 0.0;
  double xx = 0.0, xy = 0.0, xz = 0.0, yy = 0.0, yz = 0.0, zz = 0.0;

  void add(double x, double y, double z) {
    n += 1.0;
    sx += x;
    sy += y;
    sz += z;
    xx += x * x;
    xy += x * y;
    xz += x * z;
    yy += y * y;
    yz += y * z;
    zz += z * z;
  }
  void add(const Moments& o) {
    n += o.n;
    sx += o.sx;
    sy += o.sy;
    sz += o.sz;
    xx += o.xx;
    xy += o.xy;
    xz += o.xz;
    yy += o.yy;
    yz += o.yz;
    zz += o.zz;
  }
  Eigen::Vector3d mean() const { return Eigen::Vector3d(sx, sy, sz) / n; }
};

/// The least-squares plane of a point set, with its normal facing the sensor at the origin.
struct PlaneFit {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  double d = 0.0;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  double rms = 0.0;  ///< RMS distance of the points to the plane
  /// √λ_mid: RMS extent of the points along the plane's narrower in-plane direction.
  double spread = 0.0;
  double n = 0.0;  ///< number of points

  /// Standard deviation (rad) of the fitted normal for depth noise σ: tilt over the narrower
  /// extent.
  double normalSigma(double sigma) const {
    return std::atan2(sigma, std::sqrt(n) * std::max(spread, 1e-6));
  }
};

inline PlaneFit fitPlane(const Moments& m) {
  PlaneFit fit;
  const double inv = 1.0 / m.n;
  const Eigen::Vector3d c = m.mean();
  Eigen::Matrix3d cov;
  cov(0, 0) = m.xx * inv - c.x() * c.x();
  cov(0, 1) = m.xy * inv - c.x() * c.y();
  cov(0, 2) = m.xz * inv - c.x() * c.z();
  cov(1, 1) = m.yy * inv - c.y() * c.y();
  cov(1, 2) = m.yz * inv - c.y() * c.z();
  cov(2, 2) = m.zz * inv - c.z() * c.z();
  cov(1, 0) = cov(0, 1);
  cov(2, 0) = cov(0, 2);
  cov(2, 1) = cov(1, 2);
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
  eig.computeDirect(cov);
  const Eigen::Vector3d lambda = eig.eigenvalues();  // ascending
  Eigen::Vector3d n = eig.eigenvectors().col(0).normalized();
  if (n.dot(c) > 0.0) n = -n;  // toward the sensor at the origin
  fit.normal = n;
  fit.centroid = c;
  fit.d = -n.dot(c);
  fit.rms = std::sqrt(std::max(0.0, lambda[0]));
  fit.spread = std::sqrt(std::max(0.0, lambda[1]));
  fit.n = m.n;
  return fit;
}

}  // namespace ferroclimb::perception_internal

#include "ferroclimb/foothold_planner/plan_image.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "ferroclimb/core/atomic_file.h"
#include "ferroclimb/core/errors.h"

namespace ferroclimb {
namespace {

const cv::Scalar kLegColour[kNumLegs] = {
    {40, 40, 220},
    {40, 170, 40},
    {220, 90, 30},
    {0, 150, 240}};  // BGR: LF red, RF green, LH blue, RH orange

cv::Scalar reasonColour(RejectReason r) {
  switch (r) {
    case RejectReason::kUnreachable:
      return {150, 150, 150};
    case RejectReason::kTilt:
      return {0, 200, 255};
    case RejectReason::kCollision:
      return {200, 0, 200};
    case RejectReason::kForce:
      return {0, 0, 255};
    case RejectReason::kNonSteel:
      return {30, 60, 120};
  }
  return {0, 0, 0};
}

}  // namespace

void writePlanImage(const std::string& path, const SurfaceMap& map, const PlanRequest& request,
                    const PlanResult& result, int width_px, int height_px) {
  const FootholdPlan& plan = result.plan;
  // Points of interest and the view.
  std::vector<Eigen::Vector3d> pts;
  Eigen::Vector3d n_sum = Eigen::Vector3d::Zero();
  for (const Foothold& f : request.start.feet) {
    pts.push_back(f.p_world);
    n_sum += f.n_world;
  }
  for (const PlanStep& s : plan.steps) {
    pts.push_back(s.to.p_world);
    n_sum += s.to.n_world;
  }
  for (const auto& T : result.body_path_world) pts.push_back(T.translation());
  pts.push_back(request.goal_position_world);
  n_sum += request.goal_normal_world;
  const Eigen::Vector3d view = n_sum.norm() > 1e-6 ? n_sum.normalized() : Eigen::Vector3d::UnitZ();
  Eigen::Vector3d up = request.goal_position_world - request.start.T_world_base.translation();
  up -= up.dot(view) * view;
  if (up.norm() < 1e-6)
    up = request.start.T_world_base.linear().col(0) -
         view.dot(request.start.T_world_base.linear().col(0)) * view;
  if (up.norm() < 1e-6) up = view.unitOrthogonal();
  up.normalize();
  const Eigen::Vector3d right = up.cross(view);

  Eigen::AlignedBox3d box;
  for (const auto& p : pts) box.extend(p);
  box.extend(box.min() - Eigen::Vector3d::Constant(0.4));
  box.extend(box.max() + Eigen::Vector3d::Constant(0.4));
  double umin = 1e9, umax = -1e9, vmin = 1e9, vmax = -1e9;
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3d p = box.corner(static_cast<Eigen::AlignedBox3d::CornerType>(c));
    umin = std::min(umin, p.dot(right));
    umax = std::max(umax, p.dot(right));
    vmin = std::min(vmin, p.dot(up));
    vmax = std::max(vmax, p.dot(up));
  }
  const int legend_w = 330;
  const int draw_w = width_px - legend_w;
  const double scale = std::min(draw_w / (umax - umin), height_px / (vmax - vmin));
  auto px = [&](const Eigen::Vector3d& p) {
    return cv::Point(static_cast<int>((p.dot(right) - umin) * scale),
                     static_cast<int>(height_px - (p.dot(up) - vmin) * scale));
  };
  cv::Mat img(height_px, width_px, CV_8UC3, cv::Scalar(255, 255, 255));

  // Surfaces, far first, shaded by how squarely they face the viewer.
  std::vector<SurfaceVoxel> voxels = map.surfaceVoxels(box);
  std::sort(voxels.begin(), voxels.end(), [&](const SurfaceVoxel& a, const SurfaceVoxel& b) {
    return a.center_world.dot(view) < b.center_world.dot(view);
  });
  const int vs = std::max(1, static_cast<int>(std::ceil(map.resolution() * scale)));
  for (const SurfaceVoxel& v : voxels) {
    if (v.hasNormal() && v.n_world.dot(view) <= 0.05) continue;  // seen from behind or edge-on
    const double shade = v.hasNormal() ? 0.55 + 0.45 * v.n_world.dot(view) : 0.6;
    const cv::Scalar c = v.quality >= 0.05 ? cv::Scalar(205 * shade, 225 * shade, 205 * shade)
                                           : cv::Scalar(150 * shade, 170 * shade, 235 * shade);
    const cv::Point p = px(v.surface_point_world);
    cv::rectangle(img, p - cv::Point(vs / 2, vs / 2), p + cv::Point(vs / 2, vs / 2), c, cv::FILLED);
  }
  for (const RejectedFoothold& r : result.rejected) {
    const cv::Point p = px(r.p_world);
    cv::line(img, p - cv::Point(2, 2), p + cv::Point(2, 2), reasonColour(r.reason), 1);
    cv::line(img, p - cv::Point(2, -2), p + cv::Point(2, -2), reasonColour(r.reason), 1);
  }
  // Support triangles of the swings.
  for (size_t k = 0; k < plan.steps.size() && k < plan.stances.size(); ++k) {
    std::vector<cv::Point> tri;
    for (int i = 0; i < kNumLegs; ++i) {
      if (kAllLegs[i] != plan.steps[k].leg) tri.push_back(px(plan.stances[k].feet[i].p_world));
    }
    cv::polylines(img, tri, true, cv::Scalar(170, 170, 120), 1, cv::LINE_AA);
  }
  // Body path and body positions at the steps.
  for (size_t i = 1; i < result.body_path_world.size(); ++i)
    cv::line(img, px(result.body_path_world[i - 1].translation()),
             px(result.body_path_world[i].translation()), cv::Scalar(140, 60, 20), 2, cv::LINE_AA);
  for (const PlanStep& s : plan.steps)
    cv::circle(img, px(s.T_world_base.translation()), 3, cv::Scalar(140, 60, 20), cv::FILLED);
  cv::drawMarker(img, px(request.goal_position_world), cv::Scalar(0, 0, 0), cv::MARKER_STAR, 18, 2);
  // Footholds.
  for (int i = 0; i < kNumLegs; ++i) {
    const cv::Point p = px(request.start.feet[i].p_world);
    cv::circle(img, p, 7, kLegColour[i], 2, cv::LINE_AA);
    cv::putText(img, "S", p + cv::Point(8, -6), cv::FONT_HERSHEY_SIMPLEX, 0.4, kLegColour[i], 1);
  }
  for (size_t k = 0; k < plan.steps.size(); ++k) {
    const PlanStep& s = plan.steps[k];
    const cv::Point p = px(s.to.p_world);
    cv::line(img, px(s.from.p_world), p, kLegColour[index(s.leg)], 1, cv::LINE_AA);
    cv::circle(img, p, 6, kLegColour[index(s.leg)], cv::FILLED, cv::LINE_AA);
    cv::putText(img, std::to_string(k + 1), p + cv::Point(7, 4), cv::FONT_HERSHEY_SIMPLEX, 0.45,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  // Legend.
  const int x0 = draw_w + 10;
  cv::rectangle(img, cv::Point(draw_w, 0), cv::Point(width_px, height_px),
                cv::Scalar(245, 245, 245), cv::FILLED);
  int y = 25;
  auto text = [&](const std::string& t, const cv::Scalar& c = cv::Scalar(0, 0, 0), double s = 0.5) {
    cv::putText(img, t, cv::Point(x0, y), cv::FONT_HERSHEY_SIMPLEX, s, c, 1, cv::LINE_AA);
    y += 22;
  };
  text("status: " + toString(result.status), cv::Scalar(0, 0, 0), 0.6);
  char buf[160];
  std::snprintf(buf, sizeof buf, "%zu steps, %.2f s", plan.steps.size(), result.planning_time_s);
  text(buf);
  std::snprintf(buf, sizeof buf, "min stability %.2f, adhesion %.2f", plan.minStabilityMargin(),
                plan.minAdhesionMargin());
  text(buf);
  y += 8;
  for (int i = 0; i < kNumLegs; ++i) {
    cv::circle(img, cv::Point(x0 + 6, y - 5), 6, kLegColour[i], cv::FILLED);
    cv::putText(img, "foothold of " + toString(kAllLegs[i]) + " (number = step)",
                cv::Point(x0 + 20, y), cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1);
    y += 22;
  }
  cv::circle(img, cv::Point(x0 + 6, y - 5), 6, cv::Scalar(80, 80, 80), 2);
  text("    S: start stance");
  cv::line(img, cv::Point(x0, y - 5), cv::Point(x0 + 14, y - 5), cv::Scalar(140, 60, 20), 2);
  text("    body path, body at each step");
  cv::line(img, cv::Point(x0, y - 5), cv::Point(x0 + 14, y - 5), cv::Scalar(170, 170, 120), 1);
  text("    support triangle of each swing");
  cv::drawMarker(img, cv::Point(x0 + 6, y - 5), cv::Scalar(0, 0, 0), cv::MARKER_STAR, 12, 2);
  text("    goal");
  y += 8;
  text("rejected footholds:");
  for (RejectReason r : {RejectReason::kUnreachable, RejectReason::kTilt, RejectReason::kCollision,
                         RejectReason::kForce, RejectReason::kNonSteel}) {
    cv::drawMarker(img, cv::Point(x0 + 6, y - 5), reasonColour(r), cv::MARKER_TILTED_CROSS, 8, 2);
    text("    " + toString(r), reasonColour(r));
  }
  y += 8;
  cv::rectangle(img, cv::Point(x0, y - 12), cv::Point(x0 + 12, y), cv::Scalar(190, 215, 190),
                cv::FILLED);
  text("    adhesive surface (shade: facing)");
  cv::rectangle(img, cv::Point(x0, y - 12), cv::Point(x0 + 12, y), cv::Scalar(140, 160, 225),
                cv::FILLED);
  text("    non-magnetic surface");
  writeFileAtomically(path, [&](const std::string& tmp) {
    return cv::imwrite(tmp, img, {cv::IMWRITE_PNG_COMPRESSION, 3}) ||
           (throw RunError(path + ": cannot write the PNG"), false);
  });
}

}  // namespace ferroclimb

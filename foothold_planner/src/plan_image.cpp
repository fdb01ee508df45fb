#include "ferroclimb/foothold_planner/plan_image.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "ferroclimb/core/atomic_file.h"
#include "ferroclimb/core/errors.h"

namespace ferroclimb {
namespace {

namespace fs = std::filesystem;

cv::Scalar bgr(const std::array<uint8_t, 3>& rgb) { return cv::Scalar(rgb[2], rgb[1], rgb[0]); }
cv::Scalar legColour(Leg leg) { return bgr(planLegColourRgb(leg)); }
cv::Scalar reasonColour(RejectReason r) { return bgr(planRejectColourRgb(r)); }

const cv::Scalar kBodyColour(140, 60, 20);
const cv::Scalar kTriangleColour(150, 150, 90);
const cv::Scalar kConcaveColour(200, 110, 0);
const cv::Scalar kConvexColour(30, 100, 170);
const cv::Scalar kBlack(0, 0, 0);

void dashedLine(cv::Mat& img, cv::Point2d a, cv::Point2d b, const cv::Scalar& c, int thickness) {
  const double len = std::hypot(b.x - a.x, b.y - a.y);
  const int n = std::max(1, static_cast<int>(len / 8.0));
  for (int i = 0; i < n; i += 2) {
    const double t0 = double(i) / n, t1 = std::min(1.0, double(i + 1) / n);
    cv::line(img, a + (b - a) * t0, a + (b - a) * t1, c, thickness, cv::LINE_AA);
  }
}

void writePng(const std::string& path, const cv::Mat& img) {
  writeFileAtomically(path, [&](const std::string& tmp) {
    return cv::imwrite(tmp, img, {cv::IMWRITE_PNG_COMPRESSION, 3}) ||
           (throw RunError(path + ": cannot write the PNG"), false);
  });
}

/// Draws the pictures of one plan: the background (faces, folds, labels, scale) once, the plan
/// or one step on a copy.
class NetPainter {
 public:
  NetPainter(const SurfaceMap& map, const PlanRequest& request, const PlanResult& result,
             int width_px, int height_px)
      : map_(map),
        request_(request),
        result_(result),
        net_(map, request, result),
        frame_(net_, request, result, width_px, height_px) {
    drawBackground();
  }

  cv::Mat wholePlan() const {
    cv::Mat img = background_.clone();
    const FootholdPlan& plan = result_.plan;
    for (const RejectedFoothold& r : result_.rejected) rejectMarker(img, r);
    for (size_t k = 0; k < plan.steps.size() && k < plan.stances.size(); ++k)
      supportTriangle(img, plan.stances[k], plan.steps[k].leg, false);
    bodyPath(img, 2);
    for (const PlanStep& s : plan.steps) {
      const Eigen::Vector3d z = s.T_world_base.linear().col(2);
      cv::circle(img, px(net_.toNet(s.T_world_base.translation(), &z)), 3, kBodyColour, cv::FILLED);
    }
    goal(img);
    startFeet(img);
    for (size_t k = 0; k < plan.steps.size(); ++k) foothold(img, plan.steps[k], int(k) + 1, true);
    legend(img, statusLines(), false);
    return img;
  }

  cv::Mat step(size_t k) const {
    cv::Mat img = background_.clone();
    const FootholdPlan& plan = result_.plan;
    const PlanStep& s = plan.steps[k];
    for (const RejectedFoothold& r : result_.rejected)
      if (r.step == static_cast<int>(k)) rejectMarker(img, r);
    bodyPath(img, 1);
    // The footholds placed so far, small; the stance before the swing, large.
    for (size_t j = 0; j < k; ++j)
      cv::circle(img, px(net_.toNet(plan.steps[j].to)), 3, legColour(plan.steps[j].leg), cv::FILLED,
                 cv::LINE_AA);
    if (k < plan.stances.size()) {
      supportTriangle(img, plan.stances[k], s.leg, true);
      for (int i = 0; i < kNumLegs; ++i) {
        const cv::Point p = px(net_.toNet(plan.stances[k].feet[i]));
        cv::circle(img, p, 7, legColour(kAllLegs[i]), kAllLegs[i] == s.leg ? 1 : 3, cv::LINE_AA);
      }
    }
    const Eigen::Vector3d z = s.T_world_base.linear().col(2);
    cv::drawMarker(img, px(net_.toNet(s.T_world_base.translation(), &z)), kBodyColour,
                   cv::MARKER_SQUARE, 14, 2);
    cv::arrowedLine(img, px(net_.toNet(s.from)), px(net_.toNet(s.to)), legColour(s.leg), 2,
                    cv::LINE_AA, 0, 0.15);
    foothold(img, s, int(k) + 1, true);
    goal(img);
    std::vector<std::string> lines = statusLines();
    char buf[200];
    std::snprintf(buf, sizeof buf, "step %zu of %zu: %s swings", k + 1, plan.steps.size(),
                  toString(s.leg).c_str());
    lines.insert(lines.begin(), buf);
    std::snprintf(buf, sizeof buf, "stability %.2f, adhesion %.2f, tilt %.0f deg",
                  s.stability_margin, s.adhesion_margin, s.tilt_margin_rad * 180.0 / M_PI);
    lines.insert(lines.begin() + 1, buf);
    int rejected = 0;
    for (const RejectedFoothold& r : result_.rejected) rejected += r.step == static_cast<int>(k);
    lines.insert(lines.begin() + 2, std::to_string(rejected) + " candidates rejected at this step");
    legend(img, lines, true);
    return img;
  }

  const PlanNet& net() const { return net_; }

 private:
  cv::Point px(const Eigen::Vector2d& p_net) const {
    const Eigen::Vector2d p = frame_.pixel(p_net);
    return cv::Point(static_cast<int>(std::lround(p.x())), static_cast<int>(std::lround(p.y())));
  }

  void drawBackground() {
    background_ = cv::Mat(frame_.height(), frame_.width(), CV_8UC3, cv::Scalar(255, 255, 255));
    cv::Mat& img = background_;
    const double res = map_.resolution();
    const int half = std::max(1, static_cast<int>(std::ceil(0.5 * res * frame_.pixelsPerMetre())));
    // (squares of 2·half + 1 pixels overlap a little: no gaps between voxels)
    const int draw_w = frame_.width() - PlanImageFrame::kLegendWidth_px;
    std::vector<SurfaceVoxel> voxels = map_.allSurfaceVoxels();
    // The orthographic fallback draws far voxels first and skips the ones seen from behind.
    const Eigen::Vector3d view = net_.right().cross(net_.up());
    if (!net_.unfolded()) {
      std::sort(voxels.begin(), voxels.end(), [&](const SurfaceVoxel& a, const SurfaceVoxel& b) {
        return a.center_world.dot(view) < b.center_world.dot(view);
      });
    }
    for (const SurfaceVoxel& v : voxels) {
      Eigen::Vector2d q;
      double shade = 1.0;
      if (net_.unfolded()) {
        int id = map_.resolvePlaneId(v.plane_id);
        const NetFace* f = net_.face(id);
        if (!f) {
          // Voxels of planes outside the net (or of none) join a face they lie on.
          id = net_.nearestFace(v.surface_point_world, v.hasNormal() ? &v.n_world : nullptr);
          f = net_.face(id);
          if (!f || net_.distanceToFace(v.surface_point_world, id) > 1.5 * res) continue;
          if (v.hasNormal() && v.n_world.dot(f->n_world) < 0.8) continue;
        }
        q = *net_.toNet(v.center_world, id);  // centres keep the voxel grid regular
        shade = (f - &net_.faces().front()) % 2 == 0 ? 1.0 : 0.9;
      } else {
        if (v.hasNormal() && v.n_world.dot(view) <= 0.05) continue;
        q = net_.toNet(v.surface_point_world);
        shade = v.hasNormal() ? 0.55 + 0.45 * v.n_world.dot(view) : 0.6;
      }
      const cv::Point p = px(q);
      if (p.x < -half || p.x >= draw_w + half || p.y < -half || p.y >= frame_.height() + half)
        continue;
      const cv::Scalar c = v.quality >= 0.05 ? cv::Scalar(200 * shade, 225 * shade, 200 * shade)
                                             : cv::Scalar(150 * shade, 170 * shade, 235 * shade);
      cv::rectangle(img, p - cv::Point(half, half), p + cv::Point(half, half), c, cv::FILLED);
    }
    // Fold lines and face labels.
    for (const NetFace& f : net_.faces()) {
      if (f.parent_plane_id < 0 || !(f.line_t1 > f.line_t0)) continue;
      const Eigen::Vector3d a = f.line_point_world + f.line_t0 * f.line_dir_world;
      const Eigen::Vector3d b = f.line_point_world + f.line_t1 * f.line_dir_world;
      const cv::Point pa = px(*net_.toNet(a, f.plane_id)), pb = px(*net_.toNet(b, f.plane_id));
      dashedLine(img, pa, pb, f.convex ? kConvexColour : kConcaveColour, 2);
    }
    for (const NetFace& f : net_.faces()) {
      if (f.outlines_world.empty() || f.outlines_world.front().empty()) continue;
      // Label at the outline's mean, kept inside the drawing (faces can be larger than it).
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      for (const auto& q : f.outlines_world.front()) mean += q;
      mean /= double(f.outlines_world.front().size());
      cv::Point p = px(*net_.toNet(mean, f.plane_id));
      p.x = std::clamp(p.x, 10, draw_w - 120);
      p.y = std::clamp(p.y, 60, frame_.height() - 40);
      cv::putText(img, "plane " + std::to_string(f.plane_id) + (f.convex ? " (convex)" : ""), p,
                  cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(90, 90, 90), 1, cv::LINE_AA);
    }
    // Title and scale bar.
    std::string title;
    if (net_.unfolded()) {
      title = "unfolded net of " + std::to_string(net_.faces().size()) + " surface" +
              (net_.faces().size() == 1 ? "" : "s") + " (map planes";
      for (const NetFace& f : net_.faces()) title += " " + std::to_string(f.plane_id);
      title += ")";
    } else {
      title = "orthographic view, not unfolded: " + net_.fallbackReason();
    }
    cv::putText(img, title, cv::Point(10, 24), cv::FONT_HERSHEY_SIMPLEX, 0.6, kBlack, 1,
                cv::LINE_AA);
    const double target_m = 150.0 / frame_.pixelsPerMetre();
    double bar_m = 0.01;
    for (double c : {0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0})
      if (c <= target_m) bar_m = c;
    const int bar_px = static_cast<int>(std::lround(bar_m * frame_.pixelsPerMetre()));
    const cv::Point b0(20, frame_.height() - 25), b1(20 + bar_px, frame_.height() - 25);
    cv::rectangle(img, b0 - cv::Point(0, 6), b1, kBlack, cv::FILLED);
    char buf[64];
    std::snprintf(buf, sizeof buf, bar_m < 1.0 ? "%.0f cm" : "%.0f m",
                  bar_m < 1.0 ? bar_m * 100.0 : bar_m);
    cv::putText(img, buf, b1 + cv::Point(8, 0), cv::FONT_HERSHEY_SIMPLEX, 0.5, kBlack, 1,
                cv::LINE_AA);
  }

  void rejectMarker(cv::Mat& img, const RejectedFoothold& r) const {
    Eigen::Vector2d q;
    const auto v = map_.surfaceAt(r.p_world);
    if (v && net_.face(map_.resolvePlaneId(v->plane_id)))
      q = *net_.toNet(r.p_world, v->plane_id);
    else
      q = net_.toNet(r.p_world, v && v->hasNormal() ? &v->n_world : nullptr);
    const cv::Point p = px(q);
    cv::line(img, p - cv::Point(2, 2), p + cv::Point(2, 2), reasonColour(r.reason), 1);
    cv::line(img, p - cv::Point(2, -2), p + cv::Point(2, -2), reasonColour(r.reason), 1);
  }

  void supportTriangle(cv::Mat& img, const PlanStance& stance, Leg swing, bool fill) const {
    std::vector<cv::Point> tri;
    for (int i = 0; i < kNumLegs; ++i)
      if (kAllLegs[i] != swing) tri.push_back(px(net_.toNet(stance.feet[i])));
    if (fill) {
      cv::Mat overlay = img.clone();
      cv::fillConvexPoly(overlay, tri, cv::Scalar(210, 210, 150), cv::LINE_AA);
      cv::addWeighted(overlay, 0.45, img, 0.55, 0.0, img);
    }
    cv::polylines(img, tri, true, kTriangleColour, fill ? 2 : 1, cv::LINE_AA);
  }

  void bodyPath(cv::Mat& img, int thickness) const {
    const auto& path = result_.body_path_world;
    for (size_t i = 1; i < path.size(); ++i) {
      const Eigen::Vector3d z0 = path[i - 1].linear().col(2), z1 = path[i].linear().col(2);
      cv::line(img, px(net_.toNet(path[i - 1].translation(), &z0)),
               px(net_.toNet(path[i].translation(), &z1)), kBodyColour, thickness, cv::LINE_AA);
    }
  }

  void goal(cv::Mat& img) const {
    cv::drawMarker(img, px(net_.toNet(request_.goal_position_world, &request_.goal_normal_world)),
                   kBlack, cv::MARKER_STAR, 18, 2);
  }

  void startFeet(cv::Mat& img) const {
    for (int i = 0; i < kNumLegs; ++i) {
      const cv::Point p = px(net_.toNet(request_.start.feet[i]));
      cv::circle(img, p, 7, legColour(kAllLegs[i]), 2, cv::LINE_AA);
      cv::putText(img, "S", p + cv::Point(8, -6), cv::FONT_HERSHEY_SIMPLEX, 0.4,
                  legColour(kAllLegs[i]), 1);
    }
  }

  void foothold(cv::Mat& img, const PlanStep& s, int number, bool with_number) const {
    const cv::Point p = px(net_.toNet(s.to));
    cv::line(img, px(net_.toNet(s.from)), p, legColour(s.leg), 1, cv::LINE_AA);
    cv::circle(img, p, 6, legColour(s.leg), cv::FILLED, cv::LINE_AA);
    if (with_number)
      cv::putText(img, std::to_string(number), p + cv::Point(7, 4), cv::FONT_HERSHEY_SIMPLEX, 0.45,
                  kBlack, 1, cv::LINE_AA);
  }

  std::vector<std::string> statusLines() const {
    std::vector<std::string> lines;
    lines.push_back("status: " + toString(result_.status));
    char buf[160];
    std::snprintf(buf, sizeof buf, "%zu steps, %.2f s", result_.plan.steps.size(),
                  result_.planning_time_s);
    lines.push_back(buf);
    std::snprintf(buf, sizeof buf, "min stability %.2f, adhesion %.2f",
                  result_.plan.minStabilityMargin(), result_.plan.minAdhesionMargin());
    lines.push_back(buf);
    return lines;
  }

  void legend(cv::Mat& img, const std::vector<std::string>& head, bool step_view) const {
    const int draw_w = frame_.width() - PlanImageFrame::kLegendWidth_px;
    const int x0 = draw_w + 10;
    cv::rectangle(img, cv::Point(draw_w, 0), cv::Point(frame_.width(), frame_.height()),
                  cv::Scalar(245, 245, 245), cv::FILLED);
    int y = 25;
    auto text = [&](const std::string& t, const cv::Scalar& c = kBlack, double s = 0.45) {
      cv::putText(img, t, cv::Point(x0, y), cv::FONT_HERSHEY_SIMPLEX, s, c, 1, cv::LINE_AA);
      y += 21;
    };
    for (size_t i = 0; i < head.size(); ++i) text(head[i], kBlack, i == 0 ? 0.55 : 0.45);
    y += 6;
    for (int i = 0; i < kNumLegs; ++i) {
      cv::circle(img, cv::Point(x0 + 6, y - 5), 6, legColour(kAllLegs[i]), cv::FILLED);
      text("    foothold of " + toString(kAllLegs[i]) + " (number = step)");
    }
    cv::circle(img, cv::Point(x0 + 6, y - 5), 6, cv::Scalar(80, 80, 80), 2);
    text(step_view ? "    stance before the swing" : "    S: start stance");
    if (step_view) {
      cv::arrowedLine(img, cv::Point(x0, y - 5), cv::Point(x0 + 16, y - 5), cv::Scalar(80, 80, 80),
                      2);
      text("    swing: from -> to");
      cv::drawMarker(img, cv::Point(x0 + 6, y - 5), kBodyColour, cv::MARKER_SQUARE, 10, 2);
      text("    body during the swing");
    }
    cv::line(img, cv::Point(x0, y - 5), cv::Point(x0 + 14, y - 5), kBodyColour, 2);
    text("    body path (projected into the net)");
    cv::line(img, cv::Point(x0, y - 5), cv::Point(x0 + 14, y - 5), kTriangleColour, 2);
    text(step_view ? "    support triangle of this swing" : "    support triangle of each swing");
    cv::drawMarker(img, cv::Point(x0 + 6, y - 5), kBlack, cv::MARKER_STAR, 12, 2);
    text("    goal");
    dashedLine(img, cv::Point(x0, y - 5), cv::Point(x0 + 16, y - 5), kConcaveColour, 2);
    text("    fold line, concave corner");
    dashedLine(img, cv::Point(x0, y - 5), cv::Point(x0 + 16, y - 5), kConvexColour, 2);
    text("    fold line, convex corner");
    y += 6;
    text(step_view ? "rejected footholds of this step:" : "rejected footholds:");
    for (RejectReason r :
         {RejectReason::kUnreachable, RejectReason::kTilt, RejectReason::kCollision,
          RejectReason::kForce, RejectReason::kNonSteel, RejectReason::kPadSupport}) {
      cv::drawMarker(img, cv::Point(x0 + 6, y - 5), reasonColour(r), cv::MARKER_TILTED_CROSS, 8, 2);
      text("    " + toString(r), reasonColour(r));
    }
    y += 6;
    cv::rectangle(img, cv::Point(x0, y - 12), cv::Point(x0 + 12, y), cv::Scalar(200, 225, 200),
                  cv::FILLED);
    text("    adhesive surface (map voxels)");
    cv::rectangle(img, cv::Point(x0, y - 12), cv::Point(x0 + 12, y), cv::Scalar(150, 170, 235),
                  cv::FILLED);
    text("    non-magnetic surface");
    text(net_.unfolded() ? "faces alternate in shade; each is"
                         : "shade: how squarely a voxel faces");
    text(net_.unfolded() ? "drawn flat in its own frame" : "the viewer");
  }

  const SurfaceMap& map_;
  const PlanRequest& request_;
  const PlanResult& result_;
  PlanNet net_;
  PlanImageFrame frame_;
  cv::Mat background_;
};

}  // namespace

PlanImageFrame::PlanImageFrame(const PlanNet& net, const PlanRequest& request,
                               const PlanResult& result, int width_px, int height_px)
    : width_(width_px), height_(height_px) {
  if (width_px <= kLegendWidth_px + 100 || height_px < 200)
    throw InputError("plan image: " + std::to_string(width_px) + " x " + std::to_string(height_px) +
                     " px is too small");
  Eigen::AlignedBox2d box;
  for (const Foothold& f : request.start.feet) box.extend(net.toNet(f));
  for (const PlanStep& s : result.plan.steps) box.extend(net.toNet(s.to));
  for (const auto& T : result.body_path_world) {
    const Eigen::Vector3d z = T.linear().col(2);
    box.extend(net.toNet(T.translation(), &z));
  }
  box.extend(net.toNet(request.goal_position_world, &request.goal_normal_world));
  const double margin = 0.35;
  box.extend(box.min() - Eigen::Vector2d::Constant(margin));
  box.extend(box.max() + Eigen::Vector2d::Constant(margin));
  const int draw_w = width_px - kLegendWidth_px;
  scale_ = std::min(draw_w / box.sizes().x(), (height_px - 60) / box.sizes().y());
  centre_net_ = box.center();
}

Eigen::Vector2d PlanImageFrame::pixel(const Eigen::Vector2d& p_net) const {
  const int draw_w = width_ - kLegendWidth_px;
  return {0.5 * draw_w + (p_net.x() - centre_net_.x()) * scale_,
          0.5 * (height_ + 20) - (p_net.y() - centre_net_.y()) * scale_};
}

std::array<uint8_t, 3> planLegColourRgb(Leg leg) {
  switch (leg) {
    case Leg::kLF:
      return {220, 40, 40};
    case Leg::kRF:
      return {40, 170, 40};
    case Leg::kLH:
      return {30, 90, 220};
    case Leg::kRH:
      return {240, 150, 0};
  }
  return {0, 0, 0};
}

std::array<uint8_t, 3> planRejectColourRgb(RejectReason r) {
  switch (r) {
    case RejectReason::kUnreachable:
      return {150, 150, 150};
    case RejectReason::kTilt:
      return {255, 200, 0};
    case RejectReason::kCollision:
      return {200, 0, 200};
    case RejectReason::kForce:
      return {255, 0, 0};
    case RejectReason::kNonSteel:
      return {120, 60, 30};
    case RejectReason::kPadSupport:
      return {0, 160, 255};
  }
  return {0, 0, 0};
}

namespace {
PlanPicture toPicture(const cv::Mat& bgr_img) {
  PlanPicture p;
  p.width_px = bgr_img.cols;
  p.height_px = bgr_img.rows;
  cv::Mat rgb;
  cv::cvtColor(bgr_img, rgb, cv::COLOR_BGR2RGB);
  p.rgb.assign(rgb.data, rgb.data + rgb.total() * 3);
  return p;
}
}  // namespace

PlanPicture renderPlanImage(const SurfaceMap& map, const PlanRequest& request,
                            const PlanResult& result, int width_px, int height_px) {
  return toPicture(NetPainter(map, request, result, width_px, height_px).wholePlan());
}

PlanPicture renderPlanStepImage(const SurfaceMap& map, const PlanRequest& request,
                                const PlanResult& result, size_t step, int width_px,
                                int height_px) {
  if (step >= result.plan.steps.size())
    throw InputError("plan step picture: step " + std::to_string(step) + " of a plan with " +
                     std::to_string(result.plan.steps.size()) + " steps");
  return toPicture(NetPainter(map, request, result, width_px, height_px).step(step));
}

void writePlanImage(const std::string& path, const SurfaceMap& map, const PlanRequest& request,
                    const PlanResult& result, int width_px, int height_px) {
  const NetPainter painter(map, request, result, width_px, height_px);
  writePng(path, painter.wholePlan());
}

int writePlanStepImages(const std::string& dir, const SurfaceMap& map, const PlanRequest& request,
                        const PlanResult& result, std::ostream* progress, int width_px,
                        int height_px) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (!fs::is_directory(dir))
    throw InputError("--debug-dir " + dir + ": cannot create the folder" +
                     (ec ? " (" + ec.message() + ")" : ""));
  const NetPainter painter(map, request, result, width_px, height_px);
  const size_t n = result.plan.steps.size();
  auto name = [&](size_t k) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "step_%03zu.png", k);
    return (fs::path(dir) / buf).string();
  };
  for (size_t k = 0; k < n; ++k) {
    if (progress) *progress << "\rplan: step picture " << (k + 1) << "/" << n << std::flush;
    writePng(name(k), painter.step(k));
  }
  if (progress && n > 0) *progress << "\n";
  // Pictures of an earlier, longer plan would be mistaken for this one's.
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string f = e.path().filename().string();
    unsigned k = 0;
    char tail[8] = {0};
    if (std::sscanf(f.c_str(), "step_%u.%4s", &k, tail) == 2 && std::string(tail) == "png" &&
        k >= n && f == fs::path(name(k)).filename().string())
      fs::remove(e.path(), ec);
  }
  return static_cast<int>(n);
}

}  // namespace ferroclimb

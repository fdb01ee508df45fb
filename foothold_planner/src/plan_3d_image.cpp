#include "ferroclimb/foothold_planner/plan_3d_image.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "ferroclimb/core/atomic_file.h"
#include "ferroclimb/core/errors.h"
#include "ferroclimb/foothold_planner/plan_image.h"

namespace ferroclimb {
namespace {

constexpr int kLegend_px = 300;
constexpr double kFov_rad = 50.0 * M_PI / 180.0;
constexpr double kNear_m = 0.05;
constexpr double kMaxEdge_m = 0.2;  // mesh triangles are split to this for depth sorting

cv::Scalar bgr(const std::array<uint8_t, 3>& rgb) { return cv::Scalar(rgb[2], rgb[1], rgb[0]); }
const cv::Scalar kBody(140, 60, 20);
const cv::Scalar kTriangle(110, 110, 40);

/// A pinhole camera looking at the plan.
struct View {
  Eigen::Vector3d eye, x, y, z;  // camera axes in the world: x right, y down, z forward
  double f = 1.0, cx = 0.0, cy = 0.0;

  Eigen::Vector3d toCamera(const Eigen::Vector3d& p) const {
    const Eigen::Vector3d d = p - eye;
    return {d.dot(x), d.dot(y), d.dot(z)};
  }
  cv::Point2d pixel(const Eigen::Vector3d& c) const {
    return {cx + f * c.x() / c.z(), cy + f * c.y() / c.z()};
  }
  bool project(const Eigen::Vector3d& p_world, cv::Point2d& out) const {
    const Eigen::Vector3d c = toCamera(p_world);
    if (c.z() < kNear_m) return false;
    out = pixel(c);
    return true;
  }
};

struct Facet {
  std::vector<Eigen::Vector3d> camera;  // polygon in camera coordinates, clipped to the near plane
  double depth = 0.0;
  cv::Scalar colour;
};

/// Clips a polygon (camera coordinates) to z >= kNear_m.
std::vector<Eigen::Vector3d> clipNear(const std::vector<Eigen::Vector3d>& poly) {
  std::vector<Eigen::Vector3d> out;
  for (size_t i = 0; i < poly.size(); ++i) {
    const Eigen::Vector3d& a = poly[i];
    const Eigen::Vector3d& b = poly[(i + 1) % poly.size()];
    const bool ina = a.z() >= kNear_m, inb = b.z() >= kNear_m;
    if (ina) out.push_back(a);
    if (ina != inb) out.push_back(a + (b - a) * ((kNear_m - a.z()) / (b.z() - a.z())));
  }
  return out;
}

void split(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
           std::vector<std::array<Eigen::Vector3d, 3>>& out, int depth = 0) {
  const double ab = (b - a).norm(), bc = (c - b).norm(), ca = (a - c).norm();
  const double m = std::max({ab, bc, ca});
  if (m <= kMaxEdge_m || depth > 12) {
    out.push_back({a, b, c});
    return;
  }
  if (m == ab) {
    const Eigen::Vector3d p = 0.5 * (a + b);
    split(a, p, c, out, depth + 1);
    split(p, b, c, out, depth + 1);
  } else if (m == bc) {
    const Eigen::Vector3d p = 0.5 * (b + c);
    split(a, b, p, out, depth + 1);
    split(a, p, c, out, depth + 1);
  } else {
    const Eigen::Vector3d p = 0.5 * (c + a);
    split(a, b, p, out, depth + 1);
    split(p, b, c, out, depth + 1);
  }
}

cv::Scalar materialColour(Material m) {
  switch (m) {
    case Material::kSteel:
    case Material::kPaintedSteel:
    case Material::kStainless:
      return {185, 175, 160};
    case Material::kAluminium:
      return {215, 215, 225};
    case Material::kConcrete:
      return {150, 160, 165};
    case Material::kWood:
      return {70, 120, 170};
  }
  return {128, 128, 128};
}

}  // namespace

void writePlan3dImage(const std::string& path, const SurfaceMap& map, const PlanRequest& request,
                      const PlanResult& result, const SceneMesh* mesh,
                      const Eigen::Vector3d& body_size_m, int width_px, int height_px) {
  if (width_px <= kLegend_px + 100 || height_px < 200)
    throw InputError("plan 3D image: " + std::to_string(width_px) + " x " +
                     std::to_string(height_px) + " px is too small");
  const FootholdPlan& plan = result.plan;
  // What the picture must hold, and from where to look.
  Eigen::AlignedBox3d box;
  Eigen::Vector3d n_sum = Eigen::Vector3d::Zero();
  for (const Foothold& f : request.start.feet) {
    box.extend(f.p_world);
    n_sum += f.n_world;
  }
  for (const PlanStep& s : plan.steps) {
    box.extend(s.to.p_world);
    n_sum += s.to.n_world;
  }
  for (const auto& T : result.body_path_world) box.extend(T.translation());
  box.extend(request.goal_position_world);
  n_sum += request.goal_normal_world;
  const Eigen::Vector3d n_mean =
      n_sum.norm() > 1e-6 ? Eigen::Vector3d(n_sum.normalized()) : Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d world_up = request.gravity_world.norm() > 1e-6
                                       ? Eigen::Vector3d(-request.gravity_world.normalized())
                                       : Eigen::Vector3d::UnitZ();
  Eigen::Vector3d travel = request.goal_position_world - request.start.T_world_base.translation();
  if (travel.norm() < 1e-6) travel = request.start.T_world_base.linear().col(0);
  Eigen::Vector3d side = n_mean.cross(travel);
  side = side.norm() > 1e-6 ? Eigen::Vector3d(side.normalized()) : n_mean.unitOrthogonal();
  // From the free side of the surfaces, a little to the side and above, so corners show as such.
  const Eigen::Vector3d dir = (n_mean + 0.8 * side + 0.3 * world_up).normalized();
  const double radius = 0.5 * box.sizes().norm() + 0.3;
  View view;
  view.eye = box.center() + dir * (1.15 * radius / std::tan(0.5 * kFov_rad));
  view.z = -dir;
  Eigen::Vector3d up = world_up - world_up.dot(view.z) * view.z;
  if (up.norm() < 0.2) up = travel - travel.dot(view.z) * view.z;
  view.x = view.z.cross(up).normalized();  // right
  view.y = view.z.cross(view.x);           // down
  const int draw_w = width_px - kLegend_px;
  view.f = 0.5 * height_px / std::tan(0.5 * kFov_rad);
  view.cx = 0.5 * draw_w;
  view.cy = 0.5 * height_px;
  const Eigen::Vector3d light = (dir + 0.3 * world_up).normalized();  // from behind the viewer

  cv::Mat img(height_px, width_px, CV_8UC3, cv::Scalar(250, 250, 250));
  std::vector<Facet> facets;
  std::string what;
  if (mesh) {
    what = "scene mesh (true surfaces)";
    const auto& vs = mesh->vertices();
    const auto& tris = mesh->triangles();
    const auto& face_ids = mesh->triangleFaceIds();
    std::vector<std::array<Eigen::Vector3d, 3>> pieces;
    for (size_t t = 0; t < tris.size(); ++t) {
      const Eigen::Vector3d a = vs[tris[t][0]], b = vs[tris[t][1]], c = vs[tris[t][2]];
      const SceneFace& face = mesh->faces()[face_ids[t]];
      Eigen::Vector3d n = (b - a).cross(c - a).normalized();
      if (face.planar) {
        n = face.normal_world;
      } else {
        Eigen::Vector3d r = (a + b + c) / 3.0 - face.axis_point_world;
        r -= r.dot(face.axis_world) * face.axis_world;
        if (n.dot(r) < 0) n = -n;
      }
      if (n.dot(view.eye - a) <= 0.0) continue;  // seen from behind
      const double shade = 0.5 + 0.5 * std::abs(n.dot(light));
      const cv::Scalar base = materialColour(mesh->scene().solids[face.solid].material);
      pieces.clear();
      split(a, b, c, pieces);
      for (const auto& p : pieces) {
        Facet f;
        f.camera = clipNear({view.toCamera(p[0]), view.toCamera(p[1]), view.toCamera(p[2])});
        if (f.camera.size() < 3) continue;
        for (const auto& q : f.camera) f.depth += q.norm();
        f.depth /= double(f.camera.size());
        f.colour = base * shade;
        facets.push_back(std::move(f));
      }
    }
  } else {
    what = "map surface voxels (colour: normal)";
    const double h = 0.5 * map.resolution();
    for (const SurfaceVoxel& v : map.allSurfaceVoxels()) {
      if ((v.center_world - box.center()).norm() > radius + 1.5) continue;
      Eigen::Vector3d n = v.hasNormal() ? v.n_world : Eigen::Vector3d(-view.z);
      if (n.dot(view.eye - v.center_world) <= 0.0) continue;
      // A square on the voxel's surface, facing along its normal.
      const Eigen::Vector3d u = n.unitOrthogonal() * h, w = n.cross(n.unitOrthogonal()) * h;
      const Eigen::Vector3d c = v.surface_point_world;
      Facet f;
      f.camera = clipNear({view.toCamera(c - u - w), view.toCamera(c + u - w),
                           view.toCamera(c + u + w), view.toCamera(c - u + w)});
      if (f.camera.size() < 3) continue;
      f.depth = view.toCamera(c).norm();
      const double shade = 0.45 + 0.55 * std::abs(n.dot(light));
      const cv::Scalar tint(110 + 110 * std::abs(n.z()), 110 + 110 * std::abs(n.y()),
                            110 + 110 * std::abs(n.x()));
      f.colour = v.quality >= 0.05 ? tint * shade : cv::Scalar(70, 70, 70) * shade;
      facets.push_back(std::move(f));
    }
  }
  std::sort(facets.begin(), facets.end(),
            [](const Facet& a, const Facet& b) { return a.depth > b.depth; });
  std::vector<cv::Point> poly;
  for (const Facet& f : facets) {
    poly.clear();
    for (const auto& q : f.camera) {
      const cv::Point2d p = view.pixel(q);
      poly.emplace_back(static_cast<int>(std::lround(p.x)), static_cast<int>(std::lround(p.y)));
    }
    cv::fillConvexPoly(img, poly, f.colour, cv::LINE_AA);
  }

  // The plan over it.
  auto line = [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b, const cv::Scalar& c, int t) {
    cv::Point2d pa, pb;
    if (view.project(a, pa) && view.project(b, pb)) cv::line(img, pa, pb, c, t, cv::LINE_AA);
  };
  for (size_t k = 0; k < plan.steps.size() && k < plan.stances.size(); ++k) {
    std::vector<Eigen::Vector3d> tri;
    for (int i = 0; i < kNumLegs; ++i)
      if (kAllLegs[i] != plan.steps[k].leg) tri.push_back(plan.stances[k].feet[i].p_world);
    for (int i = 0; i < 3; ++i) line(tri[i], tri[(i + 1) % 3], kTriangle, 1);
  }
  // Body boxes at (up to 30 of) the stances, and at the end.
  auto bodyBox = [&](const Eigen::Isometry3d& T, const cv::Scalar& c, int t) {
    const Eigen::Vector3d h = 0.5 * body_size_m;
    Eigen::Vector3d corner[8];
    for (int i = 0; i < 8; ++i)
      corner[i] = T * Eigen::Vector3d((i & 1 ? 1 : -1) * h.x(), (i & 2 ? 1 : -1) * h.y(),
                                      (i & 4 ? 1 : -1) * h.z());
    for (int i = 0; i < 8; ++i)
      for (int bit : {1, 2, 4})
        if (!(i & bit)) line(corner[i], corner[i | bit], c, t);
  };
  const size_t n_stances = plan.stances.size();
  const size_t every = std::max<size_t>(1, (n_stances + 29) / 30);
  for (size_t k = 0; k < n_stances; k += every) bodyBox(plan.stances[k].T_world_base, kBody, 1);
  if (result.status == PlanStatus::kFound) bodyBox(plan.T_world_base_final, kBody, 2);
  for (size_t i = 1; i < result.body_path_world.size(); ++i)
    line(result.body_path_world[i - 1].translation(), result.body_path_world[i].translation(),
         kBody, 2);
  cv::Point2d p;
  for (int i = 0; i < kNumLegs; ++i) {
    if (view.project(request.start.feet[i].p_world, p))
      cv::circle(img, p, 7, bgr(planLegColourRgb(kAllLegs[i])), 2, cv::LINE_AA);
  }
  for (size_t k = 0; k < plan.steps.size(); ++k) {
    const PlanStep& s = plan.steps[k];
    if (!view.project(s.to.p_world, p)) continue;
    cv::circle(img, p, 5, bgr(planLegColourRgb(s.leg)), cv::FILLED, cv::LINE_AA);
    cv::putText(img, std::to_string(k + 1), p + cv::Point2d(6, 4), cv::FONT_HERSHEY_SIMPLEX, 0.35,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  if (view.project(request.goal_position_world, p))
    cv::drawMarker(img, p, cv::Scalar(0, 0, 0), cv::MARKER_STAR, 18, 2);

  // Legend.
  cv::rectangle(img, cv::Point(draw_w, 0), cv::Point(width_px, height_px),
                cv::Scalar(245, 245, 245), cv::FILLED);
  const int x0 = draw_w + 10;
  int y = 25;
  auto text = [&](const std::string& t, const cv::Scalar& c = cv::Scalar(0, 0, 0),
                  double s = 0.45) {
    cv::putText(img, t, cv::Point(x0, y), cv::FONT_HERSHEY_SIMPLEX, s, c, 1, cv::LINE_AA);
    y += 21;
  };
  text("3D view: status " + toString(result.status), cv::Scalar(0, 0, 0), 0.55);
  char buf[160];
  std::snprintf(buf, sizeof buf, "%zu steps, %.2f s", plan.steps.size(), result.planning_time_s);
  text(buf);
  text(what);
  y += 6;
  for (int i = 0; i < kNumLegs; ++i) {
    cv::circle(img, cv::Point(x0 + 6, y - 5), 5, bgr(planLegColourRgb(kAllLegs[i])), cv::FILLED);
    text("    foothold of " + toString(kAllLegs[i]) + " (number = step)");
  }
  cv::circle(img, cv::Point(x0 + 6, y - 5), 6, cv::Scalar(80, 80, 80), 2);
  text("    start stance");
  cv::rectangle(img, cv::Point(x0, y - 11), cv::Point(x0 + 14, y - 1), kBody, 1);
  text("    body box at stances" +
       std::string(every > 1 ? " (every " + std::to_string(every) + ")" : ""));
  cv::line(img, cv::Point(x0, y - 5), cv::Point(x0 + 14, y - 5), kBody, 2);
  text("    body path");
  cv::line(img, cv::Point(x0, y - 5), cv::Point(x0 + 14, y - 5), kTriangle, 1);
  text("    support triangle of each swing");
  cv::drawMarker(img, cv::Point(x0 + 6, y - 5), cv::Scalar(0, 0, 0), cv::MARKER_STAR, 12, 2);
  text("    goal");
  y += 6;
  if (mesh) {
    for (auto [m, name] :
         {std::pair{Material::kSteel, "steel"}, std::pair{Material::kAluminium, "aluminium"},
          std::pair{Material::kConcrete, "concrete"}, std::pair{Material::kWood, "wood"}}) {
      cv::rectangle(img, cv::Point(x0, y - 12), cv::Point(x0 + 12, y), materialColour(m),
                    cv::FILLED);
      text(std::string("    ") + name);
    }
  } else {
    text("colour: normal, |x| red |y| green |z| blue");
    cv::rectangle(img, cv::Point(x0, y - 12), cv::Point(x0 + 12, y), cv::Scalar(70, 70, 70),
                  cv::FILLED);
    text("    non-magnetic (quality < 0.05)");
  }
  text("plan drawn over the surfaces");
  writeFileAtomically(path, [&](const std::string& tmp) {
    return cv::imwrite(tmp, img, {cv::IMWRITE_PNG_COMPRESSION, 3}) ||
           (throw RunError(path + ": cannot write the PNG"), false);
  });
}

}  // namespace ferroclimb

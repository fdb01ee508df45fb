#include "ferroclimb/foothold_planner/plan_net_image.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <map>
#include <set>

namespace ferroclimb {
namespace {

constexpr double kMinCornerAngleDeg = 20.0;

double segmentDistance(const Eigen::Vector3d& a0, const Eigen::Vector3d& a1,
                       const Eigen::Vector3d& b0, const Eigen::Vector3d& b1) {
  // Closest points of two segments (clamped parameters, Ericson's method).
  const Eigen::Vector3d d1 = a1 - a0, d2 = b1 - b0, r = a0 - b0;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  double s = 0.0, t = 0.0;
  if (a <= 1e-12 && e <= 1e-12) return r.norm();
  if (a <= 1e-12) {
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = d1.dot(r);
    if (e <= 1e-12) {
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = d1.dot(d2), denom = a * e - b * b;
      s = denom > 1e-12 ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0.0) {
        t = 0.0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (t > 1.0) {
        t = 1.0;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  return ((a0 + s * d1) - (b0 + t * d2)).norm();
}

double outlineDistance(const std::vector<Eigen::Vector3d>& a,
                       const std::vector<Eigen::Vector3d>& b) {
  double best = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < a.size(); ++i) {
    for (size_t j = 0; j < b.size(); ++j) {
      best =
          std::min(best, segmentDistance(a[i], a[(i + 1) % a.size()], b[j], b[(j + 1) % b.size()]));
    }
  }
  return best;
}

bool insidePolygon(const std::vector<Eigen::Vector2d>& poly, const Eigen::Vector2d& p) {
  bool in = false;
  for (size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    if ((poly[i].y() > p.y()) != (poly[j].y() > p.y()) &&
        p.x() < (poly[j].x() - poly[i].x()) * (p.y() - poly[i].y()) / (poly[j].y() - poly[i].y()) +
                    poly[i].x())
      in = !in;
  }
  return in;
}

double distanceOutside(const std::vector<Eigen::Vector2d>& poly, const Eigen::Vector2d& p) {
  if (poly.size() < 3) return std::numeric_limits<double>::infinity();
  if (insidePolygon(poly, p)) return 0.0;
  double best = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < poly.size(); ++i) {
    const Eigen::Vector2d a = poly[i], b = poly[(i + 1) % poly.size()];
    const Eigen::Vector2d ab = b - a;
    const double t =
        ab.squaredNorm() > 1e-12 ? std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0) : 0.0;
    best = std::min(best, (a + t * ab - p).norm());
  }
  return best;
}

/// Rotation about the line (point, unit direction) that takes `n_from` onto `n_to` (both
/// perpendicular to the line).
Eigen::Isometry3d rotationAbout(const Eigen::Vector3d& point, const Eigen::Vector3d& n_from,
                                const Eigen::Vector3d& n_to) {
  const Eigen::Quaterniond q = Eigen::Quaterniond::FromTwoVectors(n_from, n_to);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = q.toRotationMatrix();
  T.translation() = point - T.linear() * point;
  return T;
}

}  // namespace

PlanNet::PlanNet(const SurfaceMap& map, const PlanRequest& request, const PlanResult& result)
    : map_(&map) {
  const double res = map.resolution();
  // The planes the plan uses, with how often (the root is the start's most used plane).
  std::map<int, int> start_use;
  std::set<int> used;
  for (const Foothold& f : request.start.feet) {
    const int id = map.resolvePlaneId(f.surface_id);
    if (id >= 0) {
      ++start_use[id];
      used.insert(id);
    }
  }
  for (const PlanStep& s : result.plan.steps) {
    const int id = map.resolvePlaneId(s.to.surface_id);
    if (id >= 0) used.insert(id);
  }
  const Eigen::Vector3d goal_surface =
      request.goal_position_world - 0.12 * request.goal_normal_world.normalized();
  if (const auto v = map.nearestSurface(goal_surface, 0.1)) {
    const int id = map.resolvePlaneId(v->plane_id);
    if (id >= 0) used.insert(id);
  }
  std::set<int> optional_planes;  // rejected candidates' planes: drawn if connected
  for (const RejectedFoothold& r : result.rejected) {
    if (const auto v = map.surfaceAt(r.p_world)) {
      const int id = map.resolvePlaneId(v->plane_id);
      if (id >= 0 && !used.count(id)) optional_planes.insert(id);
    }
  }
  if (start_use.empty()) {
    fallBack("the start feet are on no map plane", request, result);
    return;
  }
  for (int id : used) {
    if (!map.planes().at(id).planar) {
      fallBack("plane " + std::to_string(id) + " is curved", request, result);
      return;
    }
  }
  // Patches grouped by plane.
  std::map<int, std::vector<SurfacePatch>> patches;
  for (SurfacePatch& p : map.extractPatches()) patches[p.plane_id].push_back(std::move(p));
  for (int id : used) {
    if (!patches.count(id)) {
      fallBack("plane " + std::to_string(id) + " has no patch", request, result);
      return;
    }
  }
  // Adjacency of planes: some outlines within a few voxels and normals apart.
  // Perceived maps leave a band of voxels on no plane along corners (segment borders): patches of
  // two neighbours end several voxels apart.
  const double touch_m = std::max(3.0 * res, 0.12);
  const double cos_corner = std::cos(kMinCornerAngleDeg * M_PI / 180.0);
  std::map<int, Eigen::Vector3d> normal;
  std::map<int, double> offset;
  for (const auto& [id, list] : patches) {
    // The largest patch's fit stands for the plane.
    const SurfacePatch* big = &list.front();
    for (const SurfacePatch& p : list)
      if (p.voxels > big->voxels) big = &p;
    normal[id] = big->n_world.normalized();
    offset[id] = big->d;
  }
  // Two planes are neighbours where a patch of each reaches their common line from one side:
  // outlines within a few voxels, and each patch wholly on one side of the line (a web under a
  // flange is near the flange's outline but its line runs through the flange's middle).
  auto adjacent = [&](int a, int b) {
    const Eigen::Vector3d na = normal[a], nb = normal[b];
    if (std::abs(na.dot(nb)) > cos_corner) return false;
    const Eigen::Vector3d dir = na.cross(nb);
    const Eigen::Vector3d p0 =
        (-offset[a] * nb.cross(dir) - offset[b] * dir.cross(na)) / dir.squaredNorm();
    const Eigen::Vector3d u = dir.normalized();
    auto meetsLine = [&](const SurfacePatch& p, const Eigen::Vector3d& n) {
      const Eigen::Vector3d m = n.cross(u);  // in-plane, across the line
      double lo = std::numeric_limits<double>::infinity(), hi = -lo, near = lo;
      for (const auto& q : p.boundary_world) {
        const Eigen::Vector3d r = q - p0;
        const double s = r.dot(m);
        lo = std::min(lo, s);
        hi = std::max(hi, s);
        near = std::min(near, (r - r.dot(u) * u).norm());
      }
      return near <= touch_m && (lo >= -touch_m || hi <= touch_m);
    };
    for (const SurfacePatch& pa : patches[a]) {
      double ra = 0.0;
      for (const auto& q : pa.boundary_world) ra = std::max(ra, (q - pa.centroid_world).norm());
      for (const SurfacePatch& pb : patches[b]) {
        double rb = 0.0;
        for (const auto& q : pb.boundary_world) rb = std::max(rb, (q - pb.centroid_world).norm());
        if ((pa.centroid_world - pb.centroid_world).norm() > ra + rb + touch_m) continue;
        if (!meetsLine(pa, na) || !meetsLine(pb, nb)) continue;
        if (outlineDistance(pa.boundary_world, pb.boundary_world) <= touch_m) return true;
      }
    }
    return false;
  };
  // Root: the plane most start feet stand on.
  int root = start_use.begin()->first;
  for (const auto& [id, n] : start_use)
    if (n > start_use[root]) root = id;
  // Breadth-first spanning tree over all planes with patches, from the root.
  std::map<int, int> parent = {{root, -1}};
  std::deque<int> queue = {root};
  std::vector<int> ids;
  for (const auto& kv : patches) ids.push_back(kv.first);
  while (!queue.empty()) {
    const int a = queue.front();
    queue.pop_front();
    for (int b : ids) {
      if (parent.count(b) || !adjacent(a, b)) continue;
      parent[b] = a;
      queue.push_back(b);
    }
  }
  for (int id : used) {
    if (!parent.count(id)) {
      fallBack("plane " + std::to_string(id) + " is not connected to the start's plane " +
                   std::to_string(root),
               request, result);
      return;
    }
  }
  // Faces: the used and connected optional planes and the planes on their way to the root.
  std::set<int> keep;
  std::set<int> wanted = used;
  for (int id : optional_planes)
    if (parent.count(id)) wanted.insert(id);
  for (int id : wanted) {
    for (int p = id; p >= 0 && !keep.count(p); p = parent[p]) keep.insert(p);
  }
  // Unfold in breadth-first order (parents first).
  std::vector<int> order = {root};
  for (size_t i = 0; i < order.size(); ++i) {
    for (int id : keep)
      if (parent[id] == order[i]) order.push_back(id);
  }
  std::map<int, size_t> at;
  for (int id : order) {
    NetFace f;
    f.plane_id = id;
    f.parent_plane_id = parent[id];
    f.n_world = normal[id];
    f.d = offset[id];
    for (const SurfacePatch& p : patches[id]) f.outlines_world.push_back(p.boundary_world);
    FaceGeometry g;
    g.u = f.n_world.unitOrthogonal();
    g.v = f.n_world.cross(g.u);
    for (const auto& outline : f.outlines_world) {
      std::vector<Eigen::Vector2d> poly;
      for (const auto& q : outline) poly.emplace_back(q.dot(g.u), q.dot(g.v));
      g.polygons.push_back(std::move(poly));
    }
    if (f.parent_plane_id >= 0) {
      const NetFace& pf = faces_[at[f.parent_plane_id]];
      // Corner line of the two planes n1·p = -d1, n2·p = -d2.
      const Eigen::Vector3d n1 = pf.n_world, n2 = f.n_world;
      const Eigen::Vector3d dir = n1.cross(n2);
      const double h1 = -pf.d, h2 = -f.d;
      f.line_point_world = (h1 * n2.cross(dir) + h2 * dir.cross(n1)) / dir.squaredNorm();
      f.line_dir_world = dir.normalized();
      // Convex: the child's region lies behind the parent's plane.
      const Eigen::Vector3d c = patches[id].front().centroid_world;
      f.convex = n1.dot(c) + pf.d < 0.0;
      // The part of the line both faces border.
      auto range = [&](const std::vector<std::vector<Eigen::Vector3d>>& outlines) {
        double lo = std::numeric_limits<double>::infinity(), hi = -lo;
        for (const auto& o : outlines) {
          for (const auto& q : o) {
            if (std::abs(n1.dot(q) + pf.d) > touch_m && std::abs(n2.dot(q) + f.d) > touch_m)
              continue;  // only points near the corner
            const double t = (q - f.line_point_world).dot(f.line_dir_world);
            lo = std::min(lo, t);
            hi = std::max(hi, t);
          }
        }
        return std::make_pair(lo, hi);
      };
      const auto [a0, a1] = range(pf.outlines_world);
      const auto [b0, b1] = range(f.outlines_world);
      f.line_t0 = std::max(a0, b0);
      f.line_t1 = std::min(a1, b1);
      if (!(f.line_t0 < f.line_t1)) f.line_t0 = f.line_t1 = 0.0;
      f.T_root_face = pf.T_root_face * rotationAbout(f.line_point_world, n2, n1);
    }
    at[id] = faces_.size();
    faces_.push_back(std::move(f));
    geometry_.push_back(std::move(g));
  }
  unfolded_ = true;
  // Image axes: up = the direction of travel in the net, right = up × root normal.
  const Eigen::Vector3d n_root = faces_.front().n_world;
  const Eigen::Vector3d p0 = request.start.T_world_base.translation();
  Eigen::Vector3d p0_net = faces_.front().T_root_face * p0;
  const int goal_face = nearestFace(request.goal_position_world, &request.goal_normal_world);
  Eigen::Vector3d goal_net = faces_[at[goal_face]].T_root_face * request.goal_position_world;
  Eigen::Vector3d up = goal_net - p0_net;
  up -= up.dot(n_root) * n_root;
  if (up.norm() < 1e-6) {
    up = request.start.T_world_base.linear().col(0);
    up -= up.dot(n_root) * n_root;
  }
  if (up.norm() < 1e-6) up = n_root.unitOrthogonal();
  up_ = up.normalized();
  right_ = up_.cross(n_root);
}

void PlanNet::fallBack(const std::string& reason, const PlanRequest& request,
                       const PlanResult& result) {
  unfolded_ = false;
  fallback_reason_ = reason;
  faces_.clear();
  geometry_.clear();
  Eigen::Vector3d n_sum = Eigen::Vector3d::Zero();
  for (const Foothold& f : request.start.feet) n_sum += f.n_world;
  for (const PlanStep& s : result.plan.steps) n_sum += s.to.n_world;
  n_sum += request.goal_normal_world;
  const Eigen::Vector3d view =
      n_sum.norm() > 1e-6 ? Eigen::Vector3d(n_sum.normalized()) : Eigen::Vector3d::UnitZ();
  Eigen::Vector3d up = request.goal_position_world - request.start.T_world_base.translation();
  up -= up.dot(view) * view;
  if (up.norm() < 1e-6) {
    up = request.start.T_world_base.linear().col(0);
    up -= view.dot(up) * view;
  }
  if (up.norm() < 1e-6) up = view.unitOrthogonal();
  up_ = up.normalized();
  right_ = up_.cross(view);
}

const NetFace* PlanNet::face(int plane_id) const {
  for (const NetFace& f : faces_)
    if (f.plane_id == plane_id) return &f;
  return nullptr;
}

Eigen::Vector2d PlanNet::project(const Eigen::Vector3d& p) const {
  return {p.dot(right_), p.dot(up_)};
}

std::optional<Eigen::Vector2d> PlanNet::toNet(const Eigen::Vector3d& p_world, int plane_id) const {
  if (!unfolded_) return project(p_world);
  const NetFace* f = face(map_->resolvePlaneId(plane_id));
  if (!f) return std::nullopt;
  const Eigen::Vector3d on_plane = p_world - (f->n_world.dot(p_world) + f->d) * f->n_world;
  return project(f->T_root_face * on_plane);
}

double PlanNet::distanceToFace(const Eigen::Vector3d& p_world, int plane_id) const {
  for (size_t i = 0; i < faces_.size(); ++i) {
    if (faces_[i].plane_id != plane_id) continue;
    const double off = faces_[i].n_world.dot(p_world) + faces_[i].d;
    const Eigen::Vector2d q(p_world.dot(geometry_[i].u), p_world.dot(geometry_[i].v));
    double outside = std::numeric_limits<double>::infinity();
    for (const auto& poly : geometry_[i].polygons)
      outside = std::min(outside, distanceOutside(poly, q));
    // Points behind the surface count as far (they belong to the other side of a plate).
    const double behind = off < -0.03 ? 1.0 : 0.0;
    return std::hypot(off, outside) + behind;
  }
  return std::numeric_limits<double>::infinity();
}

int PlanNet::nearestFace(const Eigen::Vector3d& p_world, const Eigen::Vector3d* n_world) const {
  int best = -1;
  double best_cost = std::numeric_limits<double>::infinity();
  for (const NetFace& f : faces_) {
    double cost = distanceToFace(p_world, f.plane_id);
    if (n_world) cost += 0.3 * (1.0 - std::clamp(n_world->normalized().dot(f.n_world), -1.0, 1.0));
    if (cost < best_cost) {
      best_cost = cost;
      best = f.plane_id;
    }
  }
  return best;
}

Eigen::Vector2d PlanNet::toNet(const Eigen::Vector3d& p_world,
                               const Eigen::Vector3d* n_world) const {
  if (!unfolded_) return project(p_world);
  return *toNet(p_world, nearestFace(p_world, n_world));
}

Eigen::Vector2d PlanNet::toNet(const Foothold& f) const {
  if (const auto p = toNet(f.p_world, f.surface_id)) return *p;
  return toNet(f.p_world, &f.n_world);
}

}  // namespace ferroclimb

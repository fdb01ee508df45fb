#include "ferroclimb/datasets/scene_mesh.h"

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Simple_cartesian.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <tuple>
#include <utility>

namespace ferroclimb {
namespace {

constexpr double kPi = 3.14159265358979323846;
// Hits closer than this to the ray origin are the surface the ray starts on, not a new surface in
// front of it.
constexpr double kMinHitDistance_m = 1e-9;

// Inexact double arithmetic is enough: the tree only prunes, and every hit is computed by our own
// ray-triangle test.
using Kernel = CGAL::Simple_cartesian<double>;
using CgalPoint = Kernel::Point_3;
using CgalTriangle = Kernel::Triangle_3;
using TriangleIterator = std::vector<CgalTriangle>::const_iterator;
using Primitive = CGAL::AABB_triangle_primitive<Kernel, TriangleIterator>;
using AabbTraits = CGAL::AABB_traits<Kernel, Primitive>;
using AabbTree = CGAL::AABB_tree<AabbTraits>;

// What a ray test needs of a triangle, stored flat so the inner loop touches one cache line.
struct RayTriangle {
  Eigen::Vector3d v0_world;
  Eigen::Vector3d edge1_world;
  Eigen::Vector3d edge2_world;
};

struct RayQuery {
  Eigen::Vector3d origin_world;
  Eigen::Vector3d direction_world;  // unit
  Eigen::Vector3d inverse_direction;
  double max_distance_m;
};

// Slab test of the ray against a node's box; returns the entry distance or +inf when it misses
// within range.
inline double rayBoxEntry(const RayQuery& ray, const CGAL::Bbox_3& box, double max_distance_m) {
  double t_enter = 0.0;
  double t_exit = max_distance_m;
  for (int axis = 0; axis < 3; ++axis) {
    double t0 = (box.min(axis) - ray.origin_world[axis]) * ray.inverse_direction[axis];
    double t1 = (box.max(axis) - ray.origin_world[axis]) * ray.inverse_direction[axis];
    if (t0 > t1) std::swap(t0, t1);
    // NaN (0·inf for a ray in a slab's boundary plane) must not prune: the comparisons below ignore
    // it.
    if (t0 > t_enter) t_enter = t0;
    if (t1 < t_exit) t_exit = t1;
    if (t_enter > t_exit) return std::numeric_limits<double>::infinity();
  }
  return t_enter;
}

// Two-sided Möller–Trumbore: rays from inside a solid hit its faces from the back.
inline bool rayTriangle(const RayQuery& ray, const RayTriangle& tri, double* t_out) {
  constexpr double kEdgeTolerance = 1e-12;  // closes the hairline gap along shared triangle edges
  const Eigen::Vector3d pvec = ray.direction_world.cross(tri.edge2_world);
  const double det = tri.edge1_world.dot(pvec);
  if (std::abs(det) < 1e-300) return false;
  const double inv_det = 1.0 / det;
  const Eigen::Vector3d tvec = ray.origin_world - tri.v0_world;
  const double u = tvec.dot(pvec) * inv_det;
  if (u < -kEdgeTolerance || u > 1.0 + kEdgeTolerance) return false;
  const Eigen::Vector3d qvec = tvec.cross(tri.edge1_world);
  const double v = ray.direction_world.dot(qvec) * inv_det;
  if (v < -kEdgeTolerance || u + v > 1.0 + kEdgeTolerance) return false;
  *t_out = tri.edge2_world.dot(qvec) * inv_det;
  return true;
}

// Depth-first traversal of the CGAL tree, nearer child first, pruning boxes beyond the best hit so
// far. CGAL's own first_intersection keeps a heap per call and computes exact intersection objects,
// several times slower for a camera that casts 400 k rays a frame.
class NearestHitTraits {
 public:
  using Priority = double;

  NearestHitTraits(const std::vector<RayTriangle>& triangles, TriangleIterator first)
      : triangles_(triangles), first_(first) {}

  bool go_further() const { return true; }

  void intersection(const RayQuery& ray, const Primitive& primitive) {
    const auto index = static_cast<size_t>(primitive.id() - first_);
    double t = 0.0;
    if (rayTriangle(ray, triangles_[index], &t) && t > kMinHitDistance_m && t <= best_t_) {
      best_t_ = t;
      best_index_ = static_cast<int>(index);
    }
  }

  template <class Node>
  bool do_intersect(const RayQuery& ray, const Node& node) const {
    return rayBoxEntry(ray, node.bbox(), best_t_) <= best_t_;
  }

  template <class Node>
  std::pair<bool, Priority> do_intersect_with_priority(const RayQuery& ray,
                                                       const Node& node) const {
    const double t_enter = rayBoxEntry(ray, node.bbox(), best_t_);
    return {t_enter <= best_t_, -t_enter};
  }

  void setMaxDistance(double max_distance_m) { best_t_ = max_distance_m; }
  bool found() const { return best_index_ >= 0; }
  int triangle() const { return best_index_; }
  double distance() const { return best_t_; }

 private:
  const std::vector<RayTriangle>& triangles_;
  TriangleIterator first_;
  double best_t_ = std::numeric_limits<double>::infinity();
  int best_index_ = -1;
};

Eigen::Vector3d boxFaceNormalLocal(int face) {
  Eigen::Vector3d n = Eigen::Vector3d::Zero();
  n[face / 2] = (face % 2 == 0) ? 1.0 : -1.0;
  return n;
}

}  // namespace

int faceCount(SolidShape shape) { return shape == SolidShape::kBox ? 6 : 3; }

struct SceneMesh::Impl {
  Scene scene;
  std::vector<SceneFace> faces;
  std::vector<int> first_face_of_solid;
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3i> triangles;
  std::vector<int> triangle_face_ids;
  std::vector<RayTriangle> ray_triangles;
  std::vector<CgalTriangle>
      cgal_triangles;  // the tree holds iterators into it: never resized after building
  AabbTree tree;

  void addTriangle(int a, int b, int c, int face_id) {
    triangles.emplace_back(a, b, c);
    triangle_face_ids.push_back(face_id);
  }

  int addVertex(const Eigen::Vector3d& p_world) {
    vertices.push_back(p_world);
    return static_cast<int>(vertices.size()) - 1;
  }

  void tessellateBox(const Solid& solid, int first_face) {
    const Eigen::Vector3d half = solid.size_m / 2.0;
    const int base = static_cast<int>(vertices.size());
    // Corner i has local coordinates (±x, ±y, ±z) with bit 0 = +x, bit 1 = +y, bit 2 = +z.
    for (int i = 0; i < 8; ++i) {
      const Eigen::Vector3d p_solid((i & 1) ? half.x() : -half.x(), (i & 2) ? half.y() : -half.y(),
                                    (i & 4) ? half.z() : -half.z());
      addVertex(solid.T_world_solid * p_solid);
    }
    // Quads listed counter-clockwise seen from outside, in face order +x, -x, +y, -y, +z, -z.
    const int quads[6][4] = {{1, 3, 7, 5}, {0, 4, 6, 2}, {2, 6, 7, 3},
                             {0, 1, 5, 4}, {4, 5, 7, 6}, {0, 2, 3, 1}};
    for (int face = 0; face < 6; ++face) {
      const int* q = quads[face];
      addTriangle(base + q[0], base + q[1], base + q[2], first_face + face);
      addTriangle(base + q[0], base + q[2], base + q[3], first_face + face);
    }
  }

  void tessellateCylinder(const Solid& solid, int first_face, int segments) {
    const double half_length = solid.length_m / 2.0;
    const int top = static_cast<int>(vertices.size());
    for (int i = 0; i < segments; ++i) {
      const double angle = 2.0 * kPi * i / segments;
      const Eigen::Vector3d p_solid(solid.radius_m * std::cos(angle),
                                    solid.radius_m * std::sin(angle), half_length);
      addVertex(solid.T_world_solid * p_solid);
    }
    const int bottom = static_cast<int>(vertices.size());
    for (int i = 0; i < segments; ++i) {
      const Eigen::Vector3d p_top_solid = solid.T_world_solid.inverse() * vertices[top + i];
      addVertex(solid.T_world_solid *
                Eigen::Vector3d(p_top_solid.x(), p_top_solid.y(), -half_length));
    }
    const int top_centre = addVertex(solid.T_world_solid * Eigen::Vector3d(0, 0, half_length));
    const int bottom_centre = addVertex(solid.T_world_solid * Eigen::Vector3d(0, 0, -half_length));
    for (int i = 0; i < segments; ++i) {
      const int j = (i + 1) % segments;
      addTriangle(bottom + i, bottom + j, top + j, first_face + 0);
      addTriangle(bottom + i, top + j, top + i, first_face + 0);
      addTriangle(top_centre, top + i, top + j, first_face + 1);
      addTriangle(bottom_centre, bottom + j, bottom + i, first_face + 2);
    }
  }

  void buildFaces(int solid_index, const Solid& solid) {
    const Eigen::Matrix3d& R_world_solid = solid.T_world_solid.linear();
    const Eigen::Vector3d c_world = solid.T_world_solid.translation();
    for (int face = 0; face < faceCount(solid.shape); ++face) {
      SceneFace out;
      out.solid = solid_index;
      out.face = face;
      if (solid.shape == SolidShape::kBox) {
        const int axis = face / 2;
        out.normal_world = R_world_solid * boxFaceNormalLocal(face);
        const Eigen::Vector3d p_face_world = c_world + out.normal_world * solid.size_m[axis] / 2.0;
        out.d = -out.normal_world.dot(p_face_world);
        out.area_m2 = solid.size_m[(axis + 1) % 3] * solid.size_m[(axis + 2) % 3];
      } else if (face == 0) {
        out.planar = false;
        out.axis_point_world = c_world;
        out.axis_world = R_world_solid.col(2);
        out.radius_m = solid.radius_m;
        out.normal_world = Eigen::Vector3d::Zero();  // no single normal; radial at each point
        out.area_m2 = 2.0 * kPi * solid.radius_m * solid.length_m;
      } else {
        out.normal_world = R_world_solid.col(2) * (face == 1 ? 1.0 : -1.0);
        const Eigen::Vector3d p_face_world = c_world + out.normal_world * solid.length_m / 2.0;
        out.d = -out.normal_world.dot(p_face_world);
        out.area_m2 = kPi * solid.radius_m * solid.radius_m;
      }
      faces.push_back(out);
    }
  }

  // Material, exact normal and condition of the surface point `p_world` on face `face` of solid
  // `solid_index`.
  SurfacePoint describe(int solid_index, int face, const Eigen::Vector3d& p_world) const {
    const Solid& solid = scene.solids[solid_index];
    SurfacePoint out;
    out.point_world = p_world;
    out.solid = solid_index;
    out.face = face;
    out.material = solid.material;
    const Eigen::Matrix3d& R_world_solid = solid.T_world_solid.linear();
    if (solid.shape == SolidShape::kBox) {
      out.normal_world = R_world_solid * boxFaceNormalLocal(face);
    } else if (face == 0) {
      const Eigen::Vector3d p_solid = solid.T_world_solid.inverse() * p_world;
      const double rho = std::hypot(p_solid.x(), p_solid.y());
      const Eigen::Vector3d radial_solid =
          rho > 0.0 ? Eigen::Vector3d(p_solid.x() / rho, p_solid.y() / rho, 0.0)
                    : Eigen::Vector3d::UnitX();
      out.normal_world = R_world_solid * radial_solid;
    } else {
      out.normal_world = R_world_solid.col(2) * (face == 1 ? 1.0 : -1.0);
    }
    for (const auto& patch : solid.patches) {
      if ((p_world - patch.center_world).norm() <= patch.radius_m) {
        out.condition = patch.condition;
        break;
      }
    }
    return out;
  }

  // Exact closest point on one solid's surface and the face it lies on.
  std::pair<Eigen::Vector3d, int> closestOnSolid(const Solid& solid,
                                                 const Eigen::Vector3d& p_world) const {
    const Eigen::Vector3d p_solid = solid.T_world_solid.inverse() * p_world;
    Eigen::Vector3d q_solid = p_solid;
    int face = 0;
    if (solid.shape == SolidShape::kBox) {
      const Eigen::Vector3d half = solid.size_m / 2.0;
      const Eigen::Vector3d excess = p_solid.cwiseAbs() - half;
      int axis = 0;
      excess.maxCoeff(&axis);
      if ((excess.array() <= 0.0).all()) {
        // Inside: push out through the nearest face.
        q_solid[axis] = p_solid[axis] >= 0.0 ? half[axis] : -half[axis];
      } else {
        q_solid = p_solid.cwiseMax(-half).cwiseMin(half);
      }
      face = 2 * axis + (p_solid[axis] >= 0.0 ? 0 : 1);
    } else {
      const double half_length = solid.length_m / 2.0;
      const double rho = std::hypot(p_solid.x(), p_solid.y());
      const Eigen::Vector2d radial = rho > 0.0
                                         ? Eigen::Vector2d(p_solid.x() / rho, p_solid.y() / rho)
                                         : Eigen::Vector2d::UnitX();
      const double radial_excess = rho - solid.radius_m;
      const double axial_excess = std::abs(p_solid.z()) - half_length;
      const double cap_z = p_solid.z() >= 0.0 ? half_length : -half_length;
      const int cap_face = p_solid.z() >= 0.0 ? 1 : 2;
      if (radial_excess <= 0.0 && axial_excess <= 0.0) {
        if (-radial_excess < -axial_excess) {
          q_solid.head<2>() = radial * solid.radius_m;
          face = 0;
        } else {
          q_solid.z() = cap_z;
          face = cap_face;
        }
      } else {
        if (radial_excess > 0.0) q_solid.head<2>() = radial * solid.radius_m;
        if (axial_excess > 0.0) q_solid.z() = cap_z;
        face = radial_excess >= axial_excess ? 0 : cap_face;
      }
    }
    return {solid.T_world_solid * q_solid, face};
  }

  bool insideSolid(const Solid& solid, const Eigen::Vector3d& p_world) const {
    const Eigen::Vector3d p_solid = solid.T_world_solid.inverse() * p_world;
    if (solid.shape == SolidShape::kBox) {
      return (p_solid.cwiseAbs().array() < (solid.size_m / 2.0).array()).all();
    }
    return std::abs(p_solid.z()) < solid.length_m / 2.0 &&
           p_solid.head<2>().squaredNorm() < solid.radius_m * solid.radius_m;
  }

  // Moves a hit on a cylinder from its facets onto the true cylinder (side or caps), so depth and
  // normal are exact rather than off by the facets' sagitta (1.6 mm on a 3 m tank at 96 segments).
  // The facets are inscribed, so the true surface is met at or just before the facet; of the true
  // crossings, the one nearest the facet hit is it.
  std::pair<double, int> refineCylinderHit(const Solid& solid, const RayQuery& ray, double t_facet,
                                           int face_facet) const {
    const Eigen::Isometry3d T_solid_world = solid.T_world_solid.inverse();
    const Eigen::Vector3d o_solid = T_solid_world * ray.origin_world;
    const Eigen::Vector3d d_solid = T_solid_world.linear() * ray.direction_world;
    const double half_length = solid.length_m / 2.0;
    const double r2 = solid.radius_m * solid.radius_m;
    std::pair<double, int> best{t_facet, face_facet};
    double best_gap = std::numeric_limits<double>::infinity();
    const auto consider = [&](double t, int face) {
      if (!(t > kMinHitDistance_m) || std::abs(t - t_facet) >= best_gap) return;
      best_gap = std::abs(t - t_facet);
      best = {t, face};
    };
    const double a = d_solid.head<2>().squaredNorm();
    if (a > 1e-12) {
      const double b = 2.0 * o_solid.head<2>().dot(d_solid.head<2>());
      const double c = o_solid.head<2>().squaredNorm() - r2;
      const double discriminant = b * b - 4.0 * a * c;
      if (discriminant >= 0.0) {
        const double root = std::sqrt(discriminant);
        for (const double t : {(-b - root) / (2.0 * a), (-b + root) / (2.0 * a)}) {
          if (std::abs(o_solid.z() + t * d_solid.z()) <= half_length) consider(t, 0);
        }
      }
    }
    if (std::abs(d_solid.z()) > 1e-12) {
      for (const int face : {1, 2}) {
        const double t = ((face == 1 ? half_length : -half_length) - o_solid.z()) / d_solid.z();
        if ((o_solid.head<2>() + t * d_solid.head<2>()).squaredNorm() <= r2) consider(t, face);
      }
    }
    return best;
  }

  RayQuery makeRay(const Eigen::Vector3d& origin_world, const Eigen::Vector3d& direction_world,
                   double max_range_m) const {
    RayQuery ray;
    ray.origin_world = origin_world;
    ray.direction_world = direction_world.normalized();
    ray.inverse_direction = ray.direction_world.cwiseInverse();
    ray.max_distance_m = max_range_m;
    return ray;
  }

  NearestHitTraits trace(const RayQuery& ray) const {
    NearestHitTraits traits(ray_triangles, cgal_triangles.cbegin());
    traits.setMaxDistance(ray.max_distance_m);
    tree.traversal_with_priority(ray, traits);
    return traits;
  }
};

SceneMesh::SceneMesh(const Scene& scene, int cylinder_segments) : impl_(std::make_unique<Impl>()) {
  if (cylinder_segments < 3)
    throw std::invalid_argument("SceneMesh: cylinder_segments must be >= 3");
  Impl& m = *impl_;
  m.scene = scene;
  for (size_t i = 0; i < scene.solids.size(); ++i) {
    const Solid& solid = scene.solids[i];
    const int first_face = static_cast<int>(m.faces.size());
    m.first_face_of_solid.push_back(first_face);
    m.buildFaces(static_cast<int>(i), solid);
    if (solid.shape == SolidShape::kBox) {
      m.tessellateBox(solid, first_face);
    } else {
      m.tessellateCylinder(solid, first_face, cylinder_segments);
    }
  }
  m.ray_triangles.reserve(m.triangles.size());
  m.cgal_triangles.reserve(m.triangles.size());
  for (const auto& tri : m.triangles) {
    const Eigen::Vector3d& a = m.vertices[tri[0]];
    const Eigen::Vector3d& b = m.vertices[tri[1]];
    const Eigen::Vector3d& c = m.vertices[tri[2]];
    m.ray_triangles.push_back({a, b - a, c - a});
    m.cgal_triangles.emplace_back(CgalPoint(a.x(), a.y(), a.z()), CgalPoint(b.x(), b.y(), b.z()),
                                  CgalPoint(c.x(), c.y(), c.z()));
  }
  m.tree.insert(m.cgal_triangles.cbegin(), m.cgal_triangles.cend());
  m.tree.build();
}

SceneMesh::~SceneMesh() = default;
SceneMesh::SceneMesh(SceneMesh&&) noexcept = default;
SceneMesh& SceneMesh::operator=(SceneMesh&&) noexcept = default;

const Scene& SceneMesh::scene() const { return impl_->scene; }

std::optional<RayHit> SceneMesh::castRay(const Eigen::Vector3d& origin_world,
                                         const Eigen::Vector3d& direction_world,
                                         double max_range_m) const {
  const Impl& m = *impl_;
  if (!(direction_world.squaredNorm() > 0.0) || !(max_range_m > 0.0)) return std::nullopt;
  const RayQuery ray = m.makeRay(origin_world, direction_world, max_range_m);
  const NearestHitTraits traits = m.trace(ray);
  if (!traits.found()) return std::nullopt;
  const int face_id = m.triangle_face_ids[traits.triangle()];
  const SceneFace& face = m.faces[face_id];
  const Solid& solid = m.scene.solids[face.solid];
  double t = traits.distance();
  int solid_face = face.face;
  if (solid.shape == SolidShape::kCylinder) {
    std::tie(t, solid_face) = m.refineCylinderHit(solid, ray, t, solid_face);
    if (t > max_range_m) return std::nullopt;
  }
  RayHit hit;
  hit.distance_m = t;
  hit.surface = m.describe(face.solid, solid_face, ray.origin_world + t * ray.direction_world);
  return hit;
}

SurfacePoint SceneMesh::closestPoint(const Eigen::Vector3d& p_world) const {
  const Impl& m = *impl_;
  double best_distance = std::numeric_limits<double>::infinity();
  int best_solid = -1;
  std::pair<Eigen::Vector3d, int> best;
  for (size_t i = 0; i < m.scene.solids.size(); ++i) {
    const auto candidate = m.closestOnSolid(m.scene.solids[i], p_world);
    const double distance = (candidate.first - p_world).norm();
    if (distance < best_distance) {
      best_distance = distance;
      best_solid = static_cast<int>(i);
      best = candidate;
    }
  }
  if (best_solid < 0) return SurfacePoint{};
  return m.describe(best_solid, best.second, best.first);
}

double SceneMesh::distance(const Eigen::Vector3d& p_world) const {
  const Impl& m = *impl_;
  double best = std::numeric_limits<double>::infinity();
  for (const auto& solid : m.scene.solids) {
    best = std::min(best, (m.closestOnSolid(solid, p_world).first - p_world).norm());
  }
  return best;
}

bool SceneMesh::inside(const Eigen::Vector3d& p_world) const {
  for (const auto& solid : impl_->scene.solids) {
    if (impl_->insideSolid(solid, p_world)) return true;
  }
  return false;
}

// Through castRay rather than a cheaper any-hit query, so that a segment agrees with a ray to the
// same point even in the thin sliver between a cylinder's facets and its true surface.
bool SceneMesh::segmentIntersects(const Eigen::Vector3d& a_world,
                                  const Eigen::Vector3d& b_world) const {
  const Eigen::Vector3d ab = b_world - a_world;
  const double length = ab.norm();
  if (!(length > 0.0)) return false;
  return castRay(a_world, ab, length).has_value();
}

const std::vector<SceneFace>& SceneMesh::faces() const { return impl_->faces; }

int SceneMesh::faceId(int solid, int face) const {
  const Impl& m = *impl_;
  if (solid < 0 || solid >= static_cast<int>(m.scene.solids.size()) || face < 0 ||
      face >= faceCount(m.scene.solids[solid].shape)) {
    throw std::out_of_range("SceneMesh::faceId: no face " + std::to_string(face) + " on solid " +
                            std::to_string(solid));
  }
  return m.first_face_of_solid[solid] + face;
}

const std::vector<Eigen::Vector3d>& SceneMesh::vertices() const { return impl_->vertices; }
const std::vector<Eigen::Vector3i>& SceneMesh::triangles() const { return impl_->triangles; }
const std::vector<int>& SceneMesh::triangleFaceIds() const { return impl_->triangle_face_ids; }

}  // namespace ferroclimb

#include "ferroclimb/datasets/scene_variants.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <sstream>

#include "ferroclimb/core/errors.h"

// What each family varies (uniform draws; lengths in metres):
// - flat_ground: plate size, start heading (±45°), goal 1..3 m away within ±30° of the heading.
// - wall, ceiling: start height or position, heading on the surface (±30°), goal 0.5..2 m (wall)
//   or 1..3 m (ceiling, 2.2..3 m up) away with a lateral offset.
// - the four concave corners: where the corner is (wall position, ceiling height), how far the
//   start is before it (0.6..0.9 m), how far the goal is beyond it (0.45..0.8 m), lateral offsets.
// - non_steel_gap: where the strip is, its material (wood, aluminium, concrete), its width, start
//   and goal distances from it. Even indices: narrow strips (feasible); odd: strips wider than
//   max_step_m (infeasible by construction).
// - i_beam: flange width and web height, walking 1.5..3 m along the top flange.
// - ship_hull_ribs: rib height (30..60 mm) and spacing, crossing the first rib.
// - rusty_patches: 4..8 condition patches of random kind and size on and beside the climb.
// - tank: radius (3..6 m), azimuth, start height and climb (0.8..2 m) up the side.

namespace ferroclimb {
namespace {

constexpr double kPi = 3.14159265358979323846;

// FNV-1a: a stable hash of the family name, so a (seed, family, index) names one variant on every
// platform.
std::uint64_t stableHash(const std::string& text) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : text) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}

class Draw {
 public:
  Draw(std::uint64_t seed, const std::string& family, int index) {
    std::seed_seq seq{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32),
                      static_cast<std::uint32_t>(stableHash(family)),
                      static_cast<std::uint32_t>(stableHash(family) >> 32),
                      static_cast<std::uint32_t>(index)};
    rng_.seed(seq);
  }
  double uniform(double lo, double hi) {
    return lo + (hi - lo) * std::uniform_real_distribution<double>(0.0, 1.0)(rng_);
  }
  int integer(int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng_); }

 private:
  std::mt19937_64 rng_;
};

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", std::abs(v) < 1e-12 ? 0.0 : v);
  return buf;
}

std::string vec(const Eigen::Vector3d& v) {
  return "[" + num(v.x()) + ", " + num(v.y()) + ", " + num(v.z()) + "]";
}

Eigen::Vector3d deg(const Eigen::Vector3d& rad) { return rad * 180.0 / kPi; }

// Roll, pitch, yaw with R = Rz(yaw)·Ry(pitch)·Rx(roll) (the scene format's convention), also at
// pitch ±90° where roll and yaw are one rotation (roll is then taken as 0).
Eigen::Vector3d rpyFromRotation(const Eigen::Matrix3d& R) {
  const double pitch = std::asin(std::clamp(-R(2, 0), -1.0, 1.0));
  if (std::abs(R(2, 0)) > 1.0 - 1e-9) {
    return {0.0, pitch, std::atan2(-R(0, 1), R(1, 1))};
  }
  return {std::atan2(R(2, 1), R(2, 2)), pitch, std::atan2(R(1, 0), R(0, 0))};
}

struct Patch {
  Eigen::Vector3d center_world;
  double radius_m;
  std::string condition;
};

// Builds the scene text of one variant.
class SceneWriter {
 public:
  SceneWriter(const std::string& name, const std::string& description) {
    out_ << "format: 1\nname: " << name << "\ndescription: " << description
         << "\ngravity: [0.0, 0.0, -9.81]\nsolids:\n";
  }
  void box(const std::string& name, const Eigen::Vector3d& min_world,
           const Eigen::Vector3d& max_world, const std::string& material,
           const std::vector<Patch>& patches = {}) {
    out_ << "  - name: " << name
         << "\n    shape: box\n    center: " << vec(0.5 * (min_world + max_world))
         << "\n    size: " << vec(max_world - min_world) << "\n    material: " << material << "\n";
    writePatches(patches);
  }
  void cylinder(const std::string& name, const Eigen::Vector3d& center_world, double radius_m,
                double length_m, const std::string& material) {
    out_ << "  - name: " << name << "\n    shape: cylinder\n    center: " << vec(center_world)
         << "\n    radius: " << num(radius_m) << "\n    length: " << num(length_m)
         << "\n    material: " << material << "\n";
  }
  void stance(const Eigen::Vector3d& base_world, const Eigen::Matrix3d& R_world_base,
              const std::array<Eigen::Vector3d, kNumLegs>& feet_world) {
    stances_ << "stances:\n  start:\n    base_position: " << vec(base_world)
             << "\n    base_rpy_deg: " << vec(deg(rpyFromRotation(R_world_base)))
             << "\n    feet:\n";
    for (Leg leg : kAllLegs)
      stances_ << "      " << toString(leg) << ": " << vec(feet_world[index(leg)]) << "\n";
  }
  void goal(const Eigen::Vector3d& base_world, const Eigen::Vector3d& n_world) {
    goals_ << "goals:\n  goal:\n    base_position: " << vec(base_world)
           << "\n    base_normal: " << vec(n_world) << "\n    tolerance_m: 0.10\n";
  }
  std::string text() const { return out_.str() + stances_.str() + goals_.str(); }

 private:
  void writePatches(const std::vector<Patch>& patches) {
    if (patches.empty()) return;
    out_ << "    patches:\n";
    for (const Patch& p : patches)
      out_ << "      - {center: " << vec(p.center_world) << ", radius: " << num(p.radius_m)
           << ", condition: " << p.condition << "}\n";
  }
  std::ostringstream out_, stances_, goals_;
};

// The nominal stance on a plane: feet on a stance_length × stance_width rectangle around the
// point `o_world` of the plane (normal n, body forward t), base base_height_m above it.
struct PlaneStance {
  Eigen::Vector3d base_world;
  Eigen::Matrix3d R_world_base;
  std::array<Eigen::Vector3d, kNumLegs> feet_world;
};

PlaneStance planeStance(const SceneVariantConfig& c, const Eigen::Vector3d& o_world,
                        const Eigen::Vector3d& n_world, const Eigen::Vector3d& forward_world) {
  const Eigen::Vector3d n = n_world.normalized();
  const Eigen::Vector3d t = (forward_world - forward_world.dot(n) * n).normalized();
  const Eigen::Vector3d y = n.cross(t);
  PlaneStance s;
  s.R_world_base.col(0) = t;
  s.R_world_base.col(1) = y;
  s.R_world_base.col(2) = n;
  s.base_world = o_world + c.base_height_m * n;
  const double hx = c.stance_length_m / 2, hy = c.stance_width_m / 2;
  s.feet_world[index(Leg::kLF)] = o_world + hx * t + hy * y;
  s.feet_world[index(Leg::kRF)] = o_world + hx * t - hy * y;
  s.feet_world[index(Leg::kLH)] = o_world - hx * t + hy * y;
  s.feet_world[index(Leg::kRH)] = o_world - hx * t - hy * y;
  return s;
}

// Forward direction on a plane turned by `angle_rad` about its normal.
Eigen::Vector3d turned(const Eigen::Vector3d& forward, const Eigen::Vector3d& n, double angle_rad) {
  return Eigen::AngleAxisd(angle_rad, n.normalized()) * forward;
}

struct Built {
  std::string yaml;
  bool feasible = true;
  std::string reason;
  int concave_transitions = 0;
};

Built flatGround(Draw& d, const SceneVariantConfig& c, const std::string& name) {
  const Eigen::Vector3d o(d.uniform(-0.5, 0.5), d.uniform(-0.5, 0.5), 0.0);
  const double heading = d.uniform(-kPi / 4, kPi / 4);
  const double bearing = heading + d.uniform(-kPi / 6, kPi / 6);
  const double distance = d.uniform(1.0, 3.0);
  const Eigen::Vector3d n = Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d goal =
      o + Eigen::Vector3d(distance * std::cos(bearing), distance * std::sin(bearing), 0.0);
  const double margin = d.uniform(1.0, 1.5);
  SceneWriter w(name, "steel floor plate, walking " + num(distance) + " m");
  const Eigen::Vector3d lo = goal.cwiseMin(o).array() - margin;
  const Eigen::Vector3d hi = goal.cwiseMax(o).array() + margin;
  w.box("floor", {lo.x(), lo.y(), -0.02}, {hi.x(), hi.y(), 0.0}, "steel");
  const PlaneStance s = planeStance(c, o, n, turned(Eigen::Vector3d::UnitX(), n, heading));
  w.stance(s.base_world, s.R_world_base, s.feet_world);
  w.goal(goal + c.base_height_m * n, n);
  return {w.text(), true, "one steel plane", 0};
}

Built wall(Draw& d, const SceneVariantConfig& c, const std::string& name) {
  const Eigen::Vector3d n = -Eigen::Vector3d::UnitX();
  const double z0 = d.uniform(0.8, 1.5), y0 = d.uniform(-0.5, 0.5);
  const double climb = d.uniform(0.5, 2.0), dy = d.uniform(-0.5, 0.5);
  const double heading = d.uniform(-kPi / 6, kPi / 6);
  SceneWriter w(name, "steel wall, climbing " + num(climb) + " m");
  w.box("wall", {0.0, -2.5, 0.0}, {0.02, 2.5, z0 + climb + 1.2}, "steel");
  w.box("floor", {-3.0, -2.5, -0.02}, {0.0, 2.5, 0.0}, "concrete");
  const PlaneStance s =
      planeStance(c, {0.0, y0, z0}, n, turned(Eigen::Vector3d::UnitZ(), n, heading));
  w.stance(s.base_world, s.R_world_base, s.feet_world);
  w.goal(Eigen::Vector3d(0.0, y0 + dy, z0 + climb) + c.base_height_m * n, n);
  return {w.text(), true, "one steel plane", 0};
}

Built ceiling(Draw& d, const SceneVariantConfig& c, const std::string& name) {
  const Eigen::Vector3d n = -Eigen::Vector3d::UnitZ();
  const double h = d.uniform(2.2, 3.0), y0 = d.uniform(-0.4, 0.4);
  const double distance = d.uniform(1.0, 3.0), dy = d.uniform(-0.4, 0.4);
  const double heading = d.uniform(-kPi / 6, kPi / 6);
  SceneWriter w(name, "steel ceiling " + num(h) + " m up, walking " + num(distance) + " m");
  w.box("ceiling", {-1.5, -2.0, h}, {distance + 1.5, 2.0, h + 0.02}, "steel");
  w.box("floor", {-1.5, -2.0, -0.02}, {distance + 1.5, 2.0, 0.0}, "concrete");
  const PlaneStance s =
      planeStance(c, {0.0, y0, h}, n, turned(Eigen::Vector3d::UnitX(), n, heading));
  w.stance(s.base_world, s.R_world_base, s.feet_world);
  w.goal(Eigen::Vector3d(distance, y0 + dy, h) + c.base_height_m * n, n);
  return {w.text(), true, "one steel plane", 0};
}

Built groundToWall(Draw& d, const SceneVariantConfig& c, const std::string& name) {
  const double xw = d.uniform(1.2, 2.0), hw = d.uniform(2.0, 3.0);
  const double before = d.uniform(0.6, 0.9), up = d.uniform(0.45, 0.8);
  const double y0 = d.uniform(-0.3, 0.3), dy = d.uniform(-0.2, 0.2);
  SceneWriter w(name, "steel floor meeting a steel wall " + num(xw) + " m ahead");
  w.box("floor", {xw - before - 1.2, -1.5, -0.02}, {xw + 0.02, 1.5, 0.0}, "steel");
  w.box("wall", {xw, -1.5, 0.0}, {xw + 0.02, 1.5, hw}, "steel");
  const PlaneStance s =
      planeStance(c, {xw - before, y0, 0.0}, Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitX());
  w.stance(s.base_world, s.R_world_base, s.feet_world);
  w.goal({xw - c.base_height_m, y0 + dy, up}, -Eigen::Vector3d::UnitX());
  return {w.text(), true, "steel on both sides of the corner", 1};
}

Built wallToCeiling(Draw& d, const SceneVariantConfig& c, const std::string& name) {
  const double hc = d.uniform(2.0, 3.0);
  const double below = d.uniform(0.6, 0.9), out = d.uniform(0.45, 0.8);
  const double y0 = d.uniform(-0.3, 0.3), dy = d.uniform(-0.2, 0.2);
  SceneWriter w(name, "steel wall meeting a steel ceiling " + num(hc) + " m up");
  w.box("wall", {0.0, -1.5, 0.0}, {0.02, 1.5, hc}, "steel");
  w.box("ceiling", {-out - 1.2, -1.5, hc}, {0.02, 1.5, hc + 0.02}, "steel");
  w.box("floor", {-out - 1.2, -1.5, -0.02}, {0.0, 1.5, 0.0}, "concrete");
  const PlaneStance s =
      planeStance(c, {0.0, y0, hc - below}, -Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitZ());
  w.stance(s.base_world, s.R_world_base, s.feet_world);
  w.goal({-out, y0 + dy, hc - c.base_height_m}, -Eigen::Vector3d::UnitZ());
  return {w.text(), true, "steel on both sides of the corner", 1};
}

Built ceilingToWall(Draw& d, const SceneVariantConfig& c, const std::string& name) {
  const double hc = d.uniform(2.0, 3.0);
  const double before = d.uniform(0.6, 0.9), down = d.uniform(0.45, 0.8);
  const double y0 = d.uniform(-0.3, 0.3), dy = d.uniform(-0.2, 0.2);
  SceneWriter w(name, "steel ceiling " + num(hc) + " m up meeting a steel wall");
  w.box("ceiling", {-before - 1.2, -1.5, hc}, {0.02, 1.5, hc + 0.02}, "steel");
  w.box("wall", {0.0, -1.5, 0.0}, {0.02, 1.5, hc}, "steel");
  w.box("floor", {-before - 1.2, -1.5, -0.02}, {0.0, 1.5, 0.0}, "concrete");
  const PlaneStance s =
      planeStance(c, {-before, y0, hc}, -Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitX());
  w.stance(s.base_world, s.R_world_base, s.feet_world);
  w.goal({-c.base_height_m, y0 + dy, hc - down}, -Eigen::Vector3d::UnitX());
  return {w.text(), true, "steel on both sides of the corner", 1};
}

Built wallToGround(Draw& d, const SceneVariantConfig& c, const std::string& name) {
  const double xw = d.uniform(1.2, 2.0), hw = d.uniform(2.0, 3.0);
  const double above = d.uniform(0.6, 0.9), out = d.uniform(0.45, 0.8);
  const double y0 = d.uniform(-0.3, 0.3), dy = d.uniform(-0.2, 0.2);
  SceneWriter w(name, "steel wall meeting a steel floor, climbing down from " + num(above) + " m");
  w.box("floor", {xw - out - 1.2, -1.5, -0.02}, {xw + 0.02, 1.5, 0.0}, "steel");
  w.box("wall", {xw, -1.5, 0.0}, {xw + 0.02, 1.5, hw}, "steel");
  const PlaneStance s =
      planeStance(c, {xw, y0, above}, -Eigen::Vector3d::UnitX(), -Eigen::Vector3d::UnitZ());
  w.stance(s.base_world, s.R_world_base, s.feet_world);
  w.goal({xw - out, y0 + dy, c.base_height_m}, Eigen::Vector3d::UnitZ());
  return {w.text(), true, "steel on both sides of the corner", 1};
}

Built floorWallCeiling(Draw& d, const SceneVariantConfig& c, const std::string& name) {
  const double xw = d.uniform(1.2, 2.0), hc = d.uniform(1.3, 1.9);
  const double before = d.uniform(0.6, 0.9), out = d.uniform(0.45, 0.8);
  const double y0 = d.uniform(-0.3, 0.3), dy = d.uniform(-0.2, 0.2);
  SceneWriter w(name, "steel floor, wall " + num(xw) + " m ahead and ceiling " + num(hc) + " m up");
  const double x0 = std::min(xw - before, xw - out) - 1.2;
  w.box("floor", {x0, -1.5, -0.02}, {xw + 0.02, 1.5, 0.0}, "steel");
  w.box("wall", {xw, -1.5, 0.0}, {xw + 0.02, 1.5, hc}, "steel");
  w.box("ceiling", {x0, -1.5, hc}, {xw + 0.02, 1.5, hc + 0.02}, "steel");
  const PlaneStance s =
      planeStance(c, {xw - before, y0, 0.0}, Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitX());
  w.stance(s.base_world, s.R_world_base, s.feet_world);
  w.goal({xw - out, y0 + dy, hc - c.base_height_m}, -Eigen::Vector3d::UnitZ());
  return {w.text(), true, "steel on every side of both corners", 2};
}

Built nonSteelGap(Draw& d, const SceneVariantConfig& c, const std::string& name, int index) {
  const Eigen::Vector3d n = -Eigen::Vector3d::UnitX();
  const bool feasible = index % 2 == 0;
  const double width = feasible ? d.uniform(0.04, c.max_feasible_gap_m)
                                : d.uniform(c.max_step_m + 0.02, c.max_step_m + 0.3);
  const char* materials[] = {"wood", "aluminium", "concrete"};
  const std::string material = materials[d.integer(0, 2)];
  const double zs = d.uniform(1.2, 2.0);  // lower edge of the strip
  // Base below the strip and above it: the front (hind) feet keep at least 0.1 m from it.
  const double below = d.uniform(c.stance_length_m / 2 + 0.1, c.stance_length_m / 2 + 0.45);
  const double above = d.uniform(c.stance_length_m / 2 + 0.1, c.stance_length_m / 2 + 0.45);
  const double y0 = d.uniform(-0.4, 0.4), dy = d.uniform(-0.3, 0.3);
  const double top = zs + width + above + 1.0;
  SceneWriter w(name, "steel wall crossed by a " + num(width) + " m " + material + " strip");
  w.box("steel_below", {0.0, -2.0, 0.0}, {0.02, 2.0, zs}, "steel");
  w.box("strip", {0.0, -2.0, zs}, {0.02, 2.0, zs + width}, material);
  w.box("steel_above", {0.0, -2.0, zs + width}, {0.02, 2.0, top}, "steel");
  w.box("floor", {-3.0, -2.0, -0.02}, {0.0, 2.0, 0.0}, "concrete");
  const PlaneStance s = planeStance(c, {0.0, y0, zs - below}, n, Eigen::Vector3d::UnitZ());
  w.stance(s.base_world, s.R_world_base, s.feet_world);
  w.goal(Eigen::Vector3d(0.0, y0 + dy, zs + width + above) + c.base_height_m * n, n);
  const std::string strip = num(width) + " m " + material + " strip";
  return {w.text(), feasible,
          feasible ? strip + ", narrower than a crawl step (" + num(c.max_feasible_gap_m) + " m)"
                   : strip + " spans the wall and is wider than any foot can move in one swing (" +
                         num(c.max_step_m) + " m)",
          0};
}

Built iBeam(Draw& d, const SceneVariantConfig& c, const std::string& name) {
  const double flange = d.uniform(0.74, 0.9), web = d.uniform(0.8, 1.4);
  const double x0 = d.uniform(0.4, 0.8), distance = d.uniform(1.5, 3.0);
  const double length = x0 + distance + d.uniform(0.8, 1.5);
  const double top = 0.03 + web + 0.03;
  SceneWriter w(name, "steel I-beam with a " + num(flange) + " m flange " + num(top) +
                          " m up, walking along its top");
  w.box("bottom_flange", {0.0, -flange / 2, 0.0}, {length, flange / 2, 0.03}, "steel");
  w.box("web", {0.0, -0.01, 0.03}, {length, 0.01, 0.03 + web}, "steel");
  w.box("top_flange", {0.0, -flange / 2, 0.03 + web}, {length, flange / 2, top}, "steel");
  w.box("floor", {-1.0, -1.5, -0.02}, {length + 1.0, 1.5, 0.0}, "concrete");
  const PlaneStance s =
      planeStance(c, {x0, 0.0, top}, Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitX());
  w.stance(s.base_world, s.R_world_base, s.feet_world);
  w.goal({x0 + distance, 0.0, top + c.base_height_m}, Eigen::Vector3d::UnitZ());
  return {w.text(), true, "the flange is wider than the stance", 0};
}

Built shipHullRibs(Draw& d, const SceneVariantConfig& c, const std::string& name) {
  const double rib_height = d.uniform(0.03, 0.06), spacing = d.uniform(0.8, 1.2);
  const double x1 = 1.0;
  const double before = d.uniform(c.stance_length_m / 2 + 0.15, c.stance_length_m / 2 + 0.45);
  const double beyond = d.uniform(c.stance_length_m / 2 + 0.15, c.stance_length_m / 2 + 0.4);
  const double y0 = d.uniform(-0.3, 0.3);
  const double end = x1 + 2 * spacing + 1.0;
  std::vector<Patch> seams;
  for (int k = 0; k < 2; ++k)
    for (double side : {-0.026, 0.026})
      for (double y : {y0 - c.stance_width_m / 2, y0 + c.stance_width_m / 2})
        seams.push_back({{x1 + k * spacing + side, y, 0.0}, 0.04, "weld_seam"});
  SceneWriter w(name, "hull plate with " + num(rib_height) + " m flat bars every " + num(spacing) +
                          " m, crossing the first");
  // 20 mm thick like the other plates (the stored scene's 15 mm plate puts its top and bottom faces
  // within one 2 cm map voxel, where a foot's nearest voxel may be the bottom face's).
  w.box("hull_plate", {x1 - before - 1.0, -1.5, -0.02}, {end, 1.5, 0.0}, "steel", seams);
  for (int k = 0; k < 2; ++k) {
    const double x = x1 + k * spacing;
    w.box("rib_" + std::to_string(k + 1), {x - 0.006, -1.194, 0.0}, {x + 0.006, 1.194, rib_height},
          "steel");
  }
  w.box("side_girder_left", {x1 - before - 1.0, 1.194, 0.0}, {end, 1.206, 0.2}, "steel");
  w.box("side_girder_right", {x1 - before - 1.0, -1.206, 0.0}, {end, -1.194, 0.2}, "steel");
  const PlaneStance s =
      planeStance(c, {x1 - before, y0, 0.0}, Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitX());
  w.stance(s.base_world, s.R_world_base, s.feet_world);
  w.goal({x1 + beyond, y0, c.base_height_m}, Eigen::Vector3d::UnitZ());
  return {w.text(), true, "steel throughout; the bar is lower than the belly (0.07 m)", 0};
}

Built rustyPatches(Draw& d, const SceneVariantConfig& c, const std::string& name) {
  const Eigen::Vector3d n = -Eigen::Vector3d::UnitX();
  const double z0 = d.uniform(0.8, 1.2), climb = d.uniform(1.5, 2.5), y0 = d.uniform(-0.3, 0.3);
  const PlaneStance s = planeStance(c, {0.0, y0, z0}, n, Eigen::Vector3d::UnitZ());
  const char* conditions[] = {"rust", "paint", "dirt", "crack", "weld_seam"};
  std::vector<Patch> patches;
  const int count = d.integer(4, 8);
  for (int tries = 0; static_cast<int>(patches.size()) < count && tries < 200; ++tries) {
    const Patch p{{0.0, y0 + d.uniform(-0.5, 0.5), d.uniform(z0 + 0.3, z0 + climb + 0.3)},
                  d.uniform(0.06, 0.2),
                  conditions[d.integer(0, 4)]};
    bool clear = true;  // the start's feet stay on bare steel
    for (const auto& f : s.feet_world)
      clear = clear && (f - p.center_world).norm() > p.radius_m + 0.05;
    if (clear) patches.push_back(p);
  }
  SceneWriter w(name, "corroded steel wall with " + std::to_string(patches.size()) +
                          " condition patches along a " + num(climb) + " m climb");
  w.box("wall", {0.0, -1.5, 0.0}, {0.02, 1.5, z0 + climb + 1.2}, "steel", patches);
  w.box("floor", {-3.0, -1.5, -0.02}, {0.0, 1.5, 0.0}, "concrete");
  w.stance(s.base_world, s.R_world_base, s.feet_world);
  w.goal(Eigen::Vector3d(0.0, y0, z0 + climb) + c.base_height_m * n, n);
  return {w.text(), true, "steel throughout; patches only lower the hold", 0};
}

Built tank(Draw& d, const SceneVariantConfig& c, const std::string& name) {
  const double radius = d.uniform(3.0, 6.0), azimuth = d.uniform(-kPi, kPi);
  const double z0 = d.uniform(0.8, 1.4), climb = d.uniform(0.8, 2.0);
  const Eigen::Vector3d radial(std::cos(azimuth), std::sin(azimuth), 0.0);
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  // The nominal stance on the tangent plane, its feet projected radially onto the side.
  PlaneStance s = planeStance(c, radius * radial + z0 * up, radial, up);
  for (auto& f : s.feet_world) {
    const Eigen::Vector2d h = f.head<2>().normalized() * radius;
    f.head<2>() = h;
  }
  SceneWriter w(name, "steel tank of radius " + num(radius) + " m, climbing " + num(climb) +
                          " m up its side");
  // As tall as the climb needs and a floor only around the robot: a full 6 m tank standing on a
  // floor around it takes a true-surface map of 20 s to build.
  const double height = z0 + climb + 1.2;
  w.cylinder("tank", {0.0, 0.0, height / 2}, radius, height, "steel");
  const Eigen::Vector3d under = (radius + 0.5) * radial;
  w.box("floor", {under.x() - 1.5, under.y() - 1.5, -0.02}, {under.x() + 1.5, under.y() + 1.5, 0.0},
        "concrete");
  w.stance(s.base_world, s.R_world_base, s.feet_world);
  w.goal((radius + c.base_height_m) * radial + (z0 + climb) * up, radial);
  return {w.text(), true, "steel throughout", 0};
}

}  // namespace

SceneVariantConfig SceneVariantConfig::forRobot(const RobotModel& robot) {
  SceneVariantConfig c;
  const LegGeometry& g = robot.legGeometry();
  c.base_height_m = robot.nominalHeight_m();
  const auto feet = robot.nominalFeet_base();
  c.stance_length_m = feet[index(Leg::kLF)].x() - feet[index(Leg::kLH)].x();
  c.stance_width_m = feet[index(Leg::kLF)].y() - feet[index(Leg::kRF)].y();
  c.max_step_m = 2.0 * (g.coxa_length_m + g.femur_length_m +
                        g.tibia_length_m * std::sin(g.ankle_tilt_limit_rad));
  return c;
}

const std::vector<std::string>& sceneVariantFamilies() {
  static const std::vector<std::string> families = {
      "flat_ground",     "wall",           "ceiling",           "ground_to_wall", "wall_to_ceiling",
      "ceiling_to_wall", "wall_to_ground", "non_steel_gap",     "i_beam",         "ship_hull_ribs",
      "rusty_patches",   "tank",           "floor_wall_ceiling"};
  return families;
}

bool isSceneVariantFamily(const std::string& family) {
  for (const auto& f : sceneVariantFamilies())
    if (f == family) return true;
  return false;
}

SceneVariant makeSceneVariant(const std::string& family, std::uint64_t seed, int index,
                              const SceneVariantConfig& config) {
  if (!isSceneVariantFamily(family)) {
    std::string known;
    for (const auto& f : sceneVariantFamilies()) known += (known.empty() ? "" : ", ") + f;
    throw InputError("scene variants: unknown family '" + family + "' (expected one of " + known +
                     ")");
  }
  if (index < 0) throw InputError("scene variants: the index must not be negative");
  Draw d(seed, family, index);
  const std::string name = family + "_variant_" + std::to_string(index);
  Built b;
  if (family == "flat_ground") b = flatGround(d, config, name);
  if (family == "wall") b = wall(d, config, name);
  if (family == "ceiling") b = ceiling(d, config, name);
  if (family == "ground_to_wall") b = groundToWall(d, config, name);
  if (family == "wall_to_ceiling") b = wallToCeiling(d, config, name);
  if (family == "ceiling_to_wall") b = ceilingToWall(d, config, name);
  if (family == "wall_to_ground") b = wallToGround(d, config, name);
  if (family == "floor_wall_ceiling") b = floorWallCeiling(d, config, name);
  if (family == "non_steel_gap") b = nonSteelGap(d, config, name, index);
  if (family == "i_beam") b = iBeam(d, config, name);
  if (family == "ship_hull_ribs") b = shipHullRibs(d, config, name);
  if (family == "rusty_patches") b = rustyPatches(d, config, name);
  if (family == "tank") b = tank(d, config, name);
  SceneVariant v;
  v.yaml = "# Generated: variant " + std::to_string(index) + " of the " + family +
           " family, seed " + std::to_string(seed) + ". " +
           (b.feasible ? "Feasible" : "Infeasible") + ": " + b.reason + ".\n" + b.yaml;
  v.scene = parseScene(v.yaml, name + " (seed " + std::to_string(seed) + ")");
  v.family = family;
  v.index = index;
  v.seed = seed;
  v.feasible = b.feasible;
  v.reason = b.reason;
  v.concave_transitions = b.concave_transitions;
  return v;
}

}  // namespace ferroclimb

#include "plan_json.h"

#include <cmath>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>

#include "ferroclimb/core/errors.h"
#include "ferroclimb/core/pad_landing.h"
#include "json_output.h"

namespace ferroclimb::apps {
namespace {

Eigen::Vector3d vec(const nlohmann::json& j, const std::string& file, const std::string& key) {
  if (!j.is_array() || j.size() != 3) throw InputError(file + ": " + key + ": expected [x, y, z]");
  return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>()};
}

Eigen::Isometry3d pose(const nlohmann::json& j, const std::string& file, const std::string& key) {
  const auto& q = j.at("base_quaternion_wxyz");
  if (!q.is_array() || q.size() != 4) throw InputError(file + ": " + key + ": bad quaternion");
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(q[0], q[1], q[2], q[3]).normalized().toRotationMatrix();
  T.translation() = vec(j.at("base_position"), file, key + ".base_position");
  return T;
}

Foothold foot(const nlohmann::json& j, const std::string& file, const std::string& key) {
  Foothold f;
  f.p_world = vec(j.at("p"), file, key + ".p");
  f.n_world = vec(j.at("normal"), file, key + ".normal").normalized();
  f.surface_id = j.value("surface_id", -1);
  f.quality = j.value("quality", 1.0);
  return f;
}

// The stance's joint angles from an optional "joints" object ({"LF":[yaw, pitch, knee], ...});
// NaN where the file has none (sim then solves the leg IK).
void joints(const nlohmann::json& j, const std::string& file, const std::string& key,
            PlanStance* s) {
  for (Leg l : kAllLegs) s->q[index(l)].setConstant(std::numeric_limits<double>::quiet_NaN());
  if (!j.contains("joints")) return;
  for (Leg l : kAllLegs) {
    s->q[index(l)] = vec(j.at("joints").at(toString(l)), file, key + ".joints." + toString(l));
  }
}

}  // namespace

PlanFile readPlanFile(const std::string& path) {
  nlohmann::json j;
  {
    std::ifstream in(path);
    if (!in) throw InputError(path + ": cannot read the plan");
    try {
      in >> j;
    } catch (const std::exception& e) {
      throw InputError(path + ": not JSON (" + e.what() + ")");
    }
  }
  PlanFile out;
  FootholdPlan& plan = out.plan;
  try {
    if (j.at("status") != "found")
      throw InputError(path + ": status is " + j.at("status").dump() + ", no plan to check");
    out.scene = j.at("scene").get<std::string>();
    PlanStance s;
    s.T_world_base = pose(j.at("start"), path, "start");
    for (Leg l : kAllLegs)
      s.feet[index(l)] = foot(j.at("start").at("feet").at(toString(l)), path, "start.feet");
    joints(j.at("start"), path, "start", &s);
    plan.stances.push_back(s);
    for (const auto& js : j.at("steps")) {
      PlanStep st;
      const auto leg = legFromString(js.at("leg").get<std::string>());
      if (!leg) throw InputError(path + ": steps: unknown leg " + js.at("leg").dump());
      st.leg = *leg;
      st.from = plan.stances.back().feet[index(*leg)];
      st.to.p_world = vec(js.at("to"), path, "steps.to");
      st.to.n_world = vec(js.at("normal"), path, "steps.normal").normalized();
      st.to.surface_id = js.value("surface_id", -1);
      st.to.quality = js.value("quality", 1.0);
      st.T_world_base = pose(js.at("body"), path, "steps.body");
      st.swing_clearance_m = js.value("swing_clearance_m", 0.0);
      st.magnetise_before_shift = js.value("magnetise_before_shift", false);
      if (!std::isfinite(st.swing_clearance_m) || st.swing_clearance_m < 0.0 ||
          st.swing_clearance_m > 0.5)
        throw InputError(path + ": steps: swing_clearance_m must be in [0, 0.5] m");
      plan.steps.push_back(st);
      PlanStance next = plan.stances.back();
      next.T_world_base = st.T_world_base;
      next.feet[index(*leg)] = st.to;
      joints(js, path, "steps", &next);
      plan.stances.push_back(next);
    }
    plan.T_world_base_final = pose(j.at("final"), path, "final");
    plan.swing_clearance_m = j.value("swing_clearance_m", 0.05);
    if (!std::isfinite(plan.swing_clearance_m) || plan.swing_clearance_m <= 0.0 ||
        plan.swing_clearance_m > 0.5)
      throw InputError(path + ": swing_clearance_m must be in (0, 0.5] m");
    const auto& g = j.at("goal");
    out.goal = PlanGoal{vec(g.at("base_position"), path, "goal.base_position"),
                        vec(g.at("base_normal"), path, "goal.base_normal"),
                        g.at("tolerance_m").get<double>()};
  } catch (const nlohmann::json::exception& e) {
    throw InputError(path + ": not a plan (" + e.what() + ")");
  }
  return out;
}

namespace {

nlohmann::json quatJson(const Eigen::Matrix3d& R) {
  const Eigen::Quaterniond q(R);
  return nlohmann::json::array({q.w(), q.x(), q.y(), q.z()});
}

nlohmann::json poseJson(const Eigen::Isometry3d& T) {
  return {{"base_position", toJson(Eigen::Vector3d(T.translation()))},
          {"base_quaternion_wxyz", quatJson(T.linear())}};
}

/// {"LF":[yaw, pitch, knee], ...}; null when any is not finite.
nlohmann::json jointsJson(const PlanStance& s) {
  nlohmann::json out = nlohmann::json::object();
  for (Leg l : kAllLegs) {
    if (!s.q[index(l)].allFinite()) return nullptr;
    out[toString(l)] = toJson(s.q[index(l)]);
  }
  return out;
}

nlohmann::json footJson(const Foothold& f) {
  return {{"p", toJson(f.p_world)},
          {"normal", toJson(f.n_world)},
          {"surface_id", f.surface_id},
          {"quality", f.quality}};
}

/// Tilt the pad of `s` lands with, tibia against the surface normal at the touchdown short of the
/// foothold (core/pad_landing.h), the step's body pose, on the IK branch the plan stands on (the
/// leg's joints in the stance after the step, `q_after`); NaN where the leg does not reach it.
double landingTilt_rad(const RobotModel& robot, const PlanStep& s, const Eigen::Vector3d& q_after) {
  const PadLanding landing = padLanding(robot.leg(s.leg), s.T_world_base, s.to.p_world,
                                        s.to.n_world, robot.magnet().pad_radius_m, q_after);
  return landing.ok ? landing.tilt_rad : std::numeric_limits<double>::quiet_NaN();
}

}  // namespace

nlohmann::json planJson(const PlanResult& r, const PlanRequest& req, const std::string& scene,
                        const RobotModel& robot) {
  nlohmann::json steps = nlohmann::json::array();
  for (size_t k = 0; k < r.plan.steps.size(); ++k) {
    const PlanStep& s = r.plan.steps[k];
    steps.push_back(
        {{"leg", toString(s.leg)},
         {"to", toJson(s.to.p_world)},
         {"normal", toJson(s.to.n_world)},
         {"surface_id", s.to.surface_id},
         {"quality", s.to.quality},
         {"body", poseJson(s.T_world_base)},
         {"stability_margin", s.stability_margin},
         {"adhesion_margin", s.adhesion_margin},
         {"tilt_margin_rad", s.tilt_margin_rad},
         {"landing_tilt_rad", landingTilt_rad(robot, s, r.plan.stances[k + 1].q[index(s.leg)])}});
    const nlohmann::json q = jointsJson(r.plan.stances[k + 1]);
    if (!q.is_null()) steps.back()["joints"] = q;
    if (s.swing_clearance_m > 0.0) steps.back()["swing_clearance_m"] = s.swing_clearance_m;
    if (s.magnetise_before_shift) steps.back()["magnetise_before_shift"] = true;
  }
  const bool found = r.status == PlanStatus::kFound;
  nlohmann::json start = poseJson(req.start.T_world_base);
  nlohmann::json feet = nlohmann::json::object();
  for (Leg l : kAllLegs) feet[toString(l)] = footJson(req.start.feet[index(l)]);
  start["feet"] = feet;
  if (found && !r.plan.stances.empty()) {
    const nlohmann::json q = jointsJson(r.plan.stances.front());
    if (!q.is_null()) start["joints"] = q;
  }
  nlohmann::json out = {{"status", toString(r.status)},
                        {"message", r.message},
                        {"scene", scene},
                        {"steps", found ? steps : nlohmann::json::array()},
                        {"metrics",
                         {{"steps", found ? r.plan.steps.size() : 0},
                          {"planning_time_s", r.planning_time_s},
                          {"body_path_time_s", r.body_path_time_s},
                          {"body_paths", r.body_paths},
                          {"body_path_iterations", r.body_path_iterations},
                          {"search_expansions", r.search.expansions},
                          {"footholds_checked", r.search.candidates_checked},
                          {"wall_clock_guard", r.wall_clock_guard},
                          {"min_adhesion_margin", found ? r.plan.minAdhesionMargin() : 0.0},
                          {"min_stability_margin", found ? r.plan.minStabilityMargin() : 0.0},
                          {"rejected_candidates", r.rejected.size()}}},
                        {"start", start},
                        {"goal",
                         {{"base_position", toJson(req.goal_position_world)},
                          {"base_normal", toJson(req.goal_normal_world)},
                          {"tolerance_m", req.goal_tolerance_m}}},
                        {"swing_clearance_m", r.plan.swing_clearance_m}};
  if (found) out["final"] = poseJson(r.plan.T_world_base_final);
  return out;
}

}  // namespace ferroclimb::apps

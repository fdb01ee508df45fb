#include "sim_report.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>

namespace ferroclimb::apps {

nlohmann::json simReportJson(const SimRunResult& r, const std::string& scene_file) {
  std::vector<double> iterations(r.mpc_iterations.begin(), r.mpc_iterations.end());
  nlohmann::json mpc = {
      {"solves", r.mpc_solve_ms.size()},
      {"median_solve_ms", r.mpcSolvePercentile_ms(0.5)},
      {"p99_solve_ms", r.mpcSolvePercentile_ms(0.99)},
      {"max_solve_ms", r.mpc_solve_ms.empty()
                           ? 0.0
                           : *std::max_element(r.mpc_solve_ms.begin(), r.mpc_solve_ms.end())},
      {"mean_iterations",
       iterations.empty()
           ? 0.0
           : std::accumulate(iterations.begin(), iterations.end(), 0.0) / iterations.size()},
      {"failures", r.mpc_failures},
      {"restarts", r.mpc_restarts},
      {"latency_mode", toString(r.mpc_latency)},
      {"latency_ms", r.mpc_latency == SimLatency::kFixed ? r.mpc_fixed_latency_ms
                                                         : r.mpcLatencyPercentile_ms(0.5)},
      {"p99_latency_ms", r.mpcLatencyPercentile_ms(0.99)},
      {"time_limit_ms", r.mpc_time_limit_ms},
      {"late_solves", r.mpc_late_solves},
      {"median_compute_ms", r.mpcComputePercentile_ms(0.5)},
      {"p99_compute_ms", r.mpcComputePercentile_ms(0.99)},
      {"compute_over_time_limit", r.mpc_compute_over_limit}};
  const EstimateErrors& e = r.estimate;
  nlohmann::json estimate = {{"state", toString(r.state)},
                             {"sensors", r.robot_sensors ? "robot" : "exact"},
                             {"position_error_final_m", e.position_error_final_m},
                             {"position_error_rms_m", e.position_error_rms_m},
                             {"position_error_max_m", e.position_error_max_m},
                             {"orientation_error_final_deg", e.orientation_error_final_deg},
                             {"orientation_error_rms_deg", e.orientation_error_rms_deg},
                             {"orientation_error_max_deg", e.orientation_error_max_deg},
                             {"normal_error_max_m", e.normal_error_max_m},
                             {"tilt_error_max_deg", e.tilt_error_max_deg},
                             {"heading_error_final_deg", e.heading_error_final_deg},
                             {"yaw_error_final_deg", e.yaw_error_final_deg},
                             {"drift_per_m", e.drift_per_m},
                             {"slips_rejected", e.slips_rejected},
                             {"gate_refusals", e.gate_refusals},
                             {"force_refusals", e.force_refusals},
                             {"median_update_us", e.updatePercentile_us(0.5)},
                             {"p99_update_us", e.updatePercentile_us(0.99)}};
  return {{"success", r.success},
          {"scene", r.scene},
          {"state", toString(r.state)},
          {"estimate", estimate},
          {"scene_file", scene_file},
          {"controller", toString(r.controller)},
          {"payload_kg", r.payload_kg},
          {"sim_time_s", r.sim_time_s},
          {"wall_time_s", r.wall_time_s},
          {"distance_m", r.distance_m},
          {"mean_speed_mps", r.mean_speed_mps},
          {"path_length_m", r.path_length_m},
          {"progress_m", r.progress_m},
          {"progress_fraction", r.progress_fraction},
          {"fell", r.fell},
          {"goal_reached", r.goal_reached},
          {"failure", r.failure},
          {"steps", r.steps_completed},
          {"releases_refused", r.releases_refused},
          {"mpc", mpc},
          {"max_normal_pull_N", r.max_normal_pull_N},
          {"max_joint_torque_Nm", r.max_joint_torque_Nm},
          {"max_joint_speed_rad_s", r.max_joint_speed_rad_s},
          {"max_commanded_joint_speed_rad_s", r.max_commanded_joint_speed_rad_s},
          {"max_commanded_torque_Nm", r.max_commanded_torque_Nm},
          {"commands_over_speed_limit", r.commands_over_speed_limit},
          {"commands_over_torque_limit", r.commands_over_torque_limit},
          {"rms_base_position_error_m", r.rms_base_position_error_m},
          {"max_base_position_error_m", r.max_base_position_error_m}};
}

std::string simTraceCsv(const SimRunResult& r) {
  std::ostringstream out;
  out << "t_s,x_m,y_m,z_m,x_ref_m,y_ref_m,z_ref_m,x_est_m,y_est_m,z_est_m,qw,qx,qy,qz";
  for (Leg leg : kAllLegs) {
    const std::string l = toString(leg);
    out << "," << l << "_x_m," << l << "_y_m," << l << "_z_m," << l << "_contact," << l
        << "_stance," << l << "_normal_N," << l << "_tangential_N," << l << "_capacity_N," << l
        << "_pad_tilt_deg";
  }
  for (int j = 0; j < kNumJoints; ++j) out << ",tau" << j << "_Nm";
  for (int j = 0; j < kNumJoints; ++j) out << ",dq" << j << "_rad_s";
  for (int j = 0; j < kNumJoints; ++j) out << ",q" << j << "_rad";
  out << "\n";
  for (const SimSample& s : r.samples) {
    out << s.t_s << "," << s.p_world_base.x() << "," << s.p_world_base.y() << ","
        << s.p_world_base.z() << "," << s.p_world_base_ref.x() << "," << s.p_world_base_ref.y()
        << "," << s.p_world_base_ref.z() << "," << s.p_world_base_est.x() << ","
        << s.p_world_base_est.y() << "," << s.p_world_base_est.z() << "," << s.q_world_base.w()
        << "," << s.q_world_base.x() << "," << s.q_world_base.y() << "," << s.q_world_base.z();
    for (const FootSample& f : s.feet) {
      out << "," << f.p_world_foot.x() << "," << f.p_world_foot.y() << "," << f.p_world_foot.z()
          << "," << f.contact << "," << f.planned_stance << "," << f.normal_N << ","
          << f.tangential_N << "," << f.capacity_N << ",";
      if (std::isfinite(f.pad_tilt_rad)) out << f.pad_tilt_rad * 180.0 / M_PI;
    }
    for (double v : s.tau_Nm) out << "," << v;
    for (double v : s.dq_rad_s) out << "," << v;
    for (double v : s.q_rad) out << "," << v;
    out << "\n";
  }
  return out.str();
}

}  // namespace ferroclimb::apps

#pragma once
// report.json and trace.csv of a closed-loop run (`ferroclimb sim`, and the walk inside a
// `ferroclimb climb`): ARCHITECTURE.md keeps their keys stable.

#include <nlohmann/json.hpp>
#include <string>

#include "ferroclimb/closed_loop/sim_run.h"

namespace ferroclimb::apps {

/// The run's report (success, distances, MPC timing, the estimate's errors, limits).
nlohmann::json simReportJson(const SimRunResult& r, const std::string& scene_file);
/// Every recorded sample as CSV (one row per sample), for tools that plot or replay runs.
std::string simTraceCsv(const SimRunResult& r);

}  // namespace ferroclimb::apps

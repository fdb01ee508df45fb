#include "variant_bench_options.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

#include "ferroclimb/core/errors.h"
#include "ferroclimb/datasets/scene_variants.h"

namespace ferroclimb::bench {

double parseBenchNumber(const std::string& bench, const std::string& flag,
                        const std::string& text) {
  try {
    size_t used = 0;
    const double v = std::stod(text, &used);
    if (used == text.size() && std::isfinite(v)) return v;
  } catch (const std::exception&) {
  }
  throw InputError("bench " + bench + ": " + flag + " needs a number, got '" + text + "'");
}

bool parseVariantOption(const std::string& bench, const std::string& flag, const std::string& value,
                        VariantOptions* o) {
  const std::string where = "bench " + bench + ": ";
  if (flag == "--variants") {
    const double n = parseBenchNumber(bench, flag, value);
    if (n < 1 || n != std::floor(n))
      throw InputError(where + "--variants needs a positive integer, got '" + value + "'");
    o->variants = static_cast<int>(n);
  } else if (flag == "--families") {
    o->families.clear();
    std::stringstream ss(value);
    for (std::string f; std::getline(ss, f, ',');) {
      if (f.empty()) continue;
      if (!isSceneVariantFamily(f)) {
        try {
          makeSceneVariant(f, 0, 0);  // throws, naming the known families
        } catch (const InputError& e) {
          throw InputError(where + "--families: " + e.what());
        }
      }
      o->families.push_back(f);
    }
    if (o->families.empty()) throw InputError(where + "--families names no family");
  } else if (flag == "--seed") {
    const double s = parseBenchNumber(bench, flag, value);
    if (s < 0 || s != std::floor(s))
      throw InputError(where + "--seed needs a non-negative integer, got '" + value + "'");
    o->seed = static_cast<std::uint64_t>(s);
  } else if (flag == "--time-budget") {
    o->time_budget_s = parseBenchNumber(bench, flag, value);
    if (!(o->time_budget_s > 0))
      throw InputError(where + "--time-budget must be positive, got '" + value + "'");
  } else {
    return false;
  }
  return true;
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(v.begin(), v.end());
  const double at = p * (v.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(at));
  const size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (at - lo) * (v[hi] - v[lo]);
}

nlohmann::json jsonNumber(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json();
}

std::string fixed(double v, int decimals) {
  if (!std::isfinite(v)) return "-";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

}  // namespace ferroclimb::bench

#pragma once
// What `bench planner` and `bench walk` share: the options that choose the seeded scene variants
// (datasets/scene_variants.h) and the planner's budget, read the same way with the same messages,
// and the figures both print (interpolated percentiles, numbers or "-").

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace ferroclimb::bench {

struct VariantOptions {
  int variants = 50;
  std::vector<std::string> families;
  std::uint64_t seed = 1;
  double time_budget_s = 30.0;
};

/// `text` as a finite number, else an InputError "bench NAME: FLAG needs a number, got 'TEXT'".
double parseBenchNumber(const std::string& bench, const std::string& flag, const std::string& text);

/// Reads `flag value` into `o` if it is one of --variants, --families, --seed, --time-budget
/// (true), and throws an InputError naming the benchmark, the flag and the value when the value
/// is not one it takes; false for any other flag.
bool parseVariantOption(const std::string& bench, const std::string& flag, const std::string& value,
                        VariantOptions* o);

/// Linearly interpolated percentile (p in [0, 1]); NaN for none.
double percentile(std::vector<double> v, double p);
/// A finite number as JSON, else null.
nlohmann::json jsonNumber(double v);
/// `v` with `decimals` decimals, "-" when not finite.
std::string fixed(double v, int decimals);

}  // namespace ferroclimb::bench

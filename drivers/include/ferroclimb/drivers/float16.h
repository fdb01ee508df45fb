#pragma once
// IEEE 754 binary16 ("float16" in DSDL) conversions: round to nearest even, overflow to infinity,
// subnormals kept, NaN kept as a quiet NaN.

#include <cstdint>

namespace ferroclimb {

std::uint16_t float16FromFloat(float value);
float floatFromFloat16(std::uint16_t bits);

}  // namespace ferroclimb

#pragma once
// IEEE 754 binary16 conversions (round to nearest even), used for RGBA16F staging data.
#include <cstdint>

namespace himalaya::base {

[[nodiscard]] float half_to_float(uint16_t h);
[[nodiscard]] uint16_t float_to_half(float f);

}  // namespace himalaya::base

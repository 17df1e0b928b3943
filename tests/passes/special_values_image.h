#pragma once
// The tonemapping tests' input: a 32x16 RGBA32F image whose first `special_rows` rows cycle through
// special values (0, denormal-ish, 1, 65504, ±Inf, NaN, negatives) and whose other rows hold
// log-normal HDR values from a seeded generator; alpha 1.
#include <himalaya/base/host_image.h>

#include <cstdint>
#include <limits>
#include <random>
#include <vector>

namespace himalaya::test {

inline base::HostImage special_values_image(uint32_t seed, uint32_t special_rows) {
    const float inf = std::numeric_limits<float>::infinity();
    const float nan = std::numeric_limits<float>::quiet_NaN();
    const std::vector<float> special = {0.0f, 1e-6f,    1e-3f, 0.18f, 0.5f,  1.0f, 2.0f,  10.0f,
                                        1e4f, 65504.0f, inf,   nan,   -1.0f, -inf, 3e-5f, 0.01f};
    base::HostImage img(32, 16, 4);
    std::mt19937 rng(seed);
    std::lognormal_distribution<float> hdr(-1.0f, 2.0f);
    for (uint32_t y = 0; y < img.height; ++y) {
        for (uint32_t x = 0; x < img.width; ++x) {
            for (uint32_t c = 0; c < 3; ++c) {
                const size_t i = size_t(y) * img.width + x;
                img.at(x, y, c) = y < special_rows ? special[(i + size_t(c) * 5) % special.size()] : hdr(rng);
            }
            img.at(x, y, 3) = 1.0f;
        }
    }
    return img;
}

}  // namespace himalaya::test

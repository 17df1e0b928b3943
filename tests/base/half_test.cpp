#include <himalaya/base/half.h>

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

using himalaya::base::float_to_half;
using himalaya::base::half_to_float;

TEST(Half, RoundTripsEveryFiniteHalf) {
    for (uint32_t h = 0; h < 0x10000u; ++h) {
        const float f = half_to_float(uint16_t(h));
        if (std::isnan(f)) {
            EXPECT_TRUE(std::isnan(half_to_float(float_to_half(f))));
            continue;
        }
        EXPECT_EQ(float_to_half(f), uint16_t(h)) << "half " << h;
    }
}

TEST(Half, KnownValuesAndRounding) {
    EXPECT_EQ(float_to_half(1.0f), 0x3c00);
    EXPECT_EQ(float_to_half(65504.0f), 0x7bff);
    EXPECT_EQ(float_to_half(65520.0f), 0x7c00);  // rounds to +Inf
    EXPECT_EQ(float_to_half(std::numeric_limits<float>::infinity()), 0x7c00);
    EXPECT_EQ(float_to_half(-0.0f), 0x8000);
    EXPECT_EQ(float_to_half(1.0f + 1.0f / 2048.0f), 0x3c00);  // tie to even
    EXPECT_EQ(float_to_half(5.9604645e-8f), 0x0001);          // smallest subnormal
    EXPECT_FLOAT_EQ(half_to_float(0x3555), 0.333251953125f);
}

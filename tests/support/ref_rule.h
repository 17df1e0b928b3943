#pragma once
// OIDN's `oidnDenoise --ref` comparison of two RGBA fp32 images (alpha ignored), shared by the GPU
// filter tests.
#include <cstddef>
#include <vector>

namespace himalaya::test {

struct RefResult {
    double mean_rel = 0.0;  // over the finite pairs
    double max_rel = 0.0;
    size_t outliers = 0;   // |e - a| > 0.02 and relErr > 0.05
    size_t nonfinite = 0;  // non-finite values that differ (+-Inf must match exactly, NaN never)
    size_t infinite = 0;   // pairs with a non-finite value on either side
};

// relErr = |e - a| / (|e| + |a| + 0.01); OIDN passes a result with no outlier and mean <= 0.003.
[[nodiscard]] RefResult ref_compare(const std::vector<float>& expected, const std::vector<float>& actual);

}  // namespace himalaya::test

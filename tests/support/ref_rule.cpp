#include "support/ref_rule.h"

#include <algorithm>
#include <cmath>

namespace himalaya::test {

RefResult ref_compare(const std::vector<float>& expected, const std::vector<float>& actual) {
    RefResult r;
    size_t count = 0;
    for (size_t i = 0; i < expected.size() && i < actual.size(); ++i) {
        if (i % 4 == 3) continue;
        const double e = expected[i];
        const double a = actual[i];
        if (!std::isfinite(a) || !std::isfinite(e)) {
            if (!(e == a)) ++r.nonfinite;
            ++r.infinite;
            continue;
        }
        const double diff = std::abs(e - a);
        const double rel = diff / (std::abs(e) + std::abs(a) + 0.01);
        r.mean_rel += rel;
        r.max_rel = std::max(r.max_rel, rel);
        if (diff > 0.02 && rel > 0.05) ++r.outliers;
        ++count;
    }
    r.mean_rel /= double(std::max<size_t>(count, 1));
    return r;
}

}  // namespace himalaya::test

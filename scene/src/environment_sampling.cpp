#include <himalaya/scene/gpu_scene.h>

#include <algorithm>
#include <cmath>
#include <numbers>

namespace himalaya::scene {

namespace {

constexpr double kPi = std::numbers::pi;

// Index of the first entry of the inclusive CDF [begin, begin + n) above u (n - 1 at most).
uint32_t search(const float* cdf, uint32_t n, float u) {
    const float* it = std::upper_bound(cdf, cdf + n, u);
    return uint32_t(std::min<ptrdiff_t>(it - cdf, ptrdiff_t(n) - 1));
}

// p(i) of an inclusive CDF from its differences.
float cdf_step(const float* cdf, uint32_t i) {
    return cdf[i] - (i == 0 ? 0.0f : cdf[i - 1]);
}

}  // namespace

glm::vec3 environment_direction(glm::vec2 uv) {
    const float phi = 2.0f * std::numbers::pi_v<float> * uv.x;
    const float theta = std::numbers::pi_v<float> * uv.y;
    const float s = std::sin(theta);
    return {s * std::cos(phi), std::cos(theta), s * std::sin(phi)};
}

glm::vec2 environment_uv(glm::vec3 d) {
    float u = std::atan2(d.z, d.x) / (2.0f * std::numbers::pi_v<float>);
    if (u < 0.0f) u += 1.0f;
    const float v = std::acos(std::clamp(d.y, -1.0f, 1.0f)) / std::numbers::pi_v<float>;
    return {u, v};
}

EnvironmentDistribution build_environment_distribution(const EnvironmentMap& map) {
    EnvironmentDistribution dist;
    const uint32_t w = map.width;
    const uint32_t h = map.height;
    dist.width = w;
    dist.height = h;
    if (w == 0 || h == 0 || map.rgb.size() != size_t(w) * h * 3) return dist;

    // Largest luminance over each texel's 3×3 neighbourhood (x wraps, y clamps), separably.
    std::vector<float> lum(size_t(w) * h);
    for (size_t i = 0; i < lum.size(); ++i) {
        lum[i] = std::max(0.0f, luminance(glm::vec3(map.rgb[i * 3], map.rgb[i * 3 + 1], map.rgb[i * 3 + 2])));
    }
    std::vector<float> row_max(lum.size());
    for (uint32_t y = 0; y < h; ++y) {
        const float* row = lum.data() + size_t(y) * w;
        for (uint32_t x = 0; x < w; ++x) {
            const uint32_t left = x == 0 ? w - 1 : x - 1;
            const uint32_t right = x + 1 == w ? 0 : x + 1;
            row_max[size_t(y) * w + x] = std::max(row[x], std::max(row[left], row[right]));
        }
    }
    dist.conditional_cdf.resize(size_t(w) * h);
    dist.marginal_cdf.resize(h);
    std::vector<double> row_sum(h, 0.0);
    for (uint32_t y = 0; y < h; ++y) {
        const float* above = row_max.data() + size_t(y == 0 ? 0 : y - 1) * w;
        const float* here = row_max.data() + size_t(y) * w;
        const float* below = row_max.data() + size_t(y + 1 == h ? y : y + 1) * w;
        const double sin_theta = std::sin(kPi * (double(y) + 0.5) / double(h));
        double sum = 0.0;
        float* cdf = dist.conditional_cdf.data() + size_t(y) * w;
        for (uint32_t x = 0; x < w; ++x) {
            sum += double(std::max(here[x], std::max(above[x], below[x])));
        }
        if (!(sum > 0.0)) {
            for (uint32_t x = 0; x < w; ++x) cdf[x] = float(double(x + 1) / double(w));  // never picked
        }
        // Normalised in double: rounding never makes the CDF decrease.
        if (sum > 0.0) {
            double running = 0.0;
            for (uint32_t x = 0; x < w; ++x) {
                running += double(std::max(here[x], std::max(above[x], below[x])));
                cdf[x] = float(running / sum);
            }
        }
        cdf[w - 1] = 1.0f;
        row_sum[y] = sum * sin_theta;
    }
    double total = 0.0;
    for (uint32_t y = 0; y < h; ++y) total += row_sum[y];
    if (!(total > 0.0) || !std::isfinite(total)) {
        for (uint32_t y = 0; y < h; ++y) dist.marginal_cdf[y] = float(double(y + 1) / double(h));
        return dist;
    }
    double running = 0.0;
    for (uint32_t y = 0; y < h; ++y) {
        running += row_sum[y];
        dist.marginal_cdf[y] = float(running / total);
    }
    dist.marginal_cdf[h - 1] = 1.0f;
    dist.sampleable = true;
    return dist;
}

glm::vec3 EnvironmentDistribution::sample(glm::vec2 u, float* pdf_out) const {
    const uint32_t y = search(marginal_cdf.data(), height, u.y);
    const float* row = conditional_cdf.data() + size_t(y) * width;
    const uint32_t x = search(row, width, u.x);
    const float py = cdf_step(marginal_cdf.data(), y);
    const float px = cdf_step(row, x);
    const float fy = py > 0.0f ? std::clamp((u.y - (y == 0 ? 0.0f : marginal_cdf[y - 1])) / py, 0.0f, 1.0f) : 0.5f;
    const float fx = px > 0.0f ? std::clamp((u.x - (x == 0 ? 0.0f : row[x - 1])) / px, 0.0f, 1.0f) : 0.5f;
    const glm::vec2 uv((float(x) + fx) / float(width), (float(y) + fy) / float(height));
    const glm::vec3 d = environment_direction(uv);
    const float sin_theta = std::sqrt(std::max(0.0f, 1.0f - d.y * d.y));
    const float scale = float(double(width) * double(height) / (2.0 * kPi * kPi));
    if (pdf_out) *pdf_out = sin_theta > 0.0f ? py * px * scale / sin_theta : 0.0f;
    return d;
}

float EnvironmentDistribution::pdf(glm::vec3 d) const {
    if (!sampleable) return 0.0f;
    const glm::vec2 uv = environment_uv(d);
    const uint32_t x = std::min(uint32_t(uv.x * float(width)), width - 1);
    const uint32_t y = std::min(uint32_t(uv.y * float(height)), height - 1);
    const float sin_theta = std::sqrt(std::max(0.0f, 1.0f - d.y * d.y));
    if (!(sin_theta > 0.0f)) return 0.0f;
    const float scale = float(double(width) * double(height) / (2.0 * kPi * kPi));
    return cdf_step(marginal_cdf.data(), y) * cdf_step(conditional_cdf.data() + size_t(y) * width, x) * scale /
           sin_theta;
}

}  // namespace himalaya::scene

#include <himalaya/scene/gpu_scene.h>

#include <algorithm>
#include <cmath>
#include <numbers>

namespace himalaya::scene {

namespace {

constexpr double kPi = std::numbers::pi;

// Vose's alias method over `weights` (non-negative, sum > 0), in double; writes n entries.
void build_alias(const double* weights, uint32_t n, double sum, EnvironmentAliasEntry* out, std::vector<double>& scaled,
                 std::vector<uint32_t>& small, std::vector<uint32_t>& large) {
    scaled.resize(n);
    small.clear();
    large.clear();
    for (uint32_t i = 0; i < n; ++i) {
        const double p = weights[i] / sum;
        out[i].probability = float(p);
        scaled[i] = p * double(n);
        (scaled[i] < 1.0 ? small : large).push_back(i);
    }
    while (!small.empty() && !large.empty()) {
        const uint32_t s = small.back();
        small.pop_back();
        const uint32_t l = large.back();
        out[s].threshold = float(scaled[s]);
        out[s].alias = l;
        scaled[l] -= 1.0 - scaled[s];
        if (scaled[l] < 1.0) {
            large.pop_back();
            small.push_back(l);
        }
    }
    for (uint32_t i : large) out[i] = {1.0f, i, out[i].probability};
    for (uint32_t i : small) out[i] = {1.0f, i, out[i].probability};  // rounding leftovers
}

// Entry picked by u in [0, 1) and the fraction of u left for placing the sample in it.
uint32_t pick(const EnvironmentAliasEntry* table, uint32_t n, float u, float* rest) {
    const float scaled = u * float(n);
    const uint32_t i = std::min(uint32_t(scaled), n - 1);
    const float f = std::clamp(scaled - float(i), 0.0f, 1.0f);
    const EnvironmentAliasEntry& e = table[i];
    if (f < e.threshold) {
        *rest = e.threshold > 0.0f ? f / e.threshold : 0.5f;
        return i;
    }
    *rest = e.threshold < 1.0f ? std::clamp((f - e.threshold) / (1.0f - e.threshold), 0.0f, 1.0f) : 0.5f;
    return e.alias;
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

    // Largest luminance over each texel's 3×3 neighbourhood (x wraps, y clamps): rows of the
    // horizontal maximum, three at a time.
    auto row_max = [&](uint32_t y, std::vector<float>& out) {
        const float* rgb = map.rgb.data() + size_t(y) * w * 3;
        std::vector<float> lum(w);
        for (uint32_t x = 0; x < w; ++x) {
            lum[x] = std::max(0.0f,
                              luminance(glm::vec3(rgb[size_t(x) * 3], rgb[size_t(x) * 3 + 1], rgb[size_t(x) * 3 + 2])));
        }
        for (uint32_t x = 0; x < w; ++x) {
            const uint32_t left = x == 0 ? w - 1 : x - 1;
            const uint32_t right = x + 1 == w ? 0 : x + 1;
            out[x] = std::max(lum[x], std::max(lum[left], lum[right]));
        }
    };
    dist.conditional.resize(size_t(w) * h);
    dist.marginal.resize(h);
    std::vector<double> row_sum(h, 0.0);
    std::vector<float> above(w), here(w), below(w);
    std::vector<double> weight(w), scaled;
    std::vector<uint32_t> small, large;
    row_max(0, here);
    above = here;
    for (uint32_t y = 0; y < h; ++y) {
        if (y + 1 < h) {
            row_max(y + 1, below);
        } else {
            below = here;
        }
        double sum = 0.0;
        for (uint32_t x = 0; x < w; ++x) {
            weight[x] = double(std::max(here[x], std::max(above[x], below[x])));
            sum += weight[x];
        }
        if (!(sum > 0.0)) {  // a black row: never picked; uniform so the table is valid
            std::fill(weight.begin(), weight.end(), 1.0);
            sum = double(w);
            row_sum[y] = 0.0;
        } else {
            row_sum[y] = sum * std::sin(kPi * (double(y) + 0.5) / double(h));
        }
        build_alias(weight.data(), w, sum, dist.conditional.data() + size_t(y) * w, scaled, small, large);
        std::swap(above, here);
        std::swap(here, below);
    }
    double total = 0.0;
    for (uint32_t y = 0; y < h; ++y) total += row_sum[y];
    if (!(total > 0.0) || !std::isfinite(total)) {
        std::fill(row_sum.begin(), row_sum.end(), 1.0);
        build_alias(row_sum.data(), h, double(h), dist.marginal.data(), scaled, small, large);
        return dist;
    }
    build_alias(row_sum.data(), h, total, dist.marginal.data(), scaled, small, large);
    dist.sampleable = true;
    return dist;
}

glm::vec3 EnvironmentDistribution::sample(glm::vec2 u, float* pdf_out) const {
    float fy = 0.5f;
    float fx = 0.5f;
    const uint32_t y = pick(marginal.data(), height, u.y, &fy);
    const EnvironmentAliasEntry* row = conditional.data() + size_t(y) * width;
    const uint32_t x = pick(row, width, u.x, &fx);
    // Kept off the texel's edges so float rounding never moves the sample to a neighbour.
    fx = std::clamp(fx, 1e-3f, 1.0f - 1e-3f);
    fy = std::clamp(fy, 1e-3f, 1.0f - 1e-3f);
    const glm::vec2 uv(float((double(x) + fx) / width), float((double(y) + fy) / height));
    const glm::vec3 d = environment_direction(uv);
    const float sin_theta = std::sqrt(d.x * d.x + d.z * d.z);  // precise near the poles
    const float scale = float(double(width) * double(height) / (2.0 * kPi * kPi));
    if (pdf_out) *pdf_out = sin_theta > 0.0f ? marginal[y].probability * row[x].probability * scale / sin_theta : 0.0f;
    return d;
}

float EnvironmentDistribution::pdf(glm::vec3 d) const {
    if (!sampleable) return 0.0f;
    const glm::vec2 uv = environment_uv(d);
    const uint32_t x = std::min(uint32_t(uv.x * float(width)), width - 1);
    const uint32_t y = std::min(uint32_t(uv.y * float(height)), height - 1);
    const float sin_theta = std::sqrt(d.x * d.x + d.z * d.z);
    if (!(sin_theta > 0.0f)) return 0.0f;
    const float scale = float(double(width) * double(height) / (2.0 * kPi * kPi));
    return marginal[y].probability * conditional[size_t(y) * width + x].probability * scale / sin_theta;
}

}  // namespace himalaya::scene

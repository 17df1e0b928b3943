#pragma once
// A CPU image of float channels, row-major, tightly packed: the currency of image I/O, the
// offline denoiser and the tests.
#include <cstddef>
#include <cstdint>
#include <vector>

namespace himalaya::base {

struct HostImage {
    uint32_t width = 0;
    uint32_t height = 0;
    uint32_t channels = 0;      // 1, 3 or 4
    std::vector<float> pixels;  // width * height * channels floats, row 0 at the top

    HostImage() = default;
    HostImage(uint32_t w, uint32_t h, uint32_t c, float fill = 0.0f)
        : width(w), height(h), channels(c), pixels(size_t(w) * h * c, fill) {}

    [[nodiscard]] bool empty() const { return pixels.empty(); }
    [[nodiscard]] size_t pixel_count() const { return size_t(width) * height; }
    float& at(uint32_t x, uint32_t y, uint32_t c) { return pixels[(size_t(y) * width + x) * channels + c]; }
    [[nodiscard]] float at(uint32_t x, uint32_t y, uint32_t c) const {
        return pixels[(size_t(y) * width + x) * channels + c];
    }
};

}  // namespace himalaya::base

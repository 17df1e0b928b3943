#include "support/packed_images.h"

#include <bit>

namespace himalaya::test {
namespace {

constexpr uint8_t kSentinel = 0xA5;

uint32_t channels_of(const ImageLayout& l) {
    return l.rgb ? 3u : 4u;
}
uint32_t channel_bytes(const ImageLayout& l) {
    return l.half ? 2u : 4u;
}

// Byte offset of channel k of pixel (x, y).
size_t offset_of(uint32_t x, uint32_t y, uint32_t k, uint32_t width, const ImageLayout& l) {
    const size_t row = l.row ? l.row : width;
    return ((l.first + y * row + x) * channels_of(l) + k) * channel_bytes(l);
}

}  // namespace

size_t packed_bytes(uint32_t width, uint32_t height, const ImageLayout& layout) {
    const size_t end = offset_of(width - 1, height - 1, channels_of(layout) - 1, width, layout) + channel_bytes(layout);
    return (end + 3) / 4 * 4;
}

std::vector<uint8_t> pack_image(const std::vector<float>& rgba, uint32_t width, uint32_t height,
                                const ImageLayout& layout) {
    std::vector<uint8_t> bytes(packed_bytes(width, height, layout), kSentinel);
    for (uint32_t y = 0; y < height; ++y) {
        for (uint32_t x = 0; x < width; ++x) {
            for (uint32_t k = 0; k < channels_of(layout); ++k) {
                const float v = rgba[(size_t(y) * width + x) * 4 + k];
                uint8_t* at = &bytes[offset_of(x, y, k, width, layout)];
                if (layout.half) {
                    const uint16_t hv = base::float_to_half(v);
                    std::memcpy(at, &hv, 2);
                } else {
                    std::memcpy(at, &v, 4);
                }
            }
        }
    }
    return bytes;
}

std::vector<float> unpack_image(const uint8_t* bytes, uint32_t width, uint32_t height, const ImageLayout& layout) {
    std::vector<float> rgba(size_t(width) * height * 4, 1.0f);
    for (uint32_t y = 0; y < height; ++y) {
        for (uint32_t x = 0; x < width; ++x) {
            for (uint32_t k = 0; k < channels_of(layout); ++k) {
                const uint8_t* at = bytes + offset_of(x, y, k, width, layout);
                float v;
                if (layout.half) {
                    uint16_t hv;
                    std::memcpy(&hv, at, 2);
                    v = base::half_to_float(hv);
                } else {
                    std::memcpy(&v, at, 4);
                }
                rgba[(size_t(y) * width + x) * 4 + k] = v;
            }
        }
    }
    return rgba;
}

size_t bytes_changed_outside(const uint8_t* bytes, size_t size, uint32_t width, uint32_t height,
                             const ImageLayout& layout) {
    std::vector<bool> inside(size, false);
    for (uint32_t y = 0; y < height; ++y)
        for (uint32_t x = 0; x < width; ++x)
            for (uint32_t k = 0; k < channels_of(layout); ++k)
                for (uint32_t b = 0; b < channel_bytes(layout); ++b)
                    inside[offset_of(x, y, k, width, layout) + b] = true;
    size_t changed = 0;
    for (size_t i = 0; i < size; ++i) changed += !inside[i] && bytes[i] != kSentinel;
    return changed;
}

size_t rgb_mismatches(const std::vector<float>& a, const std::vector<float>& b) {
    if (a.size() != b.size()) return a.size() / 4 + 1;
    size_t n = 0;
    for (size_t i = 0; i < a.size(); i += 4) {
        bool same = true;
        for (size_t k = 0; k < 3; ++k)
            same = same && std::bit_cast<uint32_t>(a[i + k]) == std::bit_cast<uint32_t>(b[i + k]);
        n += !same;
    }
    return n;
}

}  // namespace himalaya::test

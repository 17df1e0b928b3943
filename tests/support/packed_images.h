#pragma once
// Caller images of the GPU filters (GpuUnetImage) in each of their layouts, for the tests that
// check that packed RGB / fp16 / strided buffers give the same pixels as RGBA ones: packing host
// RGBA fp32 pixels into a buffer's bytes (every byte outside the image's texels a sentinel),
// unpacking them (support/packed_run.h: one GPU run of a filter with its images in given layouts).
#include <himalaya/base/half.h>

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

namespace himalaya::test {

struct ImageLayout {
    bool half = false;   // fp16 channels
    bool rgb = false;    // packed RGB texels instead of RGBA
    uint32_t first = 0;  // first pixel
    uint32_t row = 0;    // row stride in pixels; 0: the width
    // Inputs only: a sampled image instead of a buffer (RGBA32F, RGBA16F with `half`, RGBA8 UNORM
    // with `unorm8`; `rgb`, `first` and `row` unused), given as GpuUnetImage::image or, with
    // `in_graph`, imported into the filter's graph by the caller and given as graph_image. `pad`
    // more columns and rows of 1e4 (1 in RGBA8) lie beyond the request's pixels.
    bool image = false;
    bool in_graph = false;
    bool unorm8 = false;
    uint32_t pad = 0;
};

// Bytes of a buffer holding a width x height image in `layout` (whole 4-byte words).
[[nodiscard]] size_t packed_bytes(uint32_t width, uint32_t height, const ImageLayout& layout);
// `rgba` (RGBA fp32, width x height) in `layout`; every byte outside the image's channels is 0xA5.
[[nodiscard]] std::vector<uint8_t> pack_image(const std::vector<float>& rgba, uint32_t width, uint32_t height,
                                              const ImageLayout& layout);
// The image's RGB back as RGBA fp32 (alpha as stored, 1 for packed RGB).
[[nodiscard]] std::vector<float> unpack_image(const uint8_t* bytes, uint32_t width, uint32_t height,
                                              const ImageLayout& layout);
// Bytes outside the image's channels (RGBA: alpha included) that are no longer 0xA5.
[[nodiscard]] size_t bytes_changed_outside(const uint8_t* bytes, size_t size, uint32_t width, uint32_t height,
                                           const ImageLayout& layout);

// Pixels whose RGB differ bitwise between two RGBA fp32 images.
[[nodiscard]] size_t rgb_mismatches(const std::vector<float>& a, const std::vector<float>& b);

}  // namespace himalaya::test

// OIDN RT-filter transfers on the GPU (mirrors of denoise/unet/src/unet_transforms.cpp), shared by
// the GPU UNet's input, exposure and convolution shaders. Activations are channel-blocked fp16
// [C/16][H][W][16] (32 B per pixel and 16-channel block) in one arena buffer.
#ifndef HIMALAYA_UNET_GLSL
#define HIMALAYA_UNET_GLSL

#include "common/tonemap.glsl"

#define UNET_TRANSFER_PU 0u
#define UNET_TRANSFER_SRGB 1u
#define UNET_TRANSFER_LINEAR 2u
#define UNET_FLT_MAX 3.402823466e+38

float unet_pu_forward(float y) {
    if (y <= 1.57945760e-06) return 1.41283765e+03 * y;
    if (y <= 3.22087631e-02) return 1.64593172e+00 * pow(y, 4.31384981e-01) + -2.94139609e-03;
    return 1.92653254e-01 * log(y + 6.26026094e-03) + 9.98620152e-01;
}

float unet_pu_inverse(float x) {
    if (x <= 2.23151711e-03) return x / 1.41283765e+03;
    if (x <= 3.70974749e-01) return pow((x - -2.94139609e-03) / 1.64593172e+00, 1.0 / 4.31384981e-01);
    return exp((x - 9.98620152e-01) / 1.92653254e-01) - 6.26026094e-03;
}

float unet_linear_from_srgb(float x) {
    return x <= 0.04045 ? x / 12.92 : pow((x + 0.055) / 1.055, 2.4);
}

// Caller images (GpuUnetImage) are raw uint buffers in one of four formats, 3 bits per image in the
// push constants' `formats` (UNET_FORMAT): RGBA fp32 (4 words per pixel), RGBA fp16 (2 words: the
// engine's RGBA16F images travel without a conversion pass), packed RGB fp32 (3 words) or packed
// RGB fp16 (3 halves, so neighbouring pixels share a word): OIDN's FLOAT3 / HALF3 buffers. Inputs
// may instead be sampled images (UNET_FMT_IMAGE, read with UNET_LOAD_INPUT in the shaders built
// with UNET_IMAGE_INPUTS): their pixel index is y * 65536 + x, so the index arithmetic (first
// pixel, row stride, tile offsets) is the same as for buffers.
#define UNET_FMT_HALF 1u
#define UNET_FMT_RGB 2u
#define UNET_FMT_IMAGE 4u
#define UNET_SLOT_COLOR 0u
#define UNET_SLOT_ALBEDO 1u
#define UNET_SLOT_NORMAL 2u
#define UNET_SLOT_OUTPUT 3u
#define UNET_FORMAT(formats, slot) (((formats) >> (3u * (slot))) & 7u)
#define UNET_HALF_AT(buf, h) \
    ((((h) & 1u) != 0u) ? unpackHalf2x16(buf[(h) >> 1u]).y : unpackHalf2x16(buf[(h) >> 1u]).x)
#define UNET_LOAD_RGB(buf, idx, fmt)                                                                           \
    ((fmt) == 0u ? vec3(uintBitsToFloat(buf[(idx) * 4u]), uintBitsToFloat(buf[(idx) * 4u + 1u]),               \
                        uintBitsToFloat(buf[(idx) * 4u + 2u]))                                                 \
     : (fmt) == UNET_FMT_HALF                                                                                  \
         ? vec3(unpackHalf2x16(buf[(idx) * 2u]), unpackHalf2x16(buf[(idx) * 2u + 1u]).x)                       \
     : (fmt) == UNET_FMT_RGB ? vec3(uintBitsToFloat(buf[(idx) * 3u]), uintBitsToFloat(buf[(idx) * 3u + 1u]),   \
                                    uintBitsToFloat(buf[(idx) * 3u + 2u]))                                     \
                             : vec3(UNET_HALF_AT(buf, (idx) * 3u), UNET_HALF_AT(buf, (idx) * 3u + 1u),         \
                                    UNET_HALF_AT(buf, (idx) * 3u + 2u)))
// An input pixel from a caller buffer or, in shaders built with UNET_IMAGE_INPUTS, a sampled image
// (texel (idx & 0xffff, idx >> 16) of `img`, mip 0).
#ifdef UNET_IMAGE_INPUTS
#define UNET_LOAD_INPUT(buf, img, idx, fmt)                                                       \
    (((fmt) & UNET_FMT_IMAGE) != 0u ? texelFetch(img, ivec2(int((idx) & 0xffffu), int((idx) >> 16u)), 0).rgb \
                                    : UNET_LOAD_RGB(buf, idx, fmt))
#else
#define UNET_LOAD_INPUT(buf, img, idx, fmt) UNET_LOAD_RGB(buf, idx, fmt)
#endif
// Writes `value` to pixel `idx` of a caller image (alpha 1 in the RGBA formats; fp16 clamped to
// the finite range, so it never holds Inf). A packed RGB fp16 pixel shares one word with a
// neighbour: its half there is written with two atomics (its bits cleared, then set), so the
// buffer is declared without writeonly and the neighbour's half is never touched.
#define UNET_STORE_RGB(buf, idx, fmt, value)                                                           \
    {                                                                                                  \
        uint f_ = (fmt);                                                                               \
        uint i_ = (idx);                                                                               \
        vec3 v_ = (f_ & UNET_FMT_HALF) != 0u ? clamp((value), vec3(-65504.0), vec3(65504.0)) : (value); \
        if (f_ == 0u) {                                                                                \
            buf[i_ * 4u] = floatBitsToUint(v_.r);                                                      \
            buf[i_ * 4u + 1u] = floatBitsToUint(v_.g);                                                 \
            buf[i_ * 4u + 2u] = floatBitsToUint(v_.b);                                                 \
            buf[i_ * 4u + 3u] = floatBitsToUint(1.0);                                                  \
        } else if (f_ == UNET_FMT_HALF) {                                                              \
            buf[i_ * 2u] = packHalf2x16(v_.rg);                                                        \
            buf[i_ * 2u + 1u] = packHalf2x16(vec2(v_.b, 1.0));                                         \
        } else if (f_ == UNET_FMT_RGB) {                                                               \
            buf[i_ * 3u] = floatBitsToUint(v_.r);                                                      \
            buf[i_ * 3u + 1u] = floatBitsToUint(v_.g);                                                 \
            buf[i_ * 3u + 2u] = floatBitsToUint(v_.b);                                                 \
        } else {                                                                                       \
            uint h_ = i_ * 3u;                                                                         \
            uint w_ = h_ >> 1u;                                                                        \
            uint r_ = packHalf2x16(vec2(v_.r, 0.0)), g_ = packHalf2x16(vec2(v_.g, 0.0));               \
            uint b_ = packHalf2x16(vec2(v_.b, 0.0));                                                   \
            if ((h_ & 1u) == 0u) {                                                                     \
                buf[w_] = r_ | (g_ << 16u);                                                            \
                atomicAnd(buf[w_ + 1u], 0xffff0000u);                                                  \
                atomicOr(buf[w_ + 1u], b_);                                                            \
            } else {                                                                                   \
                atomicAnd(buf[w_], 0x0000ffffu);                                                       \
                atomicOr(buf[w_], r_ << 16u);                                                          \
                buf[w_ + 1u] = g_ | (b_ << 16u);                                                       \
            }                                                                                          \
        }                                                                                              \
    }

// fp32 -> fp16 bits, rounded to nearest even on every device: GLSL leaves packHalf2x16's rounding
// to the implementation, and one that truncates would bias every layer's rounding the same way.
// `v` is within +-65504; NaN becomes 0.
uint unet_half_bits(float v) {
    uint x = floatBitsToUint(v);
    uint sign = (x >> 16) & 0x8000u;
    uint ax = x & 0x7fffffffu;
    if (ax > 0x7f800000u) return 0u;
    if (ax < 0x38800000u) return sign | uint(roundEven(uintBitsToFloat(ax) * 16777216.0));  // subnormal
    uint h = (ax - 0x38000000u) >> 13;
    uint rest = ax & 0x1fffu;
    if (rest > 0x1000u || (rest == 0x1000u && (h & 1u) != 0u)) ++h;
    return sign | h;
}

// Two activations as one fp16 pair, clamped to the finite fp16 range (a store never makes an Inf).
uint unet_pack_half2(float a, float b) {
    vec2 v = clamp(vec2(a, b), vec2(-65504.0), vec2(65504.0));
    return unet_half_bits(v.x) | (unet_half_bits(v.y) << 16);
}

float unet_nan_to_zero(float v) {
    return isnan(v) ? 0.0 : v;
}

// Color: scale, NaN -> 0, clamp [0, FLT_MAX] (hdr) or [0, 1], transfer (norm_scale = 1 / PU(65504)).
float unet_encode_color(float v, float scale, uint transfer, bool hdr, float norm_scale) {
    v = unet_nan_to_zero(v * scale);
    v = clamp(v, 0.0, hdr ? UNET_FLT_MAX : 1.0);
    if (transfer == UNET_TRANSFER_PU) return unet_pu_forward(v) * norm_scale;
    if (transfer == UNET_TRANSFER_SRGB) return srgb_encode(vec3(v)).x;
    return v;
}

// Network output: NaN -> 0, max 0, inverse transfer, min 1 (LDR), x output scale.
float unet_decode_color(float x, float output_scale, uint transfer, bool hdr, float rcp_norm_scale) {
    float y = max(unet_nan_to_zero(x), 0.0);
    if (transfer == UNET_TRANSFER_PU) y = unet_pu_inverse(y * rcp_norm_scale);
    else if (transfer == UNET_TRANSFER_SRGB) y = unet_linear_from_srgb(y);
    if (!hdr) y = min(y, 1.0);
    return y * output_scale;
}

// The state buffer (binding 2): input scale, output scale, then the autoexposure bins.
#define UNET_STATE_INPUT_SCALE 0
#define UNET_STATE_OUTPUT_SCALE 1
#define UNET_STATE_BINS 4

#endif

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

// Caller images are raw uint buffers: RGBA fp32 (4 words per pixel) or RGBA fp16 (2 words), per
// image, so the engine's RGBA16F aux and denoised images travel without a conversion pass.
#define UNET_LOAD_RGB(buf, idx, half)                                                                   \
    ((half) ? vec3(unpackHalf2x16(buf[(idx) * 2u]), unpackHalf2x16(buf[(idx) * 2u + 1u]).x)           \
            : vec3(uintBitsToFloat(buf[(idx) * 4u]), uintBitsToFloat(buf[(idx) * 4u + 1u]),              \
                   uintBitsToFloat(buf[(idx) * 4u + 2u])))
// Format bits of the push constants' `formats`: set = RGBA fp16.
#define UNET_HALF_COLOR 1u
#define UNET_HALF_ALBEDO 2u
#define UNET_HALF_NORMAL 4u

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

// The atrous denoiser on the GPU (mirror of denoise/atrous/src/atrous_backend.cpp, step for step
// and tap for tap in the same order), shared by shaders/atrous_*.comp. Working images are fp32:
// radiance vec4(r, g, b, variance) ping-ponged between two buffers, guides two vec4 per pixel
// (albedo, 0) and (normal, 1 where the pixel has one). The caller's images are read and written
// through common/unet.glsl's UNET_LOAD_RGB / UNET_STORE_RGB (RGBA or packed RGB, fp32 or fp16).
#ifndef HIMALAYA_ATROUS_GLSL
#define HIMALAYA_ATROUS_GLSL

#include "common/unet.glsl"

// Bindings (GpuAtrous's set layout; 2 and 3 are those of unet_exposure_bins.comp / unet_exposure.comp,
// which run on the loaded radiance as their colour).
#define ATROUS_BINDING_OUTPUT 0
#define ATROUS_BINDING_DST 1
#define ATROUS_BINDING_STATE 2
#define ATROUS_BINDING_SRC 3
#define ATROUS_BINDING_ALBEDO 4
#define ATROUS_BINDING_NORMAL 5
#define ATROUS_BINDING_COLOR 6
#define ATROUS_BINDING_GUIDES 7
#define ATROUS_BINDING_WEIGHTS 8       // the 3x3 guide weights (atrous_variance.comp -> atrous_pass.comp)
#define ATROUS_BINDING_COLOR_IMAGE 9  // sampled-image inputs (atrous_load_img.comp)
#define ATROUS_BINDING_ALBEDO_IMAGE 10
#define ATROUS_BINDING_NORMAL_IMAGE 11

// Push-constant bits.
#define ATROUS_ALBEDO 1u  // flags: albedo given
#define ATROUS_NORMAL 2u  // normal given
#define ATROUS_HDR 4u     // HDR colour, else LDR in [0, 1]
#define ATROUS_SRGB 8u    // LDR colour is sRGB-encoded: filtered linearly

layout(push_constant) uniform Params {
    uint width;
    uint height;
    uint color_pixel;  // first pixel and row stride (pixels) of each caller image
    uint color_row;
    uint albedo_pixel;
    uint albedo_row;
    uint normal_pixel;
    uint normal_row;
    uint out_pixel;
    uint out_row;
    uint formats;  // UNET_FORMAT of each caller image (common/unet.glsl)
    uint flags;    // ATROUS_ALBEDO, ...
    uint step;     // atrous_pass.comp: tap spacing
    float inv_sigma_albedo2;
    float sigma_luminance;
    float firefly_factor;
} pc;

const float kAtrousKernel[5] = float[5](1.0 / 16.0, 1.0 / 4.0, 3.0 / 8.0, 1.0 / 4.0, 1.0 / 16.0);
const float kAtrousGauss3[3] = float[3](0.25, 0.5, 0.25);
const float kAtrousDemodulationEps = 0.01;
const float kAtrousLuminanceEps = 1e-4;
const float kAtrousMaxExponent = 30.0;
const float kAtrousMaxRadiance = 1e15;

bool atrous_has_albedo() {
    return (pc.flags & ATROUS_ALBEDO) != 0u;
}
bool atrous_has_normal() {
    return (pc.flags & ATROUS_NORMAL) != 0u;
}

float atrous_finite_or_zero(float v) {
    return isnan(v) || isinf(v) ? 0.0 : v;
}

// base::luminance, in its order of operations.
float atrous_luminance(vec3 c) {
    return 0.212671 * c.r + 0.715160 * c.g + 0.072169 * c.b;
}

// e^-x for 0 <= x <= 30, to about 2e-4 relative: the CPU backend's exp_neg, operation for operation.
float atrous_exp_neg(float x) {
    float t = -x * 1.44269504;
    int i = int(t);  // towards zero
    float f = (t - float(i)) * 0.69314718;
    float p = 1.0 + f * (1.0 + f * (0.5 + f * (1.0 / 6.0 + f * (1.0 / 24.0 + f * (1.0 / 120.0)))));
    return p * intBitsToFloat((i + 127) << 23);
}

// The normal weight's power 2^kNormalPowerLog2 (atrous_variance.comp and atrous_pass.comp are built
// per value: the squarings unrolled).
layout(constant_id = 0) const uint kNormalPowerLog2 = 0u;

// Normal weight: both without a normal alike, one without different, else max(0, dot)^(2^power).
float atrous_normal_weight(vec4 np, vec4 nq) {
    float d = max(0.0, np.x * nq.x + np.y * nq.y + np.z * nq.z);
    for (uint k = 0u; k < kNormalPowerLog2; ++k) d *= d;
    return np.w * nq.w * d + (1.0 - np.w) * (1.0 - nq.w);
}

float atrous_albedo_exponent(vec4 ap, vec4 aq) {
    vec3 d = ap.rgb - aq.rgb;
    return (d.r * d.r + d.g * d.g + d.b * d.b) * pc.inv_sigma_albedo2;
}

// Guide-only weight (normal x albedo) between two pixels' guides.
float atrous_guide_weight(vec4 ap, vec4 np, vec4 aq, vec4 nq) {
    float w = 1.0;
    if (atrous_has_normal()) w = atrous_normal_weight(np, nq);
    if (atrous_has_albedo()) {
        float e = atrous_albedo_exponent(ap, aq);
        w = e < kAtrousMaxExponent ? w * atrous_exp_neg(min(e, kAtrousMaxExponent)) : 0.0;
    }
    return w;
}

bool atrous_inside(ivec2 q) {
    return q.x >= 0 && q.y >= 0 && q.x < int(pc.width) && q.y < int(pc.height);
}

uint atrous_index(ivec2 q) {
    return uint(q.y) * pc.width + uint(q.x);
}

// The slot (0..7) of the 3x3 neighbour (kx, ky) != (0, 0) in the stored guide weights: row-major,
// the centre left out. Weights buffer: two vec4 per pixel; -1 marks a neighbour outside the image.
int atrous_ring_slot(int kx, int ky) {
    int r = (ky + 1) * 3 + kx + 1;
    return r < 4 ? r : r - 1;
}

#endif

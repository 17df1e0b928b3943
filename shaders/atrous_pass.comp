#version 460
// GPU atrous, one à-trous pass with taps `step` pixels apart: the 5x5 B3-spline kernel weighed by
// luminance (distance to the guided 3x3 mean at the centre, sigma from the 3x3-filtered noise
// deviation), normal and albedo similarity; the variance filtered with the squared weights (SVGF).
// Built with ATROUS_FINAL (atrous_pass_final.comp) the pass writes the caller's image instead
// (common/atrous_output.glsl): the last pass and the output step in one dispatch.
#include "common/atrous.glsl"

layout(local_size_x = 16, local_size_y = 8) in;
#ifndef ATROUS_FINAL
layout(set = 0, binding = ATROUS_BINDING_DST, std430) writeonly buffer Dst { vec4 dst[]; };
#endif
layout(set = 0, binding = ATROUS_BINDING_SRC, std430) readonly buffer Src { vec4 src[]; };
layout(set = 0, binding = ATROUS_BINDING_GUIDES, std430) readonly buffer Guides { vec4 guides[]; };
layout(set = 0, binding = ATROUS_BINDING_WEIGHTS, std430) readonly buffer Weights { vec4 weights[]; };
#ifdef ATROUS_FINAL
layout(set = 0, binding = ATROUS_BINDING_OUTPUT, std430) buffer Output { uint out_pixels[]; };  // not writeonly: UNET_STORE_RGB
layout(set = 0, binding = ATROUS_BINDING_STATE, std430) readonly buffer State { float state[]; };
#include "common/atrous_output.glsl"
#endif

// Rows strided by the step: workgroup row gy covers rows base + phase + step * (0..7) of the band of
// 8 * step rows that starts at base = (gy / step) * 8 * step (phase = gy % step), so the taps of its
// 16 x 8 pixels lie in 12 rows and five 16-pixel segments of them instead of a block of
// (16 + 4 step) x (8 + 4 step) pixels: a small, coalesced footprint at every step
// (GpuAtrous dispatches `step` workgroup rows per full band, one per phase with rows in the last).
void main() {
    uint sy = pc.step;
    uint gy = gl_WorkGroupID.y;
    ivec2 p = ivec2(gl_GlobalInvocationID.x, (gy / sy) * 8u * sy + gy % sy + sy * gl_LocalInvocationID.y);
    if (!atrous_inside(p)) return;
    uint i = atrous_index(p);
    vec4 ap = guides[2u * i], np = guides[2u * i + 1u];

    // The centre's noise level and reference luminance, from its 3x3 Gaussian neighbourhood (guide
    // weights as atrous_variance.comp stored them).
    vec4 g0 = weights[2u * i], g1 = weights[2u * i + 1u];
    float ring[8] = float[8](g0.x, g0.y, g0.z, g0.w, g1.x, g1.y, g1.z, g1.w);
    float vs = 0.0, vw = 0.0, ls = 0.0, lw = 0.0;
    for (int ky = -1; ky <= 1; ++ky) {
        for (int kx = -1; kx <= 1; ++kx) {
            ivec2 q = p + ivec2(kx, ky);
            if (!atrous_inside(q)) continue;
            uint j = atrous_index(q);
            float k = kAtrousGauss3[ky + 1] * kAtrousGauss3[kx + 1];
            vec4 r = src[j];
            vs += k * r.a;
            vw += k;
            float kg = k * (kx == 0 && ky == 0 ? 1.0 : ring[atrous_ring_slot(kx, ky)]);
            ls += kg * atrous_luminance(r.rgb);
            lw += kg;
        }
    }
    float inv_sigma = 1.0 / (pc.sigma_luminance * sqrt(vs / vw) + kAtrousLuminanceEps);
    float reference = ls / lw;

    int s = int(pc.step);
    float sw = 0.0, sv = 0.0;
    vec3 sc = vec3(0.0);
    for (int ky = -2; ky <= 2; ++ky) {
        for (int kx = -2; kx <= 2; ++kx) {
            ivec2 q = p + ivec2(kx * s, ky * s);
            if (!atrous_inside(q)) continue;
            uint j = atrous_index(q);
            float k = kAtrousKernel[ky + 2] * kAtrousKernel[kx + 2];
            vec4 r = src[j];
            float w = k;  // the centre always weighs k, so the sum is > 0
            if (kx != 0 || ky != 0) {
                float e = abs(reference - atrous_luminance(r.rgb)) * inv_sigma;
                if (atrous_has_albedo()) e += atrous_albedo_exponent(ap, guides[2u * j]);
                float f = e < kAtrousMaxExponent ? atrous_exp_neg(min(e, kAtrousMaxExponent)) : 0.0;
                if (atrous_has_normal()) f *= atrous_normal_weight(np, guides[2u * j + 1u]);
                w = k * f;
            }
            sw += w;
            sv += w * w * r.a;
            sc += w * r.rgb;
        }
    }
    float inv = 1.0 / sw;
#ifdef ATROUS_FINAL
    atrous_write_output(uvec2(p), i, sc * inv);
#else
    dst[i] = vec4(sc * inv, sv * inv * inv);
#endif
}

// The body of the TonemappingPass shared by its graphics (tonemapping.frag) and compute
// (tonemapping.comp) variants: operator choice (specialization constant), operator parameters and
// dithering (push constants), display encoding. The seed's ACES path is tonemap() of tonemap.glsl,
// unchanged. Push-constant layout mirrored by TonemapPushConstants (tonemapping_pass.cpp).
#ifndef HIMALAYA_TONEMAP_PASS_GLSL
#define HIMALAYA_TONEMAP_PASS_GLSL

#include "exposure.glsl"
#include "tonemap.glsl"
#include "tonemap_aces_hill.glsl"
#include "tonemap_agx.glsl"
#include "tonemap_lut.glsl"
#include "tonemap_pbr_neutral.glsl"
#include "tonemap_reinhard.glsl"

// Values of passes::TonemapOperator.
#define TONEMAP_ACES 0u
#define TONEMAP_ACES_HILL 1u
#define TONEMAP_AGX 2u
#define TONEMAP_PBR_NEUTRAL 3u
#define TONEMAP_REINHARD 4u
#define TONEMAP_NONE 5u
#define TONEMAP_LUT 6u

layout(constant_id = 1) const uint kOperator = TONEMAP_ACES;
// Automatic exposure: the exposure comes from exposure_adapt.comp's buffer instead of the GlobalUBO.
layout(constant_id = 2) const bool kAutoExposure = false;
// Values of passes::OutputTransform.
#define OUTPUT_SRGB 0u
#define OUTPUT_PQ 1u
#define OUTPUT_SCRGB 2u
layout(constant_id = 3) const uint kOutput = OUTPUT_SRGB;
// Dithering (8-bit SDR targets): without it the noise code is not compiled in at all.
layout(constant_id = 4) const bool kDither = false;
// EXPERIMENT knobs (bench only): noise 0 hash9, 1 hash2, 2 blue texture; fast encode; lut 0 tetra 1 bilinear pair.
layout(constant_id = 20) const uint kXNoise = 2u;
layout(constant_id = 22) const bool kXFastEncode = false;
layout(constant_id = 23) const uint kXLut = 1u;
layout(set = 3, binding = 1, std140) uniform AutoExposure { ExposureState state; } auto_exposure;
// TONEMAP_LUT: the baked display transform (display_lut.h), an N x N*N RGBA16F atlas, linear filter.
layout(set = 3, binding = 2) uniform sampler2D display_lut;
// Dithering: 64 x 64 tiled blue noise, triangular PDF per channel (dither_noise.h), UNORM (n + 1) / 2.
layout(set = 3, binding = 3) uniform sampler2D dither_noise;

// The exposure of this frame: the GlobalUBO's 2^EV, or the adapted one.
float tonemap_exposure() {
    return kAutoExposure ? auto_exposure.state.exposure : global.camera_position_and_exposure.w;
}

layout(push_constant) uniform TonemapParams {
    float reinhard_white;    // 0: white point of the extended Reinhard curve (exposed units)
    uint agx_look;           // 4: 0 none, 1 punchy
    float dither_amplitude;  // 8: 0 = off, else 1/255 (one 8-bit step) for 8-bit targets
    uint dither_seed;        // 12: tile offset of the noise, x | y << 8 (varies between frames)
    float lut_min_ev;        // 16: TONEMAP_LUT shaper range, EV around 0.18
    float lut_range_ev;      // 20
    float paper_white_nits;  // 24: HDR outputs
} params;

vec3 srgb_decode(vec3 encoded) {
    vec3 lo = encoded / 12.92;
    vec3 hi = pow((encoded + 0.055) / 1.055, vec3(2.4));
    return mix(hi, lo, lessThanEqual(encoded, vec3(0.04045)));
}

// The operator's linear display value in [0, 1]. Same input rules as the seed: NaN and negatives
// black, +Inf white (clamped to a finite limit past every curve's shoulder), debug modes >= 4 pass
// the HDR value through.
vec3 tonemap_display(vec3 hdr, float exposure, uint debug_mode) {
    if (kOperator == TONEMAP_ACES) return tonemap(hdr, exposure, debug_mode);
    if (debug_mode >= 4u) return tonemap_sanitize(hdr, 1.0);
    const float inf = 1.0 / 0.0;
    vec3 x = tonemap_sanitize(tonemap_sanitize(hdr, inf) * exposure, 65504.0);
    if (kOperator == TONEMAP_ACES_HILL) return aces_hill(x);
    if (kOperator == TONEMAP_AGX) return agx(x, params.agx_look);
    if (kOperator == TONEMAP_PBR_NEUTRAL) return pbr_neutral(x);
    if (kOperator == TONEMAP_REINHARD) return reinhard_extended(x, params.reinhard_white);
    // The LUT holds display code values, which tonemap_output() writes as they are.
    if (kOperator == TONEMAP_LUT) {
        return clamp(kXLut == 0u ? apply_display_lut_tetra(display_lut, x, params.lut_min_ev, params.lut_range_ev)
                                 : apply_display_lut(display_lut, x, params.lut_min_ev, params.lut_range_ev),
                     0.0, 1.0);
    }
    // TONEMAP_NONE: clipped for SDR, kept up to 10000 nits for HDR outputs.
    return kOutput == OUTPUT_SRGB ? clamp(x, 0.0, 1.0) : min(x, vec3(10000.0 / params.paper_white_nits));
}

// SMPTE ST 2084 (PQ) code values of luminances in nits.
vec3 pq_encode(vec3 nits) {
    const float m1 = 2610.0 / 16384.0, m2 = 2523.0 / 4096.0 * 128.0;
    const float c1 = 3424.0 / 4096.0, c2 = 2413.0 / 4096.0 * 32.0, c3 = 2392.0 / 4096.0 * 32.0;
    vec3 y = pow(clamp(nits / 10000.0, 0.0, 1.0), vec3(m1));
    return pow((c1 + c2 * y) / (1.0 + c3 * y), vec3(m2));
}

// HDR outputs: PQ code values (BT.2020) or scRGB linear values (1.0 = 80 nits) of a display value.
vec3 tonemap_hdr_output(vec3 display) {
    if (kOutput == OUTPUT_SCRGB) return display * (params.paper_white_nits / 80.0);
    // Linear BT.709 -> BT.2020 (ITU-R BT.2087), columns.
    const mat3 to2020 = mat3(vec3(0.627404, 0.069097, 0.016391), vec3(0.329283, 0.919540, 0.088013),
                             vec3(0.043313, 0.011362, 0.895595));
    return pq_encode(max(to2020 * display, vec3(0.0)) * params.paper_white_nits);
}

// Wellons' lowbias32 integer hash.
uint tonemap_hash(uint x) {
    x ^= x >> 16;
    x *= 0x7feb352du;
    x ^= x >> 15;
    x *= 0x846ca68bu;
    x ^= x >> 16;
    return x;
}

// Triangular-PDF noise in (-1, 1).
vec3 tonemap_tpdf_noise(ivec2 p, uint seed) {
    if (kXNoise == 2u) {
        ivec2 q = (p + ivec2(seed & 63u, (seed >> 8) & 63u)) & 63;
        return texelFetch(dither_noise, q, 0).rgb * 2.0 - 1.0;
    }
    if (kXNoise == 1u) {
        uint h1 = tonemap_hash(uint(p.x) * 0x9e3779b9u ^ uint(p.y) * 0x85ebca6bu ^ seed);
        uint h2 = tonemap_hash(h1 ^ 0x68e31da4u);
        uvec3 s3 = ((uvec3(h1) >> uvec3(0, 10, 20)) & 1023u) + ((uvec3(h2) >> uvec3(0, 10, 20)) & 1023u);
        return vec3(s3) * (1.0 / 1024.0) - (1023.0 / 1024.0);
    }
    vec3 n;
    for (int c = 0; c < 3; ++c) {
        uint h = tonemap_hash(uint(p.x) * 0x9e3779b9u ^ tonemap_hash(uint(p.y) ^ (seed * 3u + uint(c)) * 0x85ebca6bu));
        uint h2 = tonemap_hash(h ^ 0x68e31da4u);
        n[c] = float(h >> 8) * (1.0 / 16777216.0) + float(h2 >> 8) * (1.0 / 16777216.0) - 1.0;
    }
    return n;
}

// 2^y without the special-function unit: y = i + f, f in [-1/2, 1/2], the degree-5 Taylor
// polynomial of 2^f (relative error < 3e-6) scaled by adding i to the exponent; y in [-126, 127].
float tonemap_exp2(float y) {
    precise float k = y + 12582912.0;  // 1.5 * 2^23: the low mantissa bits of k are round(y)
    precise float f = y - (k - 12582912.0);
    float q = ((((0.0013333558 * f + 0.0096181291) * f + 0.0555041087) * f + 0.2402265070) * f + 0.6931471806) * f + 1.0;
    return uintBitsToFloat(floatBitsToUint(q) + (floatBitsToUint(k) << 23));
}

vec3 tonemap_srgb_encode(vec3 linear) {
    if (!kXFastEncode) return srgb_encode(linear);
    vec3 y = log2(linear) * (1.0 / 2.4);
    vec3 hi = 1.055 * vec3(tonemap_exp2(y.r), tonemap_exp2(y.g), tonemap_exp2(y.b)) - 0.055;
    return mix(hi, linear * 12.92, lessThanEqual(linear, vec3(0.0031308)));
}

// What the pass writes for `display` (tonemap_display) at pixel p: sRGB-encoded when `encode`
// (UNORM targets), else linear (sRGB targets encode in hardware). The LUT's display values are
// already code values. With dithering the noise is added in the encoded domain (where the 8-bit
// steps are), except to exact black and white.
vec3 tonemap_output(vec3 display, ivec2 p, bool encode) {
    const bool coded = kOperator == TONEMAP_LUT;
    if (!kDither) {
        if (coded) return encode ? display : srgb_decode(display);
        return encode ? tonemap_srgb_encode(display) : display;
    }
    vec3 l = clamp(display, 0.0, 1.0);
    vec3 e = coded ? l : tonemap_srgb_encode(l);
    vec3 noise = tonemap_tpdf_noise(p, params.dither_seed) * params.dither_amplitude;
    bvec3 inside = bvec3(l.r > 0.0 && l.r < 1.0, l.g > 0.0 && l.g < 1.0, l.b > 0.0 && l.b < 1.0);
    e = mix(e, clamp(e + noise, 0.0, 1.0), inside);
    return encode ? e : srgb_decode(e);
}

#endif

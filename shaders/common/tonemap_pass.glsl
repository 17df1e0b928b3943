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
layout(set = 3, binding = 1, std140) uniform AutoExposure { ExposureState state; } auto_exposure;
// TONEMAP_LUT: the baked display transform (display_lut.h), an N^3 RGBA16F 3D texture, linear filter.
layout(set = 3, binding = 2) uniform sampler3D display_lut;
// Dithering: 64 x 64 tiled blue noise, triangular PDF per channel (dither_noise.h), UNORM (n + 1) / 2.
layout(set = 3, binding = 3) uniform sampler2D dither_noise;

// The exposure of this frame: the GlobalUBO's 2^EV, or the adapted one.
float tonemap_exposure() {
    return kAutoExposure ? auto_exposure.state.exposure : global.camera_position_and_exposure.w;
}

layout(push_constant) uniform TonemapParams {
    float reinhard_white;    // 0: white point of the extended Reinhard curve (exposed units)
    uint agx_look;           // 4: 0 none, 1 punchy
    float dither_amplitude;  // 8: one 8-bit step (1/255); used only with kDither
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

// The exposed scene value the operators (other than the seed's ACES) take: NaN and negatives 0,
// +Inf and huge values 65504.
vec3 tonemap_exposed(vec3 hdr, float exposure) {
    const float inf = 1.0 / 0.0;
    return tonemap_sanitize(tonemap_sanitize(hdr, inf) * exposure, 65504.0);
}

// The operator's linear display value in [0, 1]. Same input rules as the seed: NaN and negatives
// black, +Inf white (clamped to a finite limit past every curve's shoulder), debug modes >= 4 pass
// the HDR value through.
vec3 tonemap_display(vec3 hdr, float exposure, uint debug_mode) {
    if (kOperator == TONEMAP_ACES) return tonemap(hdr, exposure, debug_mode);
    if (debug_mode >= 4u) return tonemap_sanitize(hdr, 1.0);
    vec3 x = tonemap_exposed(hdr, exposure);
    if (kOperator == TONEMAP_ACES_HILL) return aces_hill(x);
    if (kOperator == TONEMAP_AGX) return agx(x, params.agx_look);
    if (kOperator == TONEMAP_PBR_NEUTRAL) return pbr_neutral(x);
    if (kOperator == TONEMAP_REINHARD) return reinhard_extended(x, params.reinhard_white);
    // The LUT holds display code values, which tonemap_output() writes as they are.
    if (kOperator == TONEMAP_LUT) {
        return clamp(apply_display_lut(display_lut, x, params.lut_min_ev, params.lut_range_ev), 0.0, 1.0);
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

// Triangular-PDF noise in (-1, 1) at pixel p, times one 8-bit step: one texel of the tiled
// blue-noise table, shifted by the tile offset. Zero without dithering. The callers fetch it next to
// the source texel, before any arithmetic, so that it is not a second dependent fetch.
vec3 tonemap_dither_noise(ivec2 p) {
    if (!kDither) return vec3(0.0);
    uint offset = params.dither_seed;  // x | y << 8
    ivec2 q = (p + ivec2(offset & 63u, (offset >> 8) & 63u)) & 63;
    return (texelFetch(dither_noise, q, 0).rgb * 2.0 - 1.0) * params.dither_amplitude;
}

// Dithering of encoded values `e` (the 8-bit steps are there): `noise` added where `inside` (display
// values strictly between black and white).
vec3 tonemap_dither(vec3 e, bvec3 inside, vec3 noise) {
    return mix(e, clamp(e + noise, 0.0, 1.0), inside);
}

// What the pass writes for `display` (tonemap_display) with the pixel's `noise`
// (tonemap_dither_noise): sRGB-encoded when `encode` (UNORM targets), else linear (sRGB targets
// encode in hardware). The LUT's display values are already code values. With dithering the noise
// is added in the encoded domain (where the 8-bit steps are), except to exact black and white.
vec3 tonemap_output(vec3 display, vec3 noise, bool encode) {
    const bool coded = kOperator == TONEMAP_LUT;
    if (!kDither) {
        if (coded) return encode ? display : srgb_decode(display);
        return encode ? srgb_encode(display) : display;
    }
    vec3 l = clamp(display, 0.0, 1.0);
    vec3 e = coded ? l : srgb_encode(l);
    bvec3 inside = bvec3(l.r > 0.0 && l.r < 1.0, l.g > 0.0 && l.g < 1.0, l.b > 0.0 && l.b < 1.0);
    e = tonemap_dither(e, inside, noise);
    return encode ? e : srgb_decode(e);
}

// The SDR value the pass writes for `hdr` with the pixel's `noise`: tonemap_output(tonemap_display(...)).
// AgX into a UNORM target takes a shortcut to the same values: its 2.2 power and the sRGB encoding
// folded into one power (agx_srgb_encoded).
vec3 tonemap_sdr(vec3 hdr, float exposure, uint debug_mode, vec3 noise, bool encode) {
    if (kOperator == TONEMAP_AGX && encode && debug_mode < 4u) {
        vec3 v = agx_pre_power(tonemap_exposed(hdr, exposure), params.agx_look);
        vec3 e = agx_srgb_encoded(v);
        if (!kDither) return e;
        bvec3 inside = bvec3(v.r > 0.0 && v.r < 1.0, v.g > 0.0 && v.g < 1.0, v.b > 0.0 && v.b < 1.0);
        return tonemap_dither(e, inside, noise);
    }
    return tonemap_output(tonemap_display(hdr, exposure, debug_mode), noise, encode);
}

#endif

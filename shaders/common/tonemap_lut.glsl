// A display transform baked into a 3D LUT (passes/display_lut.h; e.g. an OpenColorIO display/view):
// log2 shaper around 0.18, trilinear interpolation of an N x N*N RGBA16F atlas (texel (r, g + N b)),
// display-encoded code values out. CPU reference: apply_display_lut_reference (display_lut.cpp).
#ifndef HIMALAYA_TONEMAP_LUT_GLSL
#define HIMALAYA_TONEMAP_LUT_GLSL

// `x` exposed linear (sanitized, >= 0); shaper range [min_ev, min_ev + range_ev] around 0.18.
// Trilinear: two bilinear (hardware-filtered) reads of the slices b and b + 1, mixed. The green
// coordinate stays 1/256 texel inside a slice's first and last rows so that the filter footprint
// never reaches the neighbouring slices (filter weights have 8 fractional bits on common hardware).
vec3 apply_display_lut(sampler2D lut, vec3 x, float min_ev, float range_ev) {
    ivec2 size = textureSize(lut, 0);
    float n = float(size.x);
    vec3 t = clamp((log2(x * (1.0 / 0.18)) - min_ev) / range_ev, 0.0, 1.0);
    vec3 c = t * (n - 1.0);
    float b = min(floor(c.b), n - 2.0);
    vec2 uv = vec2(c.r + 0.5, clamp(c.g + 0.5, 0.5 + 1.0 / 256.0, n - 0.5 - 1.0 / 256.0) + b * n);
    vec2 texel = 1.0 / vec2(size);
    vec3 lo = textureLod(lut, uv * texel, 0.0).rgb;
    vec3 hi = textureLod(lut, (uv + vec2(0.0, n)) * texel, 0.0).rgb;
    return mix(lo, hi, c.b - b);
}

#endif

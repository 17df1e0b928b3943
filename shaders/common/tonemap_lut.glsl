// A display transform baked into a 3D LUT (passes/display_lut.h; e.g. an OpenColorIO display/view):
// log2 shaper around 0.18, trilinear interpolation of an N^3 RGBA16F 3D texture (texel (r, g, b)),
// display-encoded code values out. CPU reference: apply_display_lut_reference (display_lut.cpp).
#ifndef HIMALAYA_TONEMAP_LUT_GLSL
#define HIMALAYA_TONEMAP_LUT_GLSL

// `x` exposed linear (sanitized, >= 0); shaper range [min_ev, min_ev + range_ev] around 0.18.
// One hardware-trilinear read of the N^3 RGBA16F texture: texel centres at (i + 0.5) / N, so
// t * (N - 1) + 0.5 lands on them (clamp-to-edge keeps t = 0 and 1 on the outer samples).
vec3 apply_display_lut(sampler3D lut, vec3 x, float min_ev, float range_ev) {
    float n = float(textureSize(lut, 0).x);
    vec3 t = clamp((log2(x * (1.0 / 0.18)) - min_ev) / range_ev, 0.0, 1.0);
    return textureLod(lut, (t * (n - 1.0) + 0.5) / n, 0.0).rgb;
}

#endif

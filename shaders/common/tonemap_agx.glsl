// AgX (Troy Sobotka) in the widely used "minimal" formulation of Benjamin Wrensch (iolite, 2023;
// also three.js/Filament's base): sRGB-primaries inset matrix, log2 encoding over
// [-12.47393, 4.026069] EV around 0.18, the 6th-order polynomial fit of the default sigmoid, an
// optional ASC CDL look (punchy: power 1.35, saturation 1.4), the outset matrix and a 2.2 power
// back to linear display light, clamped to [0, 1]. CPU reference: tonemap_operators.h (agx).
#ifndef HIMALAYA_TONEMAP_AGX_GLSL
#define HIMALAYA_TONEMAP_AGX_GLSL

// The polynomial in Horner form (six multiply-adds per channel).
vec3 agx_sigmoid(vec3 x) {
    return ((((((15.5 * x - 40.14) * x + 31.96) * x - 6.868) * x + 0.4298) * x + 0.1191) * x) - 0.00232;
}

// AgX's display value before its 2.2 power (>= 0): agx() is clamp(pow(this, 2.2), 0, 1).
// `look`: 0 none, 1 punchy.
vec3 agx_pre_power(vec3 color, uint look) {
    const mat3 inset = mat3(vec3(0.842479062253094, 0.0423282422610123, 0.0423756549057051),
                            vec3(0.0784335999999992, 0.878468636469772, 0.0784336),
                            vec3(0.0792237451477643, 0.0791661274605434, 0.879142973793104));
    const mat3 outset = mat3(vec3(1.19687900512017, -0.0528968517574562, -0.0529716355144438),
                             vec3(-0.0980208811401368, 1.15190312990417, -0.0980434501171241),
                             vec3(-0.0990297440797205, -0.0989611768448433, 1.15107367264116));
    const float min_ev = -12.47393;
    const float max_ev = 4.026069;
    vec3 v = inset * color;
    v = clamp(log2(max(v, vec3(1e-10))), min_ev, max_ev);
    v = agx_sigmoid((v - min_ev) / (max_ev - min_ev));
    if (look == 1u) {
        const vec3 lw = vec3(0.2126, 0.7152, 0.0722);
        v = pow(max(v, vec3(0.0)), vec3(1.35));
        float luma = dot(v, lw);
        v = luma + 1.4 * (v - luma);
    }
    return max(outset * v, vec3(0.0));
}

vec3 agx(vec3 color, uint look) {
    return clamp(pow(agx_pre_power(color, look), vec3(2.2)), 0.0, 1.0);
}

// srgb_encode(agx(...)) from agx_pre_power's v with one log2 and one exp2 per channel instead of
// two of each: above the sRGB knee (v^2.2 > 0.0031308, i.e. v > 0.0031308^(1/2.2)) the encoding is
// 1.055 v^(2.2/2.4) - 0.055; below it 12.92 v^2.2, evaluated only where a lane needs it.
vec3 agx_srgb_encoded(vec3 v) {
    const float knee = 0.072721;  // 0.0031308^(1/2.2) = 0.0727213...
    vec3 lv = log2(clamp(v, vec3(1e-30), vec3(1.0)));  // log2(0) is undefined; black takes the low branch
    vec3 e = 1.055 * exp2(lv * (2.2 / 2.4)) - 0.055;
    bvec3 low = lessThanEqual(v, vec3(knee));
    if (any(low)) e = mix(e, 12.92 * exp2(lv * 2.2), low);
    return e;
}

#endif

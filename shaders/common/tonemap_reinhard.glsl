// Extended Reinhard (Reinhard et al. 2002, eq. 4) per channel: x (1 + x / w^2) / (1 + x), which
// reaches 1 at the white point w; clamped to [0, 1]. CPU reference: tonemap_operators.h (reinhard).
#ifndef HIMALAYA_TONEMAP_REINHARD_GLSL
#define HIMALAYA_TONEMAP_REINHARD_GLSL

vec3 reinhard_extended(vec3 x, float white) {
    return clamp(x * (1.0 + x / (white * white)) / (1.0 + x), 0.0, 1.0);
}

#endif

// ACES fitted by Stephen Hill (BakingLab, 2016): sRGB -> ACES AP1-ish input matrix, the fitted
// RRT+ODT rational curve, output matrix back to linear sRGB, clamped to [0, 1]. CPU reference:
// passes/post/include/himalaya/passes/tonemap_operators.h (aces_hill).
#ifndef HIMALAYA_TONEMAP_ACES_HILL_GLSL
#define HIMALAYA_TONEMAP_ACES_HILL_GLSL

vec3 aces_hill(vec3 color) {
    // GLSL matrices are column-major: each vec3 below is a column of Hill's row-major matrix.
    const mat3 input_mat = mat3(vec3(0.59719, 0.07600, 0.02840), vec3(0.35458, 0.90834, 0.13383),
                                vec3(0.04823, 0.01566, 0.83777));
    const mat3 output_mat = mat3(vec3(1.60475, -0.10208, -0.00327), vec3(-0.53108, 1.10813, -0.07276),
                                 vec3(-0.07367, -0.00605, 1.07602));
    vec3 v = input_mat * color;
    vec3 a = v * (v + 0.0245786) - 0.000090537;
    vec3 b = v * (0.983729 * v + 0.4329510) + 0.238081;
    return clamp(output_mat * (a / b), 0.0, 1.0);
}

#endif

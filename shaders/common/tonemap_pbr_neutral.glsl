// Khronos PBR Neutral tone mapper (KhronosGroup/ToneMapping, PBR_Neutral): linear Rec. 709 in,
// linear Rec. 709 in [0, 1] out, exactly the reference formulas (start of compression 0.76,
// desaturation 0.15). CPU reference: tonemap_operators.h (pbr_neutral).
#ifndef HIMALAYA_TONEMAP_PBR_NEUTRAL_GLSL
#define HIMALAYA_TONEMAP_PBR_NEUTRAL_GLSL

vec3 pbr_neutral(vec3 color) {
    const float start_compression = 0.8 - 0.04;
    const float desaturation = 0.15;
    float x = min(color.r, min(color.g, color.b));
    float offset = x < 0.08 ? x - 6.25 * x * x : 0.04;
    color -= offset;
    float peak = max(color.r, max(color.g, color.b));
    if (peak < start_compression) return clamp(color, 0.0, 1.0);
    const float d = 1.0 - start_compression;
    float new_peak = 1.0 - d * d / (peak + d - start_compression);
    color *= new_peak / peak;
    float g = 1.0 - 1.0 / (desaturation * (peak - new_peak) + 1.0);
    return clamp(mix(color, vec3(new_peak), g), 0.0, 1.0);
}

#endif

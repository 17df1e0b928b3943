#version 460
// GPU atrous, step 1: the caller's colour, albedo and normal sanitized into the working images
// (NaN/Inf -> 0; HDR radiance >= 0, LDR clamped to [0, 1] and linearized when sRGB; albedo in
// [0, 1]; normals clamped to [-1, 1] and normalized, or marked absent when shorter than 1e-6).
// Built once more with UNET_IMAGE_INPUTS (atrous_load_img.comp): inputs may be sampled images.
#include "common/atrous.glsl"

layout(local_size_x = 16, local_size_y = 8) in;
layout(set = 0, binding = ATROUS_BINDING_DST, std430) writeonly buffer Dst { vec4 dst[]; };
layout(set = 0, binding = ATROUS_BINDING_ALBEDO, std430) readonly buffer Albedo { uint albedo[]; };
layout(set = 0, binding = ATROUS_BINDING_NORMAL, std430) readonly buffer Normal { uint normal[]; };
layout(set = 0, binding = ATROUS_BINDING_COLOR, std430) readonly buffer Color { uint color[]; };
layout(set = 0, binding = ATROUS_BINDING_GUIDES, std430) writeonly buffer Guides { vec4 guides[]; };
#ifdef UNET_IMAGE_INPUTS
layout(set = 0, binding = ATROUS_BINDING_COLOR_IMAGE) uniform sampler2D color_image;
layout(set = 0, binding = ATROUS_BINDING_ALBEDO_IMAGE) uniform sampler2D albedo_image;
layout(set = 0, binding = ATROUS_BINDING_NORMAL_IMAGE) uniform sampler2D normal_image;
#endif

void main() {
    uvec2 p = gl_GlobalInvocationID.xy;
    if (p.x >= pc.width || p.y >= pc.height) return;
    uint i = p.y * pc.width + p.x;
    vec3 c = UNET_LOAD_INPUT(color, color_image, pc.color_pixel + p.y * pc.color_row + p.x, UNET_FORMAT(pc.formats, UNET_SLOT_COLOR));
    for (uint k = 0u; k < 3u; ++k) {
        float v = atrous_finite_or_zero(c[k]);
        if ((pc.flags & ATROUS_HDR) != 0u) {
            v = max(v, 0.0);
        } else {
            v = clamp(v, 0.0, 1.0);
            if ((pc.flags & ATROUS_SRGB) != 0u) v = unet_linear_from_srgb(v);
        }
        c[k] = v;
    }
    dst[i] = vec4(c, 0.0);
    vec3 a = vec3(0.0);
    if (atrous_has_albedo()) {
        vec3 v = UNET_LOAD_INPUT(albedo, albedo_image, pc.albedo_pixel + p.y * pc.albedo_row + p.x,
                               UNET_FORMAT(pc.formats, UNET_SLOT_ALBEDO));
        for (uint k = 0u; k < 3u; ++k) a[k] = clamp(atrous_finite_or_zero(v[k]), 0.0, 1.0);
    }
    vec4 n = vec4(0.0);
    if (atrous_has_normal()) {
        vec3 v = UNET_LOAD_INPUT(normal, normal_image, pc.normal_pixel + p.y * pc.normal_row + p.x,
                               UNET_FORMAT(pc.formats, UNET_SLOT_NORMAL));
        for (uint k = 0u; k < 3u; ++k) v[k] = clamp(atrous_finite_or_zero(v[k]), -1.0, 1.0);
        float len = sqrt(v.x * v.x + v.y * v.y + v.z * v.z);
        if (len > 1e-6) n = vec4(v / len, 1.0);
    }
    guides[2u * i] = vec4(a, 0.0);
    guides[2u * i + 1u] = n;
}

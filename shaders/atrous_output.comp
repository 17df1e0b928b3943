#version 460
// GPU atrous, last step: remodulated (x max(albedo, 0.01)), x the output scale, NaN/Inf -> 0,
// LDR clamped to [0, 1] (and sRGB-encoded when the input was), written to the caller's image
// in its format (UNET_STORE_RGB: alpha 1 in RGBA, fp16 clamped to +-65504, so it never holds Inf).
#include "common/atrous.glsl"

layout(local_size_x = 16, local_size_y = 8) in;
layout(set = 0, binding = ATROUS_BINDING_OUTPUT, std430) buffer Output { uint out_pixels[]; };  // not writeonly: UNET_STORE_RGB
layout(set = 0, binding = ATROUS_BINDING_STATE, std430) readonly buffer State { float state[]; };
layout(set = 0, binding = ATROUS_BINDING_SRC, std430) readonly buffer Src { vec4 src[]; };
layout(set = 0, binding = ATROUS_BINDING_GUIDES, std430) readonly buffer Guides { vec4 guides[]; };

void main() {
    uvec2 p = gl_GlobalInvocationID.xy;
    if (p.x >= pc.width || p.y >= pc.height) return;
    uint i = p.y * pc.width + p.x;
    vec3 c = src[i].rgb;
    if (atrous_has_albedo()) c *= max(guides[2u * i].rgb, vec3(kAtrousDemodulationEps));
    float inv_scale = state[UNET_STATE_OUTPUT_SCALE];
    for (uint k = 0u; k < 3u; ++k) {
        float v = atrous_finite_or_zero(c[k] * inv_scale);
        if ((pc.flags & ATROUS_HDR) == 0u) v = clamp(v, 0.0, 1.0);
        c[k] = v;
    }
    if ((pc.flags & (ATROUS_HDR | ATROUS_SRGB)) == ATROUS_SRGB) c = srgb_encode(c);
    uint at = pc.out_pixel + p.y * pc.out_row + p.x;
    UNET_STORE_RGB(out_pixels, at, UNET_FORMAT(pc.formats, UNET_SLOT_OUTPUT), c);
}

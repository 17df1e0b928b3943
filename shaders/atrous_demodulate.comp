#version 460
// GPU atrous, step 2: radiance x the input scale (state, from unet_exposure.comp), divided by
// max(albedo, 0.01) when an albedo is given, capped at 1e15.
#include "common/atrous.glsl"

layout(local_size_x = 16, local_size_y = 8) in;
layout(set = 0, binding = ATROUS_BINDING_DST, std430) writeonly buffer Dst { vec4 dst[]; };
layout(set = 0, binding = ATROUS_BINDING_STATE, std430) readonly buffer State { float state[]; };
layout(set = 0, binding = ATROUS_BINDING_SRC, std430) readonly buffer Src { vec4 src[]; };
layout(set = 0, binding = ATROUS_BINDING_GUIDES, std430) readonly buffer Guides { vec4 guides[]; };

void main() {
    uvec2 p = gl_GlobalInvocationID.xy;
    if (p.x >= pc.width || p.y >= pc.height) return;
    uint i = p.y * pc.width + p.x;
    float scale = state[UNET_STATE_INPUT_SCALE];
    vec3 s = vec3(scale);
    if (atrous_has_albedo()) s /= max(guides[2u * i].rgb, vec3(kAtrousDemodulationEps));
    dst[i] = vec4(min(src[i].rgb * s, vec3(kAtrousMaxRadiance)), 0.0);
}

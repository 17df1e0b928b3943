#version 460
// GPU atrous, last step when there is no à-trous pass to fold it into (iterations 0):
// common/atrous_output.glsl.
#include "common/atrous.glsl"

layout(local_size_x = 16, local_size_y = 8) in;
layout(set = 0, binding = ATROUS_BINDING_OUTPUT, std430) buffer Output { uint out_pixels[]; };  // not writeonly: UNET_STORE_RGB
layout(set = 0, binding = ATROUS_BINDING_STATE, std430) readonly buffer State { float state[]; };
layout(set = 0, binding = ATROUS_BINDING_SRC, std430) readonly buffer Src { vec4 src[]; };
layout(set = 0, binding = ATROUS_BINDING_GUIDES, std430) readonly buffer Guides { vec4 guides[]; };
#include "common/atrous_output.glsl"

void main() {
    uvec2 p = gl_GlobalInvocationID.xy;
    if (p.x >= pc.width || p.y >= pc.height) return;
    uint i = p.y * pc.width + p.x;
    atrous_write_output(p, i, src[i].rgb);
}

#version 460
// TonemappingPass, compute variant for storage-capable R8G8B8A8_UNORM targets (headless output):
// the same transform as tonemapping.frag (common/tonemap_pass.glsl), sRGB-encoded in the shader.
// On GPUs whose graphics pipeline is narrow (compute-class parts) this runs near the
// memory-bandwidth floor.
#include "common/bindings.glsl"
#include "common/tonemap_pass.glsl"

layout(local_size_x = 16, local_size_y = 8) in;
layout(set = 3, binding = 0, rgba8) uniform writeonly image2D target;

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    ivec2 size = imageSize(target);
    if (p.x >= size.x || p.y >= size.y) return;
    vec3 hdr = texelFetch(rt_hdr_color, p, 0).rgb;
    vec3 color = tonemap_display(hdr, tonemap_exposure(), global.debug_render_mode);
    imageStore(target, p, vec4(tonemap_output(color, p, true), 1.0));
}

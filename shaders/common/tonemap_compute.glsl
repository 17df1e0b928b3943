// The compute variant of the TonemappingPass (tonemapping*.comp), for a storage target of format
// TONEMAP_TARGET_FORMAT: the same transform as tonemapping.frag (tonemap_pass.glsl). On GPUs whose
// graphics pipeline is narrow (compute-class parts) this runs near the memory-bandwidth floor.
// Each invocation handles kRows pixels of one column, 8 rows apart (a 16 x 8 workgroup covers
// 16 x 8*kRows pixels): all loads are issued before any arithmetic, so more bytes are in flight
// per thread (TonemappingPass::compute_rows()).
#ifndef HIMALAYA_TONEMAP_COMPUTE_GLSL
#define HIMALAYA_TONEMAP_COMPUTE_GLSL

#include "bindings.glsl"
#include "tonemap_pass.glsl"

layout(constant_id = 5) const int kRows = 2;

layout(local_size_x = 16, local_size_y = 8) in;
layout(set = 3, binding = 0, TONEMAP_TARGET_FORMAT) uniform writeonly image2D target;

void main() {
    ivec2 size = imageSize(target);
    ivec2 p0 = ivec2(gl_WorkGroupID.xy) * ivec2(16, 8 * kRows) + ivec2(gl_LocalInvocationID.xy);
    if (p0.x >= size.x || p0.y >= size.y) return;
    vec3 hdr[kRows];
    vec3 noise[kRows];
    for (int i = 0; i < kRows; ++i) {
        ivec2 p = ivec2(p0.x, min(p0.y + 8 * i, size.y - 1));
        hdr[i] = texelFetch(rt_hdr_color, p, 0).rgb;
        noise[i] = tonemap_dither_noise(p);
    }
    const float exposure = tonemap_exposure();
    for (int i = 0; i < kRows; ++i) {
        ivec2 p = ivec2(p0.x, p0.y + 8 * i);
        vec3 out_value = kOutput == OUTPUT_SRGB
                             ? tonemap_sdr(hdr[i], exposure, global.debug_render_mode, noise[i], true)
                             : tonemap_hdr_output(tonemap_display(hdr[i], exposure, global.debug_render_mode));
        if (p.y < size.y) imageStore(target, p, vec4(out_value, 1.0));
    }
}

#endif

#version 460
// Automatic exposure, step 1: a 256-bin histogram of log2 luminance of the tonemapping source
// (Set 2 binding 0), built in shared memory per workgroup and added into the histogram buffer.
#include "common/bindings.glsl"
#include "common/exposure.glsl"

layout(local_size_x = 16, local_size_y = 16) in;
layout(set = 3, binding = 0, std430) buffer Histogram { uint bins[EXPOSURE_BINS]; } histogram;
layout(push_constant) uniform Params {
    float min_log2;
    float log2_range;
} params;

shared uint local_bins[EXPOSURE_BINS];

void main() {
    local_bins[gl_LocalInvocationIndex] = 0u;
    barrier();
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    ivec2 size = textureSize(rt_hdr_color, 0);
    if (p.x < size.x && p.y < size.y) {
        vec3 c = texelFetch(rt_hdr_color, p, 0).rgb;
        float l = dot(c, vec3(0.212671, 0.715160, 0.072169));
        uint bin = exposure_bin(l, params.min_log2, params.log2_range);
        if (bin < EXPOSURE_BINS) atomicAdd(local_bins[bin], 1u);
    }
    barrier();
    uint n = local_bins[gl_LocalInvocationIndex];
    if (n > 0u) atomicAdd(histogram.bins[gl_LocalInvocationIndex], n);
}

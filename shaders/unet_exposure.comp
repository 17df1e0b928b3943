#version 460
// GPU UNet autoexposure, step 2: 0.18 over the geometric mean of the bins brighter than 1e-8, or
// 1 when none is (OIDN); or the caller's input scale. Writes the input and output scales.
#include "common/unet.glsl"

layout(local_size_x = 256) in;
layout(set = 0, binding = 2, std430) buffer State { float state[]; };
layout(push_constant) uniform Params {
    uint bins;         // number of bins (0 with a given scale)
    uint use_given;    // 1: take `given_scale`
    float given_scale;
} pc;

shared float log_sums[256];
shared uint counts[256];

void main() {
    uint lid = gl_LocalInvocationIndex;
    float sum = 0.0;
    uint count = 0u;
    if (pc.use_given == 0u) {
        for (uint b = lid; b < pc.bins; b += 256u) {
            float half_mean = state[UNET_STATE_BINS + b];
            if (half_mean > 0.5e-8) {
                sum += log2(half_mean) + 1.0;
                ++count;
            }
        }
    }
    log_sums[lid] = sum;
    counts[lid] = count;
    barrier();
    for (uint s = 128u; s > 0u; s >>= 1) {
        if (lid < s) {
            log_sums[lid] += log_sums[lid + s];
            counts[lid] += counts[lid + s];
        }
        barrier();
    }
    if (lid == 0u) {
        float scale = pc.given_scale;
        if (pc.use_given == 0u) scale = counts[0] == 0u ? 1.0 : 0.18 / exp2(log_sums[0] / float(counts[0]));
        state[UNET_STATE_INPUT_SCALE] = scale;
        state[UNET_STATE_OUTPUT_SCALE] = scale != 0.0 ? 1.0 / scale : 0.0;
    }
}

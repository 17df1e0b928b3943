#version 460
// Automatic exposure, step 2 (one workgroup): the key luminance of the histogram (log-average of
// bins 1..255, or the luminance below which `percentile` of them lie), the target exposure
// 0.18 / key * 2^compensation, temporal adaptation in log2 space towards it (factor `adapt`; the
// first frame adapts at once), and the histogram cleared for the next frame. No readback.
#include "common/exposure.glsl"

layout(local_size_x = 256) in;
layout(set = 0, binding = 0, std430) buffer Histogram { uint bins[EXPOSURE_BINS]; } histogram;
layout(set = 0, binding = 1, std430) buffer Exposure { ExposureState state; } exposure;
layout(push_constant) uniform Params {
    float min_log2;
    float log2_range;
    float percentile;  // < 0: log-average key
    float compensation_ev;
    float adapt;  // fraction of the way to the target this frame (1 = instant)
    float min_exposure_log2;
    float max_exposure_log2;
} params;

shared uint counts[EXPOSURE_BINS];

// log2 luminance at position `b` (a fractional bin index in [0, 255]) of bins 1..255.
float bin_log2(float b) { return params.min_log2 + b / 255.0 * params.log2_range; }

void main() {
    uint i = gl_LocalInvocationIndex;
    counts[i] = histogram.bins[i];
    barrier();
    if (i == 0u) {
        uint total = 0u;
        for (uint b = 1u; b < EXPOSURE_BINS; ++b) total += counts[b];
        ExposureState s = exposure.state;
        if (total > 0u) {
            float key_log2;
            if (params.percentile < 0.0) {
                float sum = 0.0;
                for (uint b = 1u; b < EXPOSURE_BINS; ++b) sum += float(counts[b]) * bin_log2(float(b) - 0.5);
                key_log2 = sum / float(total);
            } else {
                float want = params.percentile * float(total);
                float below = 0.0;
                key_log2 = bin_log2(255.0);
                for (uint b = 1u; b < EXPOSURE_BINS; ++b) {
                    float c = float(counts[b]);
                    if (c > 0.0 && below + c >= want) {
                        key_log2 = bin_log2(float(b - 1u) + clamp((want - below) / c, 0.0, 1.0));
                        break;
                    }
                    below += c;
                }
            }
            float target = clamp(log2(0.18) - key_log2 + params.compensation_ev, params.min_exposure_log2,
                                 params.max_exposure_log2);
            float current = s.valid != 0u ? log2(s.exposure) : target;
            s.exposure = exp2(mix(current, target, s.valid != 0u ? params.adapt : 1.0));
            s.key_luminance = exp2(key_log2);
            s.valid = 1u;
        } else if (s.valid == 0u) {
            s.exposure = exp2(clamp(params.compensation_ev, params.min_exposure_log2, params.max_exposure_log2));
            s.key_luminance = 0.0;
        }
        s.counted = total;
        exposure.state = s;
    }
    histogram.bins[i] = 0u;
}

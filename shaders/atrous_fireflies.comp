#version 460
// GPU atrous, step 3: each pixel's luminance clamped to firefly_factor x the 3rd-brightest
// luminance of its 24 neighbours (RGB scaled); the variance is reset to 0.
#include "common/atrous.glsl"

layout(local_size_x = 16, local_size_y = 8) in;
layout(set = 0, binding = ATROUS_BINDING_DST, std430) writeonly buffer Dst { vec4 dst[]; };
layout(set = 0, binding = ATROUS_BINDING_SRC, std430) readonly buffer Src { vec4 src[]; };

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (!atrous_inside(p)) return;
    float t0 = 0.0, t1 = 0.0, t2 = 0.0;  // the three brightest, descending
    for (int ky = -2; ky <= 2; ++ky) {
        for (int kx = -2; kx <= 2; ++kx) {
            ivec2 q = p + ivec2(kx, ky);
            if ((kx == 0 && ky == 0) || !atrous_inside(q)) continue;
            float l = atrous_luminance(src[atrous_index(q)].rgb);
            t2 = max(t2, min(t1, l));
            t1 = max(t1, min(t0, l));
            t0 = max(t0, l);
        }
    }
    vec3 c = src[atrous_index(p)].rgb;
    float l = atrous_luminance(c);
    float limit = pc.firefly_factor * t2;
    float ratio = limit / max(l, 1e-30);
    float s = l > limit ? ratio : 1.0;
    dst[atrous_index(p)] = vec4(c * s, 0.0);
}

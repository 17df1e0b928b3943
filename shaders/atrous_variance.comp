#version 460
// GPU atrous, step 4: each pixel's luminance variance from its guide-weighted 5x5 neighbourhood
// (the centre weighs 1). The guide weights of the 3x3 neighbours are stored for the à-trous
// passes (the guides do not change between them).
#include "common/atrous.glsl"

layout(local_size_x = 16, local_size_y = 8) in;
layout(set = 0, binding = ATROUS_BINDING_DST, std430) writeonly buffer Dst { vec4 dst[]; };
layout(set = 0, binding = ATROUS_BINDING_SRC, std430) readonly buffer Src { vec4 src[]; };
layout(set = 0, binding = ATROUS_BINDING_GUIDES, std430) readonly buffer Guides { vec4 guides[]; };
layout(set = 0, binding = ATROUS_BINDING_WEIGHTS, std430) writeonly buffer Weights { vec4 weights[]; };

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (!atrous_inside(p)) return;
    uint i = atrous_index(p);
    vec4 ap = guides[2u * i], np = guides[2u * i + 1u];
    float sw = 0.0, sl = 0.0, sl2 = 0.0;
    float ring[8];
    for (int ky = -2; ky <= 2; ++ky) {
        for (int kx = -2; kx <= 2; ++kx) {
            ivec2 q = p + ivec2(kx, ky);
            bool in_ring = abs(kx) <= 1 && abs(ky) <= 1 && (kx != 0 || ky != 0);
            if (!atrous_inside(q)) {
                if (in_ring) ring[atrous_ring_slot(kx, ky)] = -1.0;
                continue;
            }
            uint j = atrous_index(q);
            float w = kx == 0 && ky == 0 ? 1.0 : atrous_guide_weight(ap, np, guides[2u * j], guides[2u * j + 1u]);
            if (in_ring) ring[atrous_ring_slot(kx, ky)] = w;
            float l = atrous_luminance(src[j].rgb);
            sw += w;
            sl += w * l;
            sl2 += w * l * l;
        }
    }
    weights[2u * i] = vec4(ring[0], ring[1], ring[2], ring[3]);
    weights[2u * i + 1u] = vec4(ring[4], ring[5], ring[6], ring[7]);
    float mean = sl / sw;
    dst[i] = vec4(src[i].rgb, max(0.0, sl2 / sw - mean * mean));
}

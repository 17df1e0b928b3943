#version 460
// GPU UNet, portable path: one 3x3 convolution (+ bias, ReLU) as a shared-memory tiled kernel.
// A workgroup covers 16x8 px x 16 output channels (one N-block, gl_WorkGroupID.z), one pixel per
// invocation with 16 fp32 accumulators. Per 16-channel K-chunk, the 18x10 px input tile (fp16 in
// the arena, fp32 in shared memory, zero outside the tensor) and the chunk's 9x16x16 weights are
// staged in shared memory (27.3 KiB: room for a sub-pixel chunk's 16 taps). Stores round to fp16
// (unet_pack_half2).
// Fusions: a nearest 2x upsample of source 0 is folded into the loads (up0 1: read at (x/2, y/2))
// or sub-pixel decomposed (up0 2: a 10x6 px half-resolution tile, 4 taps of the pixel's phase;
// denoise/gpu/src/unet_conv_kernel.h); a concatenation is source 0's chunks followed by source 1's;
// mode 1 max-pools 2x2 in the epilogue; mode 2 is the last layer: the output transform, written to
// the caller's image.
// Weights: [N-block][K-chunk][tap][16 in][16 out] fp32 (16 sub-pixel taps for source 0's chunks
// with up0 2); bias [O padded to 16].
#include "common/unet.glsl"

layout(local_size_x = 16, local_size_y = 8) in;
layout(set = 0, binding = 0, std430) buffer Arena { uint arena[]; };  // fp16 pairs
layout(set = 0, binding = 1, std430) readonly buffer Weights { float weights[]; };
layout(set = 0, binding = 2, std430) readonly buffer State { float state[]; };
layout(set = 0, binding = 6, std430) buffer Output { uint out_pixels[]; };  // not writeonly: UNET_STORE_RGB
layout(push_constant) uniform Params {
    uint src0;      // word offset of source 0 in the arena
    uint src1;      // word offset of source 1 (the skip of a concatenation)
    uint dst;       // word offset of the destination (modes 0 and 1)
    uint weights;   // float offset of this layer's weights
    uint bias;      // float offset of this layer's bias
    uint chunks0;   // K-chunks read from source 0
    uint chunks1;   // K-chunks read from source 1
    uint up0;       // 1: source 0 is at half resolution (nearest 2x upsample)
    uint width;     // convolution resolution
    uint height;
    uint mode;      // 0 store, 1 store 2x2 max-pooled, 2 output transform
    uint out_pixel; // mode 2: first pixel and row stride (pixels) of the output image
    uint out_row;
    uint image_width;  // mode 2: the caller's image size (the crop of the padded tensor)
    uint image_height;
    uint transfer;
    uint hdr;
    float rcp_norm_scale;
    uint out_format;  // mode 2: UNET_FORMAT of the output image (UNET_STORE_RGB)
    uint keep_x;  // mode 2: tensor pixel written to out_pixel (a tile's kept region starts there)
    uint keep_y;
} pc;

const uint kTileW = 16u;
const uint kTileH = 8u;
const uint kHaloW = kTileW + 2u;
const uint kHaloH = kTileH + 2u;
const uint kTileFloats = kHaloW * kHaloH * 16u;  // 2880
const uint kTapWeights = 16u * 16u;
const uint kSubW = kTileW / 2u + 2u;  // the half-resolution tile of a sub-pixel chunk
const uint kSubH = kTileH / 2u + 2u;
const uint kThreads = kTileW * kTileH;

shared float s_in[kTileFloats];
shared vec4 s_w[16u * kTapWeights / 4u];  // [tap][16 in][4 x vec4 out]

// acc += the staged input pixel at float `sbase` x the staged weights of tap `t`.
void accumulate(uint sbase, uint t, inout vec4 a0, inout vec4 a1, inout vec4 a2, inout vec4 a3) {
    uint wrow = t * 64u;
    for (uint ci = 0u; ci < 16u; ++ci) {
        float v = s_in[sbase + ci];
        uint k = wrow + ci * 4u;
        a0 += v * s_w[k];
        a1 += v * s_w[k + 1u];
        a2 += v * s_w[k + 2u];
        a3 += v * s_w[k + 3u];
    }
}

void main() {
    uint lx = gl_LocalInvocationID.x;
    uint ly = gl_LocalInvocationID.y;
    uint lid = gl_LocalInvocationIndex;
    int x0 = int(gl_WorkGroupID.x * kTileW);
    int y0 = int(gl_WorkGroupID.y * kTileH);
    uint nb = gl_WorkGroupID.z;
    int w = int(pc.width);
    int h = int(pc.height);
    uint chunks = pc.chunks0 + pc.chunks1;

    // Four vec4 accumulators rather than a float[16]: no dynamically indexed array in the hot loop.
    uint b = pc.bias + nb * 16u;
    vec4 a0 = vec4(weights[b], weights[b + 1u], weights[b + 2u], weights[b + 3u]);
    vec4 a1 = vec4(weights[b + 4u], weights[b + 5u], weights[b + 6u], weights[b + 7u]);
    vec4 a2 = vec4(weights[b + 8u], weights[b + 9u], weights[b + 10u], weights[b + 11u]);
    vec4 a3 = vec4(weights[b + 12u], weights[b + 13u], weights[b + 14u], weights[b + 15u]);

    uint taps0 = pc.up0 == 2u ? 16u : 9u;
    uint block_taps = pc.chunks0 * taps0 + pc.chunks1 * 9u;
    for (uint kc = 0u; kc < chunks; ++kc) {
        barrier();
        bool sub = kc < pc.chunks0 && pc.up0 == 2u;
        uint shift = 0u;
        uint base;
        if (kc < pc.chunks0) {
            shift = min(pc.up0, 1u);
            base = pc.src0 + kc * uint(w >> shift) * uint(h >> shift) * 8u;
        } else {
            base = pc.src1 + (kc - pc.chunks0) * uint(w) * uint(h) * 8u;
        }
        uint sw = uint(w) >> shift;
        if (sub) {  // the source's pixels (x0/2 - 1 .. x0/2 + 8, y0/2 - 1 .. y0/2 + 4)
            int sh = h >> 1;
            for (uint i = lid; i < kSubW * kSubH * 8u; i += kThreads) {
                uint p = i >> 3;
                int gx = x0 / 2 + int(p % kSubW) - 1;
                int gy = y0 / 2 + int(p / kSubW) - 1;
                vec2 v = vec2(0.0);
                if (gx >= 0 && gy >= 0 && gx < int(sw) && gy < sh)
                    v = unpackHalf2x16(arena[base + (uint(gy) * sw + uint(gx)) * 8u + (i & 7u)]);
                s_in[2u * i] = v.x;
                s_in[2u * i + 1u] = v.y;
            }
        } else {
            for (uint i = lid; i < kTileFloats / 2u; i += kThreads) {
                uint p = i >> 3;
                int gx = x0 + int(p % kHaloW) - 1;
                int gy = y0 + int(p / kHaloW) - 1;
                vec2 v = vec2(0.0);
                if (gx >= 0 && gy >= 0 && gx < w && gy < h)
                    v = unpackHalf2x16(arena[base + ((uint(gy) >> shift) * sw + (uint(gx) >> shift)) * 8u + (i & 7u)]);
                s_in[2u * i] = v.x;
                s_in[2u * i + 1u] = v.y;
            }
        }
        uint taps = sub ? 16u : 9u;
        uint first_tap = kc <= pc.chunks0 ? kc * taps0 : pc.chunks0 * taps0 + (kc - pc.chunks0) * 9u;
        uint wbase = pc.weights + (nb * block_taps + first_tap) * kTapWeights;
        for (uint i = lid; i < taps * kTapWeights / 4u; i += kThreads) {
            uint k = wbase + 4u * i;
            s_w[i] = vec4(weights[k], weights[k + 1u], weights[k + 2u], weights[k + 3u]);
        }
        barrier();
        if (sub) {  // phase (lx & 1, ly & 1): x0 and y0 are even
            uint phase = (ly & 1u) * 2u + (lx & 1u);
            for (uint t = 0u; t < 4u; ++t) {
                uint sx = (lx >> 1) + (lx & 1u) + (t & 1u);
                uint sy = (ly >> 1) + (ly & 1u) + (t >> 1);
                accumulate((sy * kSubW + sx) * 16u, phase * 4u + t, a0, a1, a2, a3);
            }
        } else {
            for (uint t = 0u; t < 9u; ++t)
                accumulate(((ly + t / 3u) * kHaloW + lx + t % 3u) * 16u, t, a0, a1, a2, a3);
        }
    }
    float acc[16] = float[16](a0.x, a0.y, a0.z, a0.w, a1.x, a1.y, a1.z, a1.w, a2.x, a2.y, a2.z, a2.w, a3.x, a3.y,
                              a3.z, a3.w);
    for (uint co = 0u; co < 16u; ++co) acc[co] = max(acc[co], 0.0);

    int x = x0 + int(lx);
    int y = y0 + int(ly);
    if (pc.mode == 0u) {
        if (x < w && y < h) {
            uint at = pc.dst + ((nb * uint(h) + uint(y)) * uint(w) + uint(x)) * 8u;
            for (uint co = 0u; co < 8u; ++co) arena[at + co] = unet_pack_half2(acc[2u * co], acc[2u * co + 1u]);
        }
    } else if (pc.mode == 1u) {
        barrier();
        for (uint co = 0u; co < 16u; ++co) s_in[lid * 16u + co] = acc[co];
        barrier();
        if (lx < kTileW / 2u && ly < kTileH / 2u) {
            uint pw = uint(w) / 2u, ph = uint(h) / 2u;
            uint px = uint(x0) / 2u + lx, py = uint(y0) / 2u + ly;
            uint top = (2u * ly * kTileW + 2u * lx) * 16u;
            uint bottom = top + kTileW * 16u;
            if (px < pw && py < ph) {
                uint at = pc.dst + ((nb * ph + py) * pw + px) * 8u;
                float m[16];
                for (uint co = 0u; co < 16u; ++co)
                    m[co] = max(max(s_in[top + co], s_in[top + 16u + co]), max(s_in[bottom + co], s_in[bottom + 16u + co]));
                for (uint co = 0u; co < 8u; ++co) arena[at + co] = unet_pack_half2(m[2u * co], m[2u * co + 1u]);
            }
        }
    } else {
        int kx = x - int(pc.keep_x);
        int ky = y - int(pc.keep_y);
        if (kx >= 0 && ky >= 0 && kx < int(pc.image_width) && ky < int(pc.image_height)) {
            float scale = state[UNET_STATE_OUTPUT_SCALE];
            bool hdr = pc.hdr != 0u;
            vec3 rgb = vec3(unet_decode_color(acc[0], scale, pc.transfer, hdr, pc.rcp_norm_scale),
                            unet_decode_color(acc[1], scale, pc.transfer, hdr, pc.rcp_norm_scale),
                            unet_decode_color(acc[2], scale, pc.transfer, hdr, pc.rcp_norm_scale));
            uint at = pc.out_pixel + uint(ky) * pc.out_row + uint(kx);
            UNET_STORE_RGB(out_pixels, at, pc.out_format, rgb);
        }
    }
}

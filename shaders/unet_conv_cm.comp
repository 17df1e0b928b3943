#version 460
// GPU UNet, fast path: one 3x3 convolution (+ bias, ReLU) as an implicit GEMM on cooperative
// matrices (fp16 operands, fp32 accumulation; docs/gpu-unet.md). M = pixels, N = output channels,
// K = taps x 16-channel input chunks. Built in variants (cmake: CM_ROWS, CM_NF, CM_EMULATE, CM_KHR
// = VK_KHR_cooperative_matrix instead of VK_NV_cooperative_matrix, CM_SUBPIXEL (below),
// CM_ACC16 = fp16 accumulators, CM_PREFETCH = the next dense chunk read into registers during this
// one's MMAs):
//   workgroup = 4 subgroups of 32; it covers (4 CM_ROWS) rows x 32 px x (16 CM_NF) output channels.
//   A subgroup owns CM_ROWS consecutive rows x 2 fragments of 16 px x CM_NF N-blocks: 2 CM_ROWS
//   CM_NF accumulators (fp32; fp16 with CM_ACC16), preloaded with the bias.
// Per K-chunk, the (4 CM_ROWS + 2) x 34 px input tile (fp16, zero outside the tensor, CM_PX uvec4
// per pixel: 48 B on the GPU against bank conflicts) and the chunk's 9 x CM_NF weight tiles are
// staged in shared memory. The loop runs kx -> input row -> output rows, so each A fragment is
// loaded once per (input row, kx) and feeds up to 3 output rows (with CM_ROWS 4: 36 A + 18 B loads
// for 144 MMAs per chunk).
// Fusions as the portable kernel (shaders/unet_conv.comp): nearest 2x upsample of source 0 in the
// loads, concatenation = source 0's chunks then source 1's, mode 1 max-pools 2x2 in the epilogue
// (vertical max of two row accumulators, horizontal through shared memory), mode 2 is the output
// transform into the caller's image. The epilogue stages fp32 tiles through shared memory and
// stores whole pixels (32 B) with edge guards.
// Sub-pixel layers (up0 2, mode 0 only; denoise/gpu/src/unet_conv_kernel.h): fragment f of a row
// holds the 16 pixels of x phase f (x0 + 2i + f), so each MMA has one phase. Source 0's chunks
// stage an 18 x (2 CM_ROWS + 2) px half-resolution tile and run two passes, one per y phase, each
// with its 8 weight tiles x CM_NF staged (4 taps instead of 9: 8 CM_ROWS CM_NF MMAs per chunk
// instead of 18 CM_ROWS CM_NF); the skip's chunks read the full-resolution tile with a 2-pixel row
// stride; the epilogue maps pixel x0 + p back to fragment p & 1, row p / 2.
// Weights: [K-chunk][tap][N-block padded to CM_NF][16 in][16 out] fp16 (16 sub-pixel taps for
// source 0's chunks with up0 2); bias [N-block][16][16] fp32.
#if CM_KHR
#extension GL_KHR_cooperative_matrix : require
#extension GL_KHR_memory_scope_semantics : require
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_EXT_shader_explicit_arithmetic_types_float16 : require
#elif !CM_EMULATE
#extension GL_NV_cooperative_matrix : require
#extension GL_KHR_memory_scope_semantics : require
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_EXT_shader_explicit_arithmetic_types_float16 : require
#endif
#extension GL_EXT_control_flow_attributes : require
#include "common/unet.glsl"

#ifndef CM_PREFETCH  // 1: each dense chunk's tile and weights are read into registers during the
#define CM_PREFETCH 0  // previous chunk's MMAs (variants "... prefetch"; GpuUnet::tune picks)
#endif
// CM_SUBPIXEL 0: the build for layers without the sub-pixel decomposition; 1: for those with it
// (unet_conv_cmsub_*). Two builds, not one that branches on pc.up0: with the branch, the operand
// strides were run-time values and the kernel carried both paths' code and registers — on the
// H100 every layer ran 1.6-3.6x slower (docs/gpu-unet.md, "Speed").
#ifndef CM_SUBPIXEL
#define CM_SUBPIXEL 0
#endif

// The GPU build unrolls the tile loops (constant accumulator indices: registers); the emulated one
// keeps them loops, or lavapipe's compile of the four variants takes many minutes.
#if CM_EMULATE
#define CM_UNROLL [[dont_unroll]]
#else
#define CM_UNROLL [[unroll]]
#endif

layout(local_size_x = 128) in;
layout(set = 0, binding = 0, std430) buffer Arena { uvec4 arena[]; };
layout(set = 0, binding = 1, std430) readonly buffer Weights { uvec4 wbuf[]; };
layout(set = 0, binding = 2, std430) readonly buffer State { float state[]; };
layout(set = 0, binding = 6, std430) buffer Output { uint out_pixels[]; };  // not writeonly: UNET_STORE_RGB
layout(push_constant) uniform Params {
    uint src0;  // word offsets (multiples of 4) in the arena
    uint src1;
    uint dst;
    uint weights;  // word offsets in the weight buffer
    uint bias;
    uint chunks0;
    uint chunks1;
    uint up0;
    uint width;
    uint height;
    uint mode;  // 0 store, 1 store 2x2 max-pooled, 2 output transform
    uint out_pixel;
    uint out_row;
    uint image_width;
    uint image_height;
    uint transfer;
    uint hdr;
    float rcp_norm_scale;
    uint out_format;  // mode 2: UNET_FORMAT of the output image (UNET_STORE_RGB)
    uint keep_x;  // mode 2: tensor pixel written to out_pixel (a tile's kept region starts there)
    uint keep_y;
    uint out_blocks;  // real N-blocks (the weights are padded to a multiple of CM_NF)
} pc;

#if CM_EMULATE
const uint CM_PX = 2u;  // 32 B per pixel: fits lavapipe's 32 KiB
#else
const uint CM_PX = 3u;
#endif
const uint kRows = 4u * CM_ROWS;
const uint kHaloW = 34u;
const uint kHaloH = kRows + 2u;
const uint kTilePixels = kHaloW * kHaloH;
const uint kSubW = 18u;  // the half-resolution tile of a sub-pixel chunk
const uint kSubH = kRows / 2u + 2u;
const uint kStage = 128u;  // uvec4 per subgroup of staging: 2 fragments x 16 px x 16 fp32

shared uvec4 s_in[kTilePixels * CM_PX];
shared uvec4 s_w[9u * CM_NF * 32u];  // [tap][N-block][16 in][16 out] fp16

#include "common/coopmat.glsl"

uint acc_index(uint r, uint f, uint n) {
    return (r * 2u + f) * CM_NF + n;
}

// Staged channels 4j..4j+3 of pixel `p` (0..31) of subgroup `sg`.
vec4 staged(uint sg, uint p, uint j) {
    return uintBitsToFloat(s_in[sg * kStage + (p >> 4) * 64u + (p & 15u) * 4u + j]);
}

// 16 channels as one fp16 arena pixel (2 uvec4 from uvec4 `at`).
void store_channels(uint at, vec4 c0, vec4 c1, vec4 c2, vec4 c3) {
    arena[at] = uvec4(unet_pack_half2(c0.x, c0.y), unet_pack_half2(c0.z, c0.w), unet_pack_half2(c1.x, c1.y),
                      unet_pack_half2(c1.z, c1.w));
    arena[at + 1u] = uvec4(unet_pack_half2(c2.x, c2.y), unet_pack_half2(c2.z, c2.w), unet_pack_half2(c3.x, c3.y),
                           unet_pack_half2(c3.z, c3.w));
}

// Word i (pixel i / 2, half i & 1) of a dense chunk's (kRows + 2) x 34 px input tile: zero
// outside the tensor; `shift` 1 reads source 0 through the nearest 2x upsample.
uvec4 dense_word(uint base, uint shift, uint sw, int x0, int y0, uint i) {
    uint p = i >> 1;
    int gx = x0 + int(p % kHaloW) - 1;
    int gy = y0 + int(p / kHaloW) - 1;
    if (gx < 0 || gy < 0 || gx >= int(pc.width) || gy >= int(pc.height)) return uvec4(0u);
    return arena[base + ((uint(gy) >> shift) * sw + (uint(gx) >> shift)) * 2u + (i & 1u)];
}

// Word i of the chunk's 9 x CM_NF weight tiles.
uvec4 weight_word(uint first_tap, uint nb0, uint padded_blocks, uint i) {
    uint t = i / (CM_NF * 32u);
    uint rest = i % (CM_NF * 32u);
    return wbuf[pc.weights / 4u + ((first_tap + t) * padded_blocks + nb0) * 32u + rest];
}

// Where K-chunk kc's plane starts (uvec4), its upsample shift, row length and first tap.
void chunk_source(uint kc, uint taps0, out uint base, out uint shift, out uint sw, out uint first_tap) {
    uint w = pc.width, h = pc.height;
    shift = 0u;
    if (kc < pc.chunks0) {
        shift = min(pc.up0, 1u);
        base = pc.src0 / 4u + kc * (w >> shift) * (h >> shift) * 2u;
    } else {
        base = pc.src1 / 4u + (kc - pc.chunks0) * w * h * 2u;
    }
    sw = w >> shift;
    first_tap = kc <= pc.chunks0 ? kc * taps0 : pc.chunks0 * taps0 + (kc - pc.chunks0) * 9u;
}

#if CM_PREFETCH
const uint kInRegs = (kTilePixels * 2u + 127u) / 128u;  // per invocation
const uint kWRegs = (9u * CM_NF * 32u + 127u) / 128u;

// This invocation's words of dense chunk kc (tile and weights) into registers.
void load_chunk(uint kc, int x0, int y0, uint nb0, uint padded_blocks, uint taps0, out uvec4 pin[kInRegs],
                out uvec4 pwt[kWRegs]) {
    uint base, shift, sw, first_tap;
    chunk_source(kc, taps0, base, shift, sw, first_tap);
    uint lid = gl_LocalInvocationIndex;
    CM_UNROLL for (uint j = 0u; j < kInRegs; ++j) {
        uint i = lid + j * 128u;
        pin[j] = i < kTilePixels * 2u ? dense_word(base, shift, sw, x0, y0, i) : uvec4(0u);
    }
    CM_UNROLL for (uint j = 0u; j < kWRegs; ++j) {
        uint i = lid + j * 128u;
        pwt[j] = i < 9u * CM_NF * 32u ? weight_word(first_tap, nb0, padded_blocks, i) : uvec4(0u);
    }
}
#endif

void main() {
    uint lid = gl_LocalInvocationIndex;
    uint sg = CM_SUBGROUP;
    int x0 = int(gl_WorkGroupID.x * 32u);
    int y0 = int(gl_WorkGroupID.y * kRows);
    uint nb0 = gl_WorkGroupID.z * CM_NF;
    uint padded_blocks = (pc.out_blocks + CM_NF - 1u) / CM_NF * CM_NF;
    int w = int(pc.width);
    int h = int(pc.height);
    uint chunks = pc.chunks0 + pc.chunks1;

    CM_ACC acc[CM_ROWS * 2 * CM_NF];
    CM_UNROLL for (uint r = 0u; r < CM_ROWS; ++r)
        CM_UNROLL for (uint f = 0u; f < 2u; ++f)
            CM_UNROLL for (uint n = 0u; n < CM_NF; ++n)
                CM_LOAD_BIAS(acc[acc_index(r, f, n)], pc.bias / 4u + (nb0 + n) * 64u);

    const bool sub_layer = CM_SUBPIXEL != 0;  // pc.up0 == 2u
    uint taps0 = sub_layer ? 16u : 9u;
    uint frag_step = sub_layer ? 1u : 16u;  // staged pixels from fragment 0 to fragment 1
    uint a_stride = sub_layer ? 2u * CM_PX : CM_PX;
#if CM_PREFETCH
    uvec4 pin[kInRegs];
    uvec4 pwt[kWRegs];
    bool prefetched = false;
#endif
    for (uint kc = 0u; kc < chunks; ++kc) {
        barrier();
        bool sub = sub_layer && kc < pc.chunks0;
        uint base, shift, sw, first_tap;  // this chunk's plane (uvec4), upsample shift, row, first tap
        chunk_source(kc, taps0, base, shift, sw, first_tap);
        if (sub) {  // the source's pixels (x0/2 - 1 .. x0/2 + 16, y0/2 - 1 .. y0/2 + kRows/2)
            int sh = h >> 1;
            for (uint i = lid; i < kSubW * kSubH * 2u; i += 128u) {
                uint p = i >> 1;
                int gx = x0 / 2 + int(p % kSubW) - 1;
                int gy = y0 / 2 + int(p / kSubW) - 1;
                uvec4 v = uvec4(0u);
                if (gx >= 0 && gy >= 0 && gx < int(sw) && gy < sh)
                    v = arena[base + (uint(gy) * sw + uint(gx)) * 2u + (i & 1u)];
                s_in[p * CM_PX + (i & 1u)] = v;
            }
            CM_UNROLL for (uint py = 0u; py < 2u; ++py) {  // unrolled: constant accumulator indices
                if (py == 1u) barrier();  // the y-phase-0 weights are used up
                for (uint i = lid; i < 8u * CM_NF * 32u; i += 128u) {
                    uint t = i / (CM_NF * 32u);
                    uint rest = i % (CM_NF * 32u);
                    s_w[i] = wbuf[pc.weights / 4u + ((first_tap + py * 8u + t) * padded_blocks + nb0) * 32u + rest];
                }
                barrier();
                // Output row r = 2 j + py of this subgroup reads staged rows sg CM_ROWS/2 + py + j + ty;
                // fragment px, tap tx reads staged pixels i + px + tx = i + c.
                CM_UNROLL for (uint c = 0u; c < 3u; ++c) {
                    CM_OPERAND_B b[4 * CM_NF];  // [px][ty][n] for tx = c - px
                    CM_UNROLL for (uint px = 0u; px < 2u; ++px) {
                        if (c >= px && c - px < 2u) {
                            CM_UNROLL for (uint ty = 0u; ty < 2u; ++ty)
                                CM_UNROLL for (uint n = 0u; n < CM_NF; ++n)
                                    CM_LOAD_B(b[(px * 2u + ty) * CM_NF + n],
                                              ((px * 4u + ty * 2u + c - px) * CM_NF + n) * 32u, 2u);
                        }
                    }
                    CM_UNROLL for (uint ir = 0u; ir <= CM_ROWS / 2u; ++ir) {
                        CM_OPERAND_A a;
                        CM_LOAD_A(a, ((sg * (CM_ROWS / 2u) + py + ir) * kSubW + c) * CM_PX, CM_PX);
                        CM_UNROLL for (uint j = 0u; j < CM_ROWS / 2u; ++j) {
                            if (ir >= j && ir - j < 2u) {
                                CM_UNROLL for (uint px = 0u; px < 2u; ++px) {
                                    if (c >= px && c - px < 2u) {
                                        CM_UNROLL for (uint n = 0u; n < CM_NF; ++n)
                                            CM_MAD(acc[acc_index(2u * j + py, px, n)], a,
                                                   b[(px * 2u + ir - j) * CM_NF + n]);
                                    }
                                }
                            }
                        }
                    }
                }
            }
            continue;
        }
#if CM_PREFETCH
        // The chunk's words were read into registers while the previous chunk computed (the
        // first dense chunk reads them here); next chunk's are read below, before this one's MMAs.
        if (!prefetched) load_chunk(kc, x0, y0, nb0, padded_blocks, taps0, pin, pwt);
        CM_UNROLL for (uint j = 0u; j < kInRegs; ++j) {
            uint i = lid + j * 128u;
            if (i < kTilePixels * 2u) s_in[(i >> 1) * CM_PX + (i & 1u)] = pin[j];
        }
        CM_UNROLL for (uint j = 0u; j < kWRegs; ++j) {
            uint i = lid + j * 128u;
            if (i < 9u * CM_NF * 32u) s_w[i] = pwt[j];
        }
        barrier();
        prefetched = kc + 1u < chunks;
        if (prefetched) load_chunk(kc + 1u, x0, y0, nb0, padded_blocks, taps0, pin, pwt);
#else
        for (uint i = lid; i < kTilePixels * 2u; i += 128u) s_in[(i >> 1) * CM_PX + (i & 1u)] =
            dense_word(base, shift, sw, x0, y0, i);
        for (uint i = lid; i < 9u * CM_NF * 32u; i += 128u) s_w[i] = weight_word(first_tap, nb0, padded_blocks, i);
        barrier();
#endif

        CM_UNROLL for (uint kx = 0u; kx < 3u; ++kx) {
            CM_OPERAND_B b[3 * CM_NF];
            CM_UNROLL for (uint ky = 0u; ky < 3u; ++ky)
                CM_UNROLL for (uint n = 0u; n < CM_NF; ++n)
                    CM_LOAD_B(b[ky * CM_NF + n], ((ky * 3u + kx) * CM_NF + n) * 32u, 2u);
            CM_UNROLL for (uint ir = 0u; ir < CM_ROWS + 2u; ++ir) {
                CM_UNROLL for (uint f = 0u; f < 2u; ++f) {
                    CM_OPERAND_A a;
                    CM_LOAD_A(a, ((sg * CM_ROWS + ir) * kHaloW + f * frag_step + kx) * CM_PX, a_stride);
                    CM_UNROLL for (uint r = 0u; r < CM_ROWS; ++r) {
                        if (ir >= r && ir - r < 3u) {
                            CM_UNROLL for (uint n = 0u; n < CM_NF; ++n)
                                CM_MAD(acc[acc_index(r, f, n)], a, b[(ir - r) * CM_NF + n]);
                        }
                    }
                }
            }
        }
    }

    [[unroll]] for (uint k = 0u; k < CM_ROWS * 2u * CM_NF; ++k)
        for (int i = 0; i < CM_LEN(acc[k]); ++i) CM_AT(acc[k], i) = max(CM_AT(acc[k], i), CM_ACC_T(0.0));

    uint lsg = lid >> 5;  // the subgroup whose staged pixels this invocation writes out
    uint lp = lid & 31u;
    if (pc.mode == 1u) {
        uint pw = uint(w) / 2u, ph = uint(h) / 2u;
        [[unroll]] for (uint r = 0u; r < CM_ROWS; r += 2u) {
            [[unroll]] for (uint n = 0u; n < CM_NF; ++n) {
                barrier();
                [[unroll]] for (uint f = 0u; f < 2u; ++f) {
                    CM_ACC m = acc[acc_index(r, f, n)];
                    for (int i = 0; i < CM_LEN(m); ++i)
                        CM_AT(m, i) = max(CM_AT(m, i), CM_AT(acc[acc_index(r + 1u, f, n)], i));
                    CM_STAGE(m, sg * kStage + f * 64u);
                }
                barrier();
                uint nb = nb0 + n;
                uint px = uint(x0) / 2u + (lp & 15u);
                uint py = (uint(y0) + lsg * CM_ROWS + r) / 2u;
                if (lp < 16u && nb < pc.out_blocks && px < pw && py < ph) {
                    uint p = lp * 2u;
                    store_channels(pc.dst / 4u + ((nb * ph + py) * pw + px) * 2u,
                                   max(staged(lsg, p, 0u), staged(lsg, p + 1u, 0u)),
                                   max(staged(lsg, p, 1u), staged(lsg, p + 1u, 1u)),
                                   max(staged(lsg, p, 2u), staged(lsg, p + 1u, 2u)),
                                   max(staged(lsg, p, 3u), staged(lsg, p + 1u, 3u)));
                }
            }
        }
    } else {
        [[unroll]] for (uint r = 0u; r < CM_ROWS; ++r) {
            [[unroll]] for (uint n = 0u; n < CM_NF; ++n) {
                barrier();
                [[unroll]] for (uint f = 0u; f < 2u; ++f) CM_STAGE(acc[acc_index(r, f, n)], sg * kStage + f * 64u);
                barrier();
                uint nb = nb0 + n;
                int x = x0 + int(lp);
                int y = y0 + int(lsg * CM_ROWS + r);
                if (pc.mode == 0u) {
                    uint sp = sub_layer ? ((lp & 1u) << 4) | (lp >> 1) : lp;  // staged pixel of x
                    if (x < w && y < h && nb < pc.out_blocks)
                        store_channels(pc.dst / 4u + ((nb * uint(h) + uint(y)) * uint(w) + uint(x)) * 2u,
                                       staged(lsg, sp, 0u), staged(lsg, sp, 1u), staged(lsg, sp, 2u),
                                       staged(lsg, sp, 3u));
                } else if (nb == 0u && x >= int(pc.keep_x) && y >= int(pc.keep_y) &&
                           x - int(pc.keep_x) < int(pc.image_width) && y - int(pc.keep_y) < int(pc.image_height)) {
                    vec4 q = staged(lsg, lp, 0u);
                    float scale = state[UNET_STATE_OUTPUT_SCALE];
                    bool hdr = pc.hdr != 0u;
                    vec3 rgb = vec3(unet_decode_color(q.x, scale, pc.transfer, hdr, pc.rcp_norm_scale),
                                    unet_decode_color(q.y, scale, pc.transfer, hdr, pc.rcp_norm_scale),
                                    unet_decode_color(q.z, scale, pc.transfer, hdr, pc.rcp_norm_scale));
                    uint at = pc.out_pixel + uint(y - int(pc.keep_y)) * pc.out_row + uint(x - int(pc.keep_x));
                    UNET_STORE_RGB(out_pixels, at, pc.out_format, rgb);
                }
            }
        }
    }
}

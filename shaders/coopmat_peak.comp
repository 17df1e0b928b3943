#version 460
// Cooperative-matrix throughput probe (the brief's gate, docs/gpu-unet.md "Speed"): each of the 4
// subgroups of a workgroup runs PEAK_CHAINS independent chains of 16x16x16 multiply-adds on
// registers only, pc.iterations steps, with the matrix layer of the UNet's fast path
// (common/coopmat.glsl: VK_NV_cooperative_matrix, or VK_KHR_cooperative_matrix with CM_KHR;
// fp32 or, with CM_ACC16, fp16 accumulators). A and B are read from the buffer (not constants);
// the chains' sum is written back only when pc.store is set, which the compiler cannot know, so
// no work is dead. FLOPs = workgroups x 4 x PEAK_CHAINS x iterations x 8192.
#if CM_KHR
#extension GL_KHR_cooperative_matrix : require
#else
#extension GL_NV_cooperative_matrix : require
#endif
#extension GL_KHR_memory_scope_semantics : require
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_EXT_shader_explicit_arithmetic_types_float16 : require
#extension GL_EXT_control_flow_attributes : require

layout(local_size_x = 128) in;
layout(set = 0, binding = 0, std430) buffer Data { uvec4 wbuf[]; };
layout(push_constant) uniform Params {
    uint iterations;
    uint store;
} pc;

shared uvec4 s_in[4u * 64u];  // A (16 x 16 fp16 = 32 uvec4), then the result staging per subgroup
shared uvec4 s_w[32];         // B

#include "common/coopmat.glsl"

void main() {
    uint lid = gl_LocalInvocationIndex;
    if (lid < 32u) {
        s_in[lid] = wbuf[lid];
        s_w[lid] = wbuf[32u + lid];
    }
    barrier();
    CM_OPERAND_A a;
    CM_OPERAND_B b;
    CM_LOAD_A(a, 0u, 2u);
    CM_LOAD_B(b, 0u, 2u);
    CM_ACC acc[PEAK_CHAINS];
    [[unroll]] for (uint j = 0u; j < PEAK_CHAINS; ++j) acc[j] = CM_ACC(CM_ACC_T(0.0));
    for (uint i = 0u; i < pc.iterations; ++i) {
        [[unroll]] for (uint j = 0u; j < PEAK_CHAINS; ++j) CM_MAD(acc[j], a, b);
    }
    [[unroll]] for (uint j = 1u; j < PEAK_CHAINS; ++j)
        for (int k = 0; k < CM_LEN(acc[0]); ++k) CM_AT(acc[0], k) += CM_AT(acc[j], k);
    if (pc.store != 0u) {
        barrier();
        CM_STAGE(acc[0], CM_SUBGROUP * 64u);
        barrier();
        wbuf[64u + lid] = s_in[lid];  // every workgroup the same words: only kept alive
    }
}

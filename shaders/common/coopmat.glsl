// The matrix layer of the GPU UNet's fast path (shaders/unet_conv_cm.comp): every cooperative-matrix
// operation the kernel uses, as macros over 16x16 tiles, so that the kernel reads the same with
// VK_NV_cooperative_matrix (CM_EMULATE 0), with VK_KHR_cooperative_matrix (CM_KHR 1: A, B and
// accumulators are distinct types there; built with trixie's glslang) and with the emulation
// (CM_EMULATE 1) that runs its indexing on lavapipe.
//
// Operands: A = 16 pixels x 16 channels from s_in (fp16, row stride in uvec4), B = 16 x 16 weights
// from s_w (fp16), accumulator = 16 pixels x 16 output channels (fp32). Element-wise access of an
// accumulator (CM_LEN, CM_AT) touches this invocation's elements in an implementation-defined
// mapping that is the same for every accumulator: element-wise max of two accumulators is exact.
//
// Emulation: a "subgroup" is 32 consecutive invocations whatever the device's subgroup size; lane l
// holds elements l + 32 i (row-major) of an accumulator; an A or B operand is its position in
// shared memory, read at the multiply (the kernel loads operands and multiplies them between the
// same two barriers). Include after the declarations of s_in, s_w (shared uvec4) and wbuf.
//
// CM_ACC16 1: fp16 accumulators (OIDN's choice below its high quality; half the registers). The
// bias is loaded and the epilogue staged as fp32 through a conversion; the emulation rounds each
// accumulator to fp16 after every multiply-add (as a 16x16x16 MMA into fp16 does once per step).
// CM_ACC_T is an accumulator element's type.
#ifndef CM_ACC16
#define CM_ACC16 0
#endif
#ifndef CM_KHR
#define CM_KHR 0
#endif
#ifndef HIMALAYA_COOPMAT_GLSL
#define HIMALAYA_COOPMAT_GLSL

#if CM_EMULATE

struct CmAcc {
    float v[8];
};
#define CM_OPERAND_A uvec2  // (first uvec4, row stride in uvec4)
#define CM_OPERAND_B uvec2
#define CM_ACC CmAcc
#define CM_ACC_T float
#define CM_LEN(c) 8
#define CM_AT(c, i) c.v[i]
#define CM_LOAD_A(m, elem, stride) m = uvec2(elem, stride)
#define CM_LOAD_B(m, elem, stride) m = uvec2(elem, stride)

float cm_half(uvec4 q, uint k) {
    return unpackHalf2x16(q[(k >> 1) & 3u])[k & 1u];
}

float cm_acc_round(float x) {
#if CM_ACC16
    return unpackHalf2x16(packHalf2x16(vec2(x, 0.0))).x;
#else
    return x;
#endif
}

void cm_mad(inout CmAcc c, uvec2 a, uvec2 b) {
    uint lane = gl_LocalInvocationIndex & 31u;
    for (uint i = 0u; i < 8u; ++i) {
        uint e = lane + 32u * i;
        uint row = e >> 4;
        uint col = e & 15u;
        float s = 0.0;
        for (uint k = 0u; k < 16u; ++k)
            s += cm_half(s_in[a.x + row * a.y + (k >> 3)], k) * cm_half(s_w[b.x + k * b.y + (col >> 3)], col);
        c.v[i] = cm_acc_round(c.v[i] + s);
    }
}
#define CM_MAD(c, a, b) cm_mad(c, a, b)

// Accumulator <- 16x16 fp32 block at uvec4 `elem` of the weight buffer (row stride 4 uvec4).
void cm_load_bias(out CmAcc c, uint elem) {
    uint lane = gl_LocalInvocationIndex & 31u;
    for (uint i = 0u; i < 8u; ++i) {
        uint e = lane + 32u * i;
        c.v[i] = cm_acc_round(uintBitsToFloat(wbuf[elem + (e >> 4) * 4u + ((e & 15u) >> 2)][e & 3u]));
    }
}
#define CM_LOAD_BIAS(c, elem) cm_load_bias(c, elem)

// s_in <- accumulator as fp32 rows of 16 (4 uvec4) from uvec4 `elem`.
void cm_stage(CmAcc c, uint elem) {
    uint lane = gl_LocalInvocationIndex & 31u;
    for (uint i = 0u; i < 8u; ++i) {
        uint e = lane + 32u * i;
        s_in[elem + (e >> 4) * 4u + ((e & 15u) >> 2)][e & 3u] = floatBitsToUint(c.v[i]);
    }
}
#define CM_STAGE(c, elem) cm_stage(c, elem)
#define CM_SUBGROUP (gl_LocalInvocationIndex >> 5)

#else  // the including shader enables GL_KHR_ or GL_NV_cooperative_matrix and its companions

#if CM_KHR  // A, B and accumulators are distinct types; loads and stores take a layout
#define CM_OPERAND_A coopmat<float16_t, gl_ScopeSubgroup, 16, 16, gl_MatrixUseA>
#define CM_OPERAND_B coopmat<float16_t, gl_ScopeSubgroup, 16, 16, gl_MatrixUseB>
#define CM_ACC32 coopmat<float, gl_ScopeSubgroup, 16, 16, gl_MatrixUseAccumulator>
#define CM_ACC16_T coopmat<float16_t, gl_ScopeSubgroup, 16, 16, gl_MatrixUseAccumulator>
#define CM_LOAD(m, buf, elem, stride) coopMatLoad(m, buf, elem, stride, gl_CooperativeMatrixLayoutRowMajor)
#define CM_STORE(m, buf, elem, stride) coopMatStore(m, buf, elem, stride, gl_CooperativeMatrixLayoutRowMajor)
#define CM_MAD(c, a, b) c = coopMatMulAdd(a, b, c)
#else
#define CM_OPERAND_A fcoopmatNV<16, gl_ScopeSubgroup, 16, 16>
#define CM_OPERAND_B CM_OPERAND_A
#define CM_ACC32 fcoopmatNV<32, gl_ScopeSubgroup, 16, 16>
#define CM_ACC16_T fcoopmatNV<16, gl_ScopeSubgroup, 16, 16>
#define CM_LOAD(m, buf, elem, stride) coopMatLoadNV(m, buf, elem, stride, false)
#define CM_STORE(m, buf, elem, stride) coopMatStoreNV(m, buf, elem, stride, false)
#define CM_MAD(c, a, b) c = coopMatMulAddNV(a, b, c)
#endif
#if CM_ACC16
#define CM_ACC CM_ACC16_T
#define CM_ACC_T float16_t
#else
#define CM_ACC CM_ACC32
#define CM_ACC_T float
#endif
#define CM_LEN(c) c.length()
#define CM_AT(c, i) c[i]
#define CM_LOAD_A(m, elem, stride) CM_LOAD(m, s_in, elem, stride)
#define CM_LOAD_B(m, elem, stride) CM_LOAD(m, s_w, elem, stride)
#if CM_ACC16
#define CM_LOAD_BIAS(c, elem)                  \
    do {                                       \
        CM_ACC32 cm_bias;                      \
        CM_LOAD(cm_bias, wbuf, elem, 4u);      \
        c = CM_ACC(cm_bias);                   \
    } while (false)
#define CM_STAGE(c, elem) CM_STORE(CM_ACC32(c), s_in, elem, 4u)
#else
#define CM_LOAD_BIAS(c, elem) CM_LOAD(c, wbuf, elem, 4u)
#define CM_STAGE(c, elem) CM_STORE(c, s_in, elem, 4u)
#endif
#define CM_SUBGROUP gl_SubgroupID

#endif

#endif

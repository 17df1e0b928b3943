#version 460
// TonemappingPass, compute variant for R8G8B8A8_UNORM storage targets (SDR, sRGB-encoded in the shader; headless output); the body is
// common/tonemap_compute.glsl.
#define TONEMAP_TARGET_FORMAT rgba8
#include "common/tonemap_compute.glsl"

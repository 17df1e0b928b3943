#version 460
// TonemappingPass, compute variant for R16G16B16A16_UNORM storage targets (HDR10 PQ code values: PNG16 stills); the body is
// common/tonemap_compute.glsl.
#define TONEMAP_TARGET_FORMAT rgba16
#include "common/tonemap_compute.glsl"

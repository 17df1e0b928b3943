#version 460
// TonemappingPass, compute variant for R16G16B16A16_SFLOAT storage targets (scRGB linear values); the body is
// common/tonemap_compute.glsl.
#define TONEMAP_TARGET_FORMAT rgba16f
#include "common/tonemap_compute.glsl"

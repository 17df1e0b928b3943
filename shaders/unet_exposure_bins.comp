#version 460
// GPU UNet autoexposure, step 1 (OIDN's bins): one workgroup per ~16x16 px bin with integer
// bounds, each bin's mean luminance of the sanitized color. Luminance is divided by the bin area
// (and halved) before summing, so a bin of +Inf pixels (FLT_MAX after clamping) stays finite;
// unet_exposure.comp undoes the halving. Built once more with UNET_IMAGE_INPUTS
// (unet_exposure_bins_img.comp) for a colour that is a sampled image.
#include "common/unet.glsl"

layout(local_size_x = 16, local_size_y = 16) in;
layout(set = 0, binding = 2, std430) buffer State { float state[]; };
layout(set = 0, binding = 3, std430) readonly buffer Color { uint color[]; };
#ifdef UNET_IMAGE_INPUTS
layout(set = 0, binding = 7) uniform sampler2D color_image;  // GpuUnet's binding (not GpuAtrous's)
#endif
layout(push_constant) uniform Params {
    uint color_pixel;  // first pixel of the image in `color`
    uint color_row;    // row stride in pixels
    uint width;
    uint height;
    uint bins_x;
    uint bins_y;
    uint formats;  // UNET_FORMAT of the colour (slot 0)
} pc;

shared float partial[256];

void main() {
    uint j = gl_WorkGroupID.x;
    uint i = gl_WorkGroupID.y;
    uint y0 = i * pc.height / pc.bins_y, y1 = (i + 1) * pc.height / pc.bins_y;
    uint x0 = j * pc.width / pc.bins_x, x1 = (j + 1) * pc.width / pc.bins_x;
    uint x = x0 + gl_LocalInvocationID.x;
    uint y = y0 + gl_LocalInvocationID.y;
    float l = 0.0;
    if (x < x1 && y < y1) {
        vec3 c = UNET_LOAD_INPUT(color, color_image, pc.color_pixel + y * pc.color_row + x, UNET_FORMAT(pc.formats, UNET_SLOT_COLOR));
        c = vec3(unet_nan_to_zero(c.r), unet_nan_to_zero(c.g), unet_nan_to_zero(c.b));
        c = clamp(c, vec3(0.0), vec3(UNET_FLT_MAX)) * (0.5 / float((y1 - y0) * (x1 - x0)));
        l = dot(c, vec3(0.212671, 0.715160, 0.072169));
    }
    uint lid = gl_LocalInvocationIndex;
    partial[lid] = l;
    barrier();
    for (uint s = 128u; s > 0u; s >>= 1) {
        if (lid < s) partial[lid] += partial[lid + s];
        barrier();
    }
    if (lid == 0u) state[UNET_STATE_BINS + i * pc.bins_x + j] = partial[0];
}

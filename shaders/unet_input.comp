#version 460
// GPU UNet input transform: color (PU / sRGB / linear with the input scale), albedo, normal, NaN
// and Inf sanitized, written as the 16-channel network input; zero outside the image (padding to
// a multiple of 16, in the encoded domain), as fp16. Built once more with UNET_IMAGE_INPUTS
// (unet_input_img.comp): inputs may then be sampled images.
#include "common/unet.glsl"

layout(local_size_x = 16, local_size_y = 8) in;
layout(set = 0, binding = 0, std430) writeonly buffer Arena { uint arena[]; };  // fp16 pairs
layout(set = 0, binding = 2, std430) readonly buffer State { float state[]; };
layout(set = 0, binding = 3, std430) readonly buffer Color { uint color[]; };
layout(set = 0, binding = 4, std430) readonly buffer Albedo { uint albedo[]; };
layout(set = 0, binding = 5, std430) readonly buffer Normal { uint normal[]; };
#ifdef UNET_IMAGE_INPUTS
layout(set = 0, binding = 7) uniform sampler2D color_image;
layout(set = 0, binding = 8) uniform sampler2D albedo_image;
layout(set = 0, binding = 9) uniform sampler2D normal_image;
#endif
layout(push_constant) uniform Params {
    uint color_pixel;
    uint color_row;
    uint albedo_pixel;
    uint albedo_row;
    uint normal_pixel;
    uint normal_row;
    uint width;   // image
    uint height;
    uint padded_width;
    uint padded_height;
    uint dst;       // word offset of the input tensor in the arena
    uint channels;  // 3, 6 or 9
    uint transfer;
    uint hdr;
    float norm_scale;
    uint formats;  // UNET_FORMAT of each image
    uint tensor_x;  // tensor pixel of image pixel (0, 0) of this region (tiles)
    uint tensor_y;
} pc;

void main() {
    uint x = gl_GlobalInvocationID.x;
    uint y = gl_GlobalInvocationID.y;
    if (x >= pc.padded_width || y >= pc.padded_height) return;
    float v[16];
    for (uint c = 0u; c < 16u; ++c) v[c] = 0.0;
    int ix = int(x) - int(pc.tensor_x);
    int iy = int(y) - int(pc.tensor_y);
    if (ix >= 0 && iy >= 0 && ix < int(pc.width) && iy < int(pc.height)) {
        uint px = uint(ix);
        uint py = uint(iy);
        float scale = state[UNET_STATE_INPUT_SCALE];
        vec3 rgb = UNET_LOAD_INPUT(color, color_image, pc.color_pixel + py * pc.color_row + px, UNET_FORMAT(pc.formats, UNET_SLOT_COLOR));
        for (uint c = 0u; c < 3u; ++c) v[c] = unet_encode_color(rgb[c], scale, pc.transfer, pc.hdr != 0u, pc.norm_scale);
        if (pc.channels >= 6u) {
            vec3 a = UNET_LOAD_INPUT(albedo, albedo_image, pc.albedo_pixel + py * pc.albedo_row + px, UNET_FORMAT(pc.formats, UNET_SLOT_ALBEDO));
            for (uint c = 0u; c < 3u; ++c) v[3u + c] = clamp(unet_nan_to_zero(a[c]), 0.0, 1.0);
        }
        if (pc.channels >= 9u) {
            vec3 n = UNET_LOAD_INPUT(normal, normal_image, pc.normal_pixel + py * pc.normal_row + px, UNET_FORMAT(pc.formats, UNET_SLOT_NORMAL));
            for (uint c = 0u; c < 3u; ++c) v[6u + c] = clamp(unet_nan_to_zero(n[c]), -1.0, 1.0) * 0.5 + 0.5;
        }
    }
    uint at = pc.dst + (y * pc.padded_width + x) * 8u;
    for (uint c = 0u; c < 8u; ++c) arena[at + c] = unet_pack_half2(v[2u * c], v[2u * c + 1u]);
}

#version 460
// TonemappingPass, graphics variant: a fullscreen triangle writing an sRGB target (the hardware
// encodes) or, with kEncodeSrgb, a UNORM target (the shader encodes; the original went dark there).
#include "common/bindings.glsl"
#include "common/tonemap.glsl"

layout(constant_id = 0) const bool kEncodeSrgb = false;

layout(location = 0) out vec4 out_color;

void main() {
    vec3 hdr = texelFetch(rt_hdr_color, ivec2(gl_FragCoord.xy), 0).rgb;
    vec3 color = tonemap(hdr, global.camera_position_and_exposure.w, global.debug_render_mode);
    if (kEncodeSrgb) color = srgb_encode(color);
    out_color = vec4(color, 1.0);
}

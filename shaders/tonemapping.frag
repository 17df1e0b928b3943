#version 460
// TonemappingPass, graphics variant: a fullscreen triangle writing an sRGB target (the hardware
// encodes) or, with kEncodeSrgb, a UNORM target (the shader encodes; the original went dark there).
// The transform itself is common/tonemap_pass.glsl, shared with tonemapping.comp.
#include "common/bindings.glsl"
#include "common/tonemap_pass.glsl"

layout(constant_id = 0) const bool kEncodeSrgb = false;

layout(location = 0) out vec4 out_color;

void main() {
    ivec2 p = ivec2(gl_FragCoord.xy);
    vec3 hdr = texelFetch(rt_hdr_color, p, 0).rgb;
    vec3 noise = tonemap_dither_noise(p);
    const float exposure = tonemap_exposure();
    const uint mode = global.debug_render_mode;
    out_color = vec4(kOutput == OUTPUT_SRGB ? tonemap_sdr(hdr, exposure, mode, noise, kEncodeSrgb)
                                            : tonemap_hdr_output(tonemap_display(hdr, exposure, mode)),
                     1.0);
}

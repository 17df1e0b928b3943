// The GPU atrous' last step, shared by atrous_output.comp and the last à-trous pass
// (atrous_pass_final.comp: atrous_pass.comp with ATROUS_FINAL): radiance `c` of pixel p remodulated (x max(albedo,
// 0.01)), x the output scale, NaN/Inf -> 0, LDR clamped to [0, 1] (and sRGB-encoded when the input
// was), written to the caller's image in its format (UNET_STORE_RGB: alpha 1 in RGBA, fp16 clamped
// to +-65504, so it never holds Inf). The including shader declares `out_pixels`, `state` and
// `guides` (common/atrous.glsl's bindings).
#ifndef HIMALAYA_ATROUS_OUTPUT_GLSL
#define HIMALAYA_ATROUS_OUTPUT_GLSL

void atrous_write_output(uvec2 p, uint i, vec3 c) {
    if (atrous_has_albedo()) c *= max(guides[2u * i].rgb, vec3(kAtrousDemodulationEps));
    float inv_scale = state[UNET_STATE_OUTPUT_SCALE];
    for (uint k = 0u; k < 3u; ++k) {
        float v = atrous_finite_or_zero(c[k] * inv_scale);
        if ((pc.flags & ATROUS_HDR) == 0u) v = clamp(v, 0.0, 1.0);
        c[k] = v;
    }
    if ((pc.flags & (ATROUS_HDR | ATROUS_SRGB)) == ATROUS_SRGB) c = srgb_encode(c);
    uint at = pc.out_pixel + p.y * pc.out_row + p.x;
    UNET_STORE_RGB(out_pixels, at, UNET_FORMAT(pc.formats, UNET_SLOT_OUTPUT), c);
}

#endif

#pragma once
// A display transform baked into a 3D LUT (TonemapOperator::kLut), e.g. an OpenColorIO display/view
// (passes/ocio_display.h). The LUT is indexed by a log2 shaper of the exposed scene-linear value,
// t = (log2(x / 0.18) - shaper_min_ev) / (shaper_max_ev - shaper_min_ev) clamped to [0, 1] (0 and
// values below the range give t = 0), and holds display-encoded code values in [0, 1] that the
// pass writes as they are. Interpolation is trilinear, in the shader (hardware-filtered RGBA16F) and
// in the CPU reference.
//
// Threading: a plain value; any thread.
#include <cstdint>
#include <string>
#include <vector>

namespace himalaya::passes {

struct DisplayLut {
    uint32_t size = 0;  // samples per axis (2..128)
    float shaper_min_ev = -12.5f;
    float shaper_max_ev = 12.5f;
    // size^3 RGB triples, red fastest, then green, then blue: index ((b * size + g) * size + r) * 3.
    std::vector<float> rgb;
    std::string description;  // e.g. "OCIO config.ocio: sRGB / Filmic"
};

// The shaper coordinate of one exposed linear channel value (NaN and negatives -> 0).
[[nodiscard]] double display_lut_shaper(const DisplayLut& lut, double x);
// The inverse: the linear value at shaper coordinate t (what baking evaluates).
[[nodiscard]] double display_lut_unshaper(const DisplayLut& lut, double t);
// CPU reference of the shader: shaper, trilinear interpolation; writes the code values.
void apply_display_lut_reference(const DisplayLut& lut, const double in[3], double out[3]);
// An identity-like LUT of `size` (the shaper's own curve normalised to [0, 1]); for benches/tests.
[[nodiscard]] DisplayLut make_shaper_display_lut(uint32_t size);

}  // namespace himalaya::passes

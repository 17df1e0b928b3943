#pragma once
// OpenColorIO (2.1+) display transforms for the TonemappingPass: a config's scene-linear ->
// display/view (+ look) processor, evaluated by OpenColorIO's own CPU processor on the LUT's
// shaper grid and so baked into a DisplayLut (display_lut.h) that the pass applies on the GPU.
// Optional module (himalaya::ocio), present when OpenColorIO was found at build time.
//
// Threading: free functions; any thread (each call opens its own config).
#include <himalaya/base/result.h>
#include <himalaya/passes/display_lut.h>

#include <span>
#include <string>
#include <vector>

namespace himalaya::passes {

struct OcioDisplaySettings {
    std::string config;      // config.ocio path; empty: $OCIO
    std::string display;     // empty: the config's default display
    std::string view;        // empty: the display's default view
    std::string look;        // empty: the view's own looks; else this look (or comma-separated list)
    uint32_t lut_size = 65;  // samples per axis of the baked LUT (2..128)
};

// Opens the config and checks the names. Errors (kInvalidArgument, one line): no config given and
// $OCIO unset; a config OpenColorIO cannot load (its message); an unknown display, view or look,
// listing the valid names.
[[nodiscard]] Status check_ocio_display(const OcioDisplaySettings& settings);

// Bakes the transform into a DisplayLut (shaper -12.5..+12.5 EV around 0.18, Filmic's own range).
[[nodiscard]] Result<DisplayLut> bake_ocio_display(const OcioDisplaySettings& settings);

// OpenColorIO's CPU processor of the same transform on linear RGB triples (the reference the
// baked LUT is tested against); returns the display code values.
[[nodiscard]] Result<std::vector<float>> apply_ocio_display_cpu(const OcioDisplaySettings& settings,
                                                                std::span<const float> rgb);

}  // namespace himalaya::passes

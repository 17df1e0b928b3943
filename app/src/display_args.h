#pragma once
// The display-transform flags `render`, `tonemap` and `view` share (--tonemap, --agx-look,
// --reinhard-white, --no-dither, --exposure, --exposure-key, --exposure-percentile,
// --exposure-adaptation, --ocio-config/-display/-view/-look/-lut-size), declared and validated in
// one place. `--tonemap ocio` (or any --ocio-* flag) bakes the OpenColorIO transform into the
// pass's LUT.
#include <himalaya/passes/tonemap_operators.h>

#include <CLI/CLI.hpp>

#include <string>

namespace himalaya::app {

struct DisplayArgs {
    std::string tonemap;  // empty: aces (sRGB output) or none (PQ output)
    std::string agx_look = "none";
    float reinhard_white = 4.0f;
    bool no_dither = false;
    bool static_dither = false;
    std::string exposure = "manual";       // manual (2^--ev) or auto
    std::string exposure_key = "average";  // auto: average (log-average) or percentile
    float exposure_percentile = 0.5f;
    float exposure_adaptation = 0.0f;  // 1/s; 0 = instant
    std::string ocio_config;           // --ocio-config (else $OCIO)
    std::string ocio_display;
    std::string ocio_view;
    std::string ocio_look;
    uint32_t ocio_lut_size = 65;
    std::string output_transform = "srgb";  // srgb (8-bit) or pq (PNG16 HDR10; render/tonemap)
    float paper_white = 203.0f;             // nits of display value 1.0 for HDR outputs
};

void add_display_options(CLI::App* cmd, DisplayArgs& args);
// --output-transform and --paper-white (render and tonemap: the commands that write files).
void add_output_options(CLI::App* cmd, DisplayArgs& args);

// One clear error per bad value (the unknown-name errors list the valid names). Dithering is on
// unless --no-dither (it only ever applies to 8-bit targets). With --exposure auto, `ev` (--ev)
// is the compensation on top of the automatic exposure.
[[nodiscard]] Result<passes::TonemapSettings> make_tonemap_settings(const DisplayArgs& args, float ev);

}  // namespace himalaya::app

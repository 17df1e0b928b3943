#pragma once
// The flags `render` and `view` share (scene, mode, size, samples, exposure, path tracing,
// denoising), declared and validated in one place.
#include <himalaya/renderer/renderer.h>
#include "display_args.h"

#include <CLI/CLI.hpp>

#include <string>

namespace himalaya::app {

struct RenderArgs {
    std::string scene = "cornell";
    std::string mode = "pt";
    uint32_t width = 0;
    uint32_t height = 0;
    uint32_t spp = 0;
    float ev = 0.0f;
    uint32_t seed = 0;
    uint32_t max_bounces = 8;
    uint32_t debug_mode = 0;
    std::string denoise = "on";
    std::string denoiser = "atrous";
    std::string weights;
    DisplayArgs display;
};

// Declares --scene --mode --width --height --spp --ev --seed --max-bounces --debug-mode --denoise
// --denoiser --weights and the display flags (display_args.h) on `cmd`; `spp_help` describes --spp for this command.
void add_render_options(CLI::App* cmd, RenderArgs& args, const char* spp_help);

// Validates the flags (one clear error per bad value) and builds the renderer settings; probes the
// denoiser backend so a missing backend fails before any rendering or window.
[[nodiscard]] Result<renderer::RenderSettings> make_render_settings(const RenderArgs& args);

}  // namespace himalaya::app

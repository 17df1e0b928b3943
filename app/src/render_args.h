#pragma once
// The flags `render` and `view` share (scene, mode, size, samples, exposure, path tracing,
// denoising), declared and validated in one place.
#include <himalaya/renderer/renderer.h>
#include <himalaya/scene/scene.h>
#include "display_args.h"

#include <CLI/CLI.hpp>

#include <string>

namespace himalaya::app {

// --env FILE --env-rotation DEG --env-intensity X: a lat-long HDR map replacing the scene's
// environment (render, view, bench).
struct EnvironmentArgs {
    std::string file;
    float rotation_degrees = 0.0f;
    float intensity = 1.0f;
};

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
    std::string denoise_device = "auto";  // --denoise-device: auto, gpu or cpu
    std::string weights;
    std::string quality = "high";  // --quality: the denoiser's fast, balanced or high
    EnvironmentArgs env;
    bool describe = false;  // --describe: print what a random:SEED scene holds and exit
    DisplayArgs display;
    // Set by add_render_options: whether --width / --height were given (one alone is an error).
    const CLI::Option* width_option = nullptr;
    const CLI::Option* height_option = nullptr;
};

// Declares --env, --env-rotation and --env-intensity on `cmd`.
void add_environment_options(CLI::App* cmd, EnvironmentArgs& env);

// Loads `scene` (scene::load_scene) and, when env.file is set, lights it with that map (one clear
// error for a bad value or an unreadable map).
[[nodiscard]] Result<scene::Scene> load_render_scene(const std::string& scene, const EnvironmentArgs& env);

// Declares --scene --mode --width --height --spp --ev --seed --max-bounces --debug-mode --denoise
// --denoiser --weights --describe and the display flags (display_args.h) on `cmd`; `spp_help` describes --spp
// for this command.
void add_render_options(CLI::App* cmd, RenderArgs& args, const char* spp_help);

// Declares --describe on `cmd` (render, view and bench frame share its meaning).
void add_describe_option(CLI::App* cmd, bool& describe);

// --describe: prints what the random scene `scene` ("random:SEED") holds, one line per category,
// on stdout, plus a line for an --env override. Needs no device. Fails (kInvalidArgument) for any
// other scene name or a bad seed.
[[nodiscard]] Status print_scene_description(const std::string& scene, const EnvironmentArgs& env);

// Validates the flags (one clear error per bad value) and builds the renderer settings; probes the
// denoiser backend so a missing backend fails before any rendering or window.
[[nodiscard]] Result<renderer::RenderSettings> make_render_settings(const RenderArgs& args);

// "atrous", or "unet, weights <file>" (the file the path tracer's colour + albedo + normal use), for
// the summary line of render.
[[nodiscard]] std::string describe_denoiser(const denoise::DenoiseBackendOptions& options);

}  // namespace himalaya::app

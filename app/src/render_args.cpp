#include "render_args.h"

#include <himalaya/denoise/backends.h>

namespace himalaya::app {

void add_render_options(CLI::App* cmd, RenderArgs& args, const char* spp_help) {
    cmd->add_option("--scene", args.scene, "cornell, furnace, or a .gltf/.glb file")->capture_default_str();
    cmd->add_option("--mode", args.mode, "pt (path tracing) or raster")->capture_default_str();
    cmd->add_option("--width", args.width, "image width")->capture_default_str();
    cmd->add_option("--height", args.height, "image height")->capture_default_str();
    cmd->add_option("--spp", args.spp, spp_help)->capture_default_str();
    cmd->add_option("--ev", args.ev, "exposure in EV (multiplier 2^EV)")->capture_default_str();
    cmd->add_option("--seed", args.seed, "random seed of the path tracer")->capture_default_str();
    cmd->add_option("--max-bounces", args.max_bounces, "path length limit")->capture_default_str();
    cmd->add_option("--debug-mode", args.debug_mode, "debug render mode (>= 4: passthrough)")->capture_default_str();
    cmd->add_option("--denoise", args.denoise, "on or off (path tracing)")->capture_default_str();
    cmd->add_option("--denoiser", args.denoiser, "atrous, unet or oidn")->capture_default_str();
    cmd->add_option("--weights", args.weights, "UNet weights (.tza file or folder; default HIMALAYA_WEIGHTS)");
    add_display_options(cmd, args.display);
}

Result<renderer::RenderSettings> make_render_settings(const RenderArgs& args) {
    if (args.mode != "pt" && args.mode != "raster") {
        return make_error(ErrorCode::kInvalidArgument, "--mode must be 'pt' or 'raster', not '" + args.mode + "'");
    }
    if (args.denoise != "on" && args.denoise != "off") {
        return make_error(ErrorCode::kInvalidArgument, "--denoise must be 'on' or 'off', not '" + args.denoise + "'");
    }
    if (args.width == 0 || args.height == 0 || args.width > 16384 || args.height > 16384) {
        return make_error(ErrorCode::kInvalidArgument, "size " + std::to_string(args.width) + "x" +
                                                           std::to_string(args.height) + " is out of range (1..16384)");
    }
    auto tonemap = make_tonemap_settings(args.display, args.ev);
    if (!tonemap) return tonemap.error();
    renderer::RenderSettings s;
    s.tonemap = *tonemap;
    s.mode = args.mode == "pt" ? renderer::RenderMode::kPathTracing : renderer::RenderMode::kRaster;
    s.ev = args.ev;
    s.debug_render_mode = args.debug_mode;
    s.target_samples = args.spp;
    s.path_tracing.seed = args.seed;
    s.path_tracing.max_bounces = args.max_bounces;
    s.denoise_enabled = args.denoise == "on";
    s.denoiser.name = args.denoiser;
    s.denoiser.weights = args.weights;
    if (s.denoise_enabled) {
        auto probe = denoise::create_denoise_backend(s.denoiser);
        if (!probe) return probe.error();
    }
    return s;
}

}  // namespace himalaya::app

#include "render_args.h"

#include "cli_common.h"

#include <himalaya/denoise/backends.h>
#include <himalaya/denoise/unet/unet_weights.h>
#include <himalaya/scene/random_scene.h>

#include <cmath>
#include <cstdio>

namespace himalaya::app {

void add_render_options(CLI::App* cmd, RenderArgs& args, const char* spp_help) {
    cmd->add_option("--scene", args.scene, "cornell, furnace, random:SEED, or a .gltf/.glb file")
        ->capture_default_str();
    cmd->add_option("--mode", args.mode, "pt (path tracing) or raster")->capture_default_str();
    args.width_option = cmd->add_option("--width", args.width, "image width (with --height)")->capture_default_str();
    args.height_option = cmd->add_option("--height", args.height, "image height (with --width)")->capture_default_str();
    cmd->add_option("--spp", args.spp, spp_help)->capture_default_str();
    cmd->add_option("--ev", args.ev, "exposure in EV (multiplier 2^EV)")->capture_default_str();
    cmd->add_option("--seed", args.seed, "random seed of the path tracer")->capture_default_str();
    cmd->add_option("--max-bounces", args.max_bounces, "path length limit")->capture_default_str();
    cmd->add_option("--debug-mode", args.debug_mode, "debug render mode (>= 4: passthrough)")->capture_default_str();
    cmd->add_option("--denoise", args.denoise, "on or off (path tracing)")->capture_default_str();
    cmd->add_option("--denoiser", args.denoiser, "atrous, unet or oidn")->capture_default_str();
    cmd->add_option("--weights", args.weights, "UNet weights (.tza file or folder; default HIMALAYA_WEIGHTS)");
    cmd->add_option("--quality", args.quality,
                    "denoiser quality: fast (unet: the *_small.tza weights), balanced or high")
        ->capture_default_str();
    cmd->add_option("--denoise-device", args.denoise_device,
                    "where the denoiser runs: auto (the GPU when the device is a GPU and the denoiser has a GPU "
                    "version: unet, atrous), gpu or cpu")
        ->capture_default_str();
    add_display_options(cmd, args.display);
    add_environment_options(cmd, args.env);
    add_describe_option(cmd, args.describe);
}

void add_describe_option(CLI::App* cmd, bool& describe) {
    cmd->add_flag("--describe", describe,
                  "print what --scene random:SEED chose (objects, materials, lights, camera) and exit without "
                  "rendering");
}

Status print_scene_description(const std::string& name, const EnvironmentArgs& env) {
    auto seed = scene::parse_random_scene_name(name);
    if (!seed) return seed.error();
    if (!*seed) {
        return make_error(ErrorCode::kInvalidArgument,
                          "--describe needs --scene random:SEED (the scene '" + name + "' is not generated)");
    }
    auto generated = scene::generate_random_scene(**seed);
    if (!generated) return generated.error();
    for (const std::string& line : generated->description) std::printf("%s\n", line.c_str());
    if (!env.file.empty()) {
        std::printf("environment override: --env %s, rotation %g deg, intensity %g\n", env.file.c_str(),
                    double(env.rotation_degrees), double(env.intensity));
    }
    std::fflush(stdout);
    return {};
}

void add_environment_options(CLI::App* cmd, EnvironmentArgs& env) {
    cmd->add_option("--env", env.file, "lat-long HDR environment map (.exr or .hdr) lighting the scene");
    cmd->add_option("--env-rotation", env.rotation_degrees, "turn the map about +y, degrees")->capture_default_str();
    cmd->add_option("--env-intensity", env.intensity, "environment radiance multiplier")->capture_default_str();
}

Result<scene::Scene> load_render_scene(const std::string& name, const EnvironmentArgs& env) {
    if (!std::isfinite(env.rotation_degrees)) {
        return make_error(ErrorCode::kInvalidArgument, "--env-rotation must be a finite number of degrees");
    }
    if (!std::isfinite(env.intensity) || env.intensity < 0.0f) {
        return make_error(ErrorCode::kInvalidArgument, "--env-intensity must be a finite number >= 0");
    }
    if (env.file.empty() && (env.rotation_degrees != 0.0f || env.intensity != 1.0f)) {
        return make_error(ErrorCode::kInvalidArgument, "--env-rotation and --env-intensity need --env FILE");
    }
    auto scene = scene::load_scene(name);
    if (!scene) return scene.error();
    if (!env.file.empty()) {
        auto map = scene::load_environment_map(env.file);
        if (!map) return map.error();
        scene->environment.map = std::move(*map);
        scene->environment.rotation_degrees = env.rotation_degrees;
        scene->environment.intensity = env.intensity;
    }
    return scene;
}

Result<renderer::RenderSettings> make_render_settings(const RenderArgs& args) {
    if (args.mode != "pt" && args.mode != "raster") {
        return make_error(ErrorCode::kInvalidArgument, "--mode must be 'pt' or 'raster', not '" + args.mode + "'");
    }
    if (args.denoise != "on" && args.denoise != "off") {
        return make_error(ErrorCode::kInvalidArgument, "--denoise must be 'on' or 'off', not '" + args.denoise + "'");
    }
    const auto given = [](const CLI::Option* option) { return option != nullptr && option->count() > 0; };
    HIMALAYA_TRY(check_width_and_height(given(args.width_option), given(args.height_option), "the default size"));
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
    s.denoiser.quality = args.quality;
    HIMALAYA_TRY(denoise::parse_denoise_quality(args.quality));
    s.denoiser.device = args.denoise_device;
    HIMALAYA_TRY(denoise::validate_denoise_device(args.denoise_device));
    if (s.denoise_enabled && args.denoise_device == "gpu" && args.denoiser != "unet" && args.denoiser != "atrous") {
        return make_error(
            ErrorCode::kInvalidArgument,
            "--denoise-device gpu runs the unet and atrous denoisers only (no GPU " + args.denoiser + ")");
    }
    if (s.denoise_enabled) {
        auto probe = denoise::create_denoise_backend(s.denoiser);
        if (!probe) return probe.error();
        // The renderer hands every backend colour, albedo and normal: weights for fewer inputs
        // fail here, before a single sample is rendered.
        HIMALAYA_TRY((*probe)->check_inputs(true, true));
    }
    return s;
}

std::string describe_denoiser(const denoise::DenoiseBackendOptions& options) {
    if (options.name != "unet") return options.name;
    auto quality = denoise::parse_denoise_quality(options.quality);
    if (!quality) return options.name;
    // The renderer's requests: HDR colour with the accumulated albedo and normal as clean aux.
    auto file = denoise::resolve_unet_weights(options.weights, denoise::UnetFeatures{true, true, true, true}, *quality);
    return file ? "unet, weights " + file->string() : options.name;
}

}  // namespace himalaya::app

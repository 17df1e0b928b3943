// himalaya render: the main job. Renders a scene through the whole pipeline (path tracing with
// accumulation and denoising, or the raster path) and writes PNG (tonemapped) or EXR/PFM (linear HDR).
#include <himalaya/renderer/frame_loop.h>
#include <himalaya/renderer/renderer.h>
#include "commands.h"
#include "render_args.h"

#include <himalaya/graph/gpu_transfer.h>
#include <himalaya/io/image_io.h>
#include <himalaya/rhi/commands.h>
#include <himalaya/scene/builtin_scenes.h>

#include <cstdio>
#include <filesystem>
#include <thread>

namespace himalaya::app {

namespace {

// `render`'s own flags beside the shared ones (render_args.h).
struct RenderCommandArgs {
    RenderArgs common;
    std::string output = "himalaya.png";
    std::string aov_dir;
    bool quiet = false;
    RenderCommandArgs() {
        // Defaults: a clean denoised Cornell box in well under a minute on lavapipe (2 cores).
        common.width = 400;
        common.height = 400;
        common.spp = 32;
    }
};

Status check_output_path(const std::filesystem::path& path, bool allow_png) {
    const std::string ext = extension_of(path);
    if (ext != "exr" && ext != "pfm" && !(allow_png && ext == "png")) {
        return make_error(ErrorCode::kInvalidArgument, "output '" + path.string() + "': unsupported extension '" + ext +
                                                           "' (use " + (allow_png ? ".png, " : "") + ".exr or .pfm)");
    }
    const std::filesystem::path dir = path.has_parent_path() ? path.parent_path() : std::filesystem::path(".");
    if (!std::filesystem::is_directory(dir)) {
        return make_error(ErrorCode::kNotFound, "output folder '" + dir.string() + "' does not exist");
    }
    return {};
}

base::HostImage drop_alpha(const base::HostImage& rgba) {
    base::HostImage rgb(rgba.width, rgba.height, 3);
    for (size_t i = 0; i < rgba.pixel_count(); ++i) {
        for (int c = 0; c < 3; ++c) rgb.pixels[i * 3 + c] = rgba.pixels[i * rgba.channels + c];
    }
    return rgb;
}

Status run_render(const RenderCommandArgs& args, const CommonOptions& common) {
    if (args.common.describe) return print_scene_description(args.common.scene, args.common.env);
    const std::filesystem::path output(args.output);
    HIMALAYA_TRY(check_output_path(output, true));
    if (args.common.spp == 0) return make_error(ErrorCode::kInvalidArgument, "--spp must be at least 1");
    auto parsed = make_render_settings(args.common);
    if (!parsed) return parsed.error();
    if (!args.aov_dir.empty() && !std::filesystem::is_directory(args.aov_dir)) {
        return make_error(ErrorCode::kNotFound, "AOV folder '" + args.aov_dir + "' does not exist");
    }
    if (!args.aov_dir.empty() && parsed->mode != renderer::RenderMode::kPathTracing) {
        return make_error(ErrorCode::kInvalidArgument, "--aov needs --mode pt");
    }
    auto scene = load_render_scene(args.common.scene, args.common.env);
    if (!scene) return scene.error();

    renderer::RenderSettings settings = *parsed;
    settings.denoise_enabled = settings.denoise_enabled && settings.mode == renderer::RenderMode::kPathTracing;
    settings.auto_denoise = true;
    settings.auto_denoise_interval = args.common.spp;  // offline: only the final, converged image is denoised

    auto ctx = make_context(common);
    if (!ctx) return ctx.error();
    rhi::Context& c = **ctx;
    const VkExtent2D extent{args.common.width, args.common.height};
    const passes::OffscreenTonemapTarget offscreen = passes::preferred_offscreen_target(c, settings.tonemap.output);
    const VkFormat target_format = offscreen.format;
    auto renderer = renderer::Renderer::create(c, std::move(*scene), target_format, extent, settings, offscreen.path);
    if (!renderer) return renderer.error();
    const VkImageUsageFlags target_usage = offscreen.path == passes::TonemapPath::kCompute
                                               ? VK_IMAGE_USAGE_STORAGE_BIT
                                               : VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT;
    auto target = rhi::Image::create(c, {args.common.width, args.common.height, target_format,
                                         target_usage | VK_IMAGE_USAGE_TRANSFER_SRC_BIT, "LDR target"});
    if (!target) return target.error();
    graph::ResourceState target_state;
    auto loop = renderer::FrameLoop::create(c);
    if (!loop) return loop.error();

    const bool path_tracing = settings.mode == renderer::RenderMode::kPathTracing;
    Progress progress(path_tracing ? "rendering" : "rasterizing", path_tracing ? args.common.spp : 1, "spp");
    const bool want_png = extension_of(output) == "png";
    bool done = false;
    for (uint64_t frame = 0; !done; ++frame) {
        const bool last = (*renderer)->finished();
        renderer::FrameHooks hooks;
        if (last && want_png) {
            hooks.target = [&](graph::RenderGraph& graph) -> std::optional<graph::ImageId> {
                return graph.import_image("LDR target", {target->handle(), target->view(), target->format(), extent},
                                          target_state, {false, std::nullopt});
            };
        }
        HIMALAYA_TRY((*loop)->run(**renderer, hooks));
        progress.update((*renderer)->stats().sample_count);
        if (last) done = true;
        if (!last && (*renderer)->converged()) {
            // Waiting for the final denoise: do not spin the CPU the worker needs.
            std::this_thread::sleep_for(std::chrono::milliseconds(2));
        }
        if (c.validation_message_count() > 0) {
            return make_error(ErrorCode::kInternal, "validation layer reported: " + c.last_validation_message());
        }
    }
    progress.finish();
    HIMALAYA_TRY(c.wait_idle());
    const renderer::RendererStats stats = (*renderer)->stats();
    if (!stats.denoise_error.empty() && settings.denoise_enabled) {
        return make_error(ErrorCode::kInternal, "denoising failed: " + stats.denoise_error);
    }

    // Every output is staged and committed together once all are written: a failure leaves none.
    base::FileBatch outputs;
    if (want_png) {
        auto bytes =
            graph::download_texels(c, {target->handle(), target->view(), target->format(), extent}, target_state);
        if (!bytes) return bytes.error();
        if (settings.tonemap.output == passes::OutputTransform::kPq) {
            HIMALAYA_TRY(write_pq_png(output, args.common.width, args.common.height, bytes->data(), &outputs));
        } else {
            HIMALAYA_TRY(io::write_png_rgba8(output, args.common.width, args.common.height,
                                             reinterpret_cast<const uint8_t*>(bytes->data()),
                                             size_t(args.common.width) * 4, &outputs));
        }
    } else {
        auto hdr = (*renderer)->read_display_hdr();
        if (!hdr) return hdr.error();
        HIMALAYA_TRY(io::write_image(output, drop_alpha(*hdr), {.batch = &outputs}));
    }
    if (!args.aov_dir.empty()) {
        const std::pair<const char*, renderer::Renderer::Aov> aovs[] = {{"color", renderer::Renderer::Aov::kColor},
                                                                        {"albedo", renderer::Renderer::Aov::kAlbedo},
                                                                        {"normal", renderer::Renderer::Aov::kNormal}};
        for (const auto& [name, aov] : aovs) {
            auto img = (*renderer)->read_aov(aov);
            if (!img) return img.error();
            const base::HostImage rgb = drop_alpha(*img);
            for (const char* ext : {".exr", ".pfm"}) {
                HIMALAYA_TRY(io::write_image(std::filesystem::path(args.aov_dir) / (std::string(name) + ext), rgb,
                                             {.batch = &outputs}));
            }
        }
    }
    HIMALAYA_TRY(outputs.commit());
    if (!args.quiet) {
        std::string denoiser =
            settings.denoise_enabled ? ", denoiser " + describe_denoiser(settings.denoiser) : std::string();
        if (settings.denoise_enabled && !stats.denoise_device.empty())
            denoiser += stats.denoise_device == "gpu" ? " on the GPU" : " on the CPU";
        std::fprintf(stderr, "himalaya: wrote %s (%ux%u, %s, %u spp, source %s%s, device %s)\n",
                     output.string().c_str(), args.common.width, args.common.height,
                     path_tracing ? "path traced" : "raster", stats.sample_count,
                     renderer::display_source_name(stats.source), denoiser.c_str(), c.info().name.c_str());
    }
    return {};
}

}  // namespace

void add_render_command(CLI::App& app, CommonOptions& common, int* exit_code) {
    auto args = std::make_shared<RenderCommandArgs>();
    auto* cmd =
        app.add_subcommand("render", "render a scene through the whole pipeline to PNG (tonemapped) or EXR/PFM (HDR)");
    add_render_options(cmd, args->common, "samples per pixel (path tracing)");
    add_output_options(cmd, args->common.display);
    cmd->add_option("--output,-o", args->output, "output file: .png, .exr or .pfm")->capture_default_str();
    cmd->add_option("--aov", args->aov_dir, "also write color/albedo/normal (.exr and .pfm) into this folder");
    cmd->add_flag("--quiet,-q", args->quiet, "no summary line");
    cmd->callback([args, &common, exit_code] {
        const Status st = run_render(*args, common);
        *exit_code = st ? 0 : report(st.error());
    });
}

}  // namespace himalaya::app

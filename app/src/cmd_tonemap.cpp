// himalaya tonemap: runs the real Vulkan TonemappingPass on an HDR file and writes the 8-bit sRGB PNG
// (or, with --output-transform pq, a 16-bit HDR10 PNG).
#include "commands.h"
#include "display_args.h"

#include <himalaya/graph/frame_resources.h>
#include <himalaya/graph/gpu_transfer.h>
#include <himalaya/io/image_io.h>
#include <himalaya/passes/offscreen_tonemap.h>

#include <cmath>
#include <cstdio>

namespace himalaya::app {

namespace {

struct TonemapArgs {
    std::string input;
    std::string output;
    float ev = 0.0f;
    uint32_t debug_mode = 0;
    DisplayArgs display;
};

Status run_tonemap(const TonemapArgs& args, const CommonOptions& common) {
    const std::string in_ext = extension_of(args.input);
    if (in_ext != "exr" && in_ext != "pfm") {
        return make_error(ErrorCode::kInvalidArgument, "input '" + args.input + "': expected an .exr or .pfm file");
    }
    if (extension_of(args.output) != "png") {
        return make_error(ErrorCode::kInvalidArgument, "output '" + args.output + "': expected a .png file");
    }
    if (!std::isfinite(args.ev)) return make_error(ErrorCode::kInvalidArgument, "--ev must be finite");
    auto settings = make_tonemap_settings(args.display, args.ev);
    if (!settings) return settings.error();
    auto image = io::read_image(args.input);
    if (!image) return image.error();
    auto ctx = make_context(common);
    if (!ctx) return ctx.error();
    auto resources = graph::FrameResources::create(**ctx);
    if (!resources) return resources.error();
    const passes::OffscreenTonemapTarget offscreen = passes::preferred_offscreen_target(**ctx, settings->output);
    auto pass = passes::TonemappingPass::create(**ctx, **resources, offscreen.format, offscreen.path, *settings);
    if (!pass) return pass.error();
    graph::ResourceState state;
    auto gpu = graph::upload_image(**ctx, *image, VK_FORMAT_R32G32B32A32_SFLOAT, VK_IMAGE_USAGE_SAMPLED_BIT, state,
                                   "tonemap input");
    if (!gpu) return gpu.error();
    auto ldr = passes::tonemap_offscreen(**ctx, **resources, **pass,
                                         {gpu->handle(), gpu->view(), gpu->format(), gpu->extent()}, state,
                                         {graph::exposure_from_ev(args.ev), args.debug_mode});
    if (!ldr) return ldr.error();
    if ((*ctx)->validation_message_count() > 0) {
        return make_error(ErrorCode::kInternal, "validation layer reported: " + (*ctx)->last_validation_message());
    }
    if (settings->output == passes::OutputTransform::kPq) {
        return write_pq_png(args.output, image->width, image->height, ldr->data());
    }
    return io::write_png_rgba8(args.output, image->width, image->height, ldr->data(), size_t(image->width) * 4);
}

}  // namespace

void add_tonemap_command(CLI::App& app, CommonOptions& common, int* exit_code) {
    auto args = std::make_shared<TonemapArgs>();
    auto* cmd = app.add_subcommand("tonemap", "tonemap an HDR image (EXR/PFM) to an sRGB PNG with the GPU pass");
    cmd->add_option("input", args->input, "HDR input (.exr or .pfm)")->required();
    cmd->add_option("--output,-o", args->output, "output .png")->required();
    cmd->add_option("--ev", args->ev, "exposure in EV (multiplier 2^EV)")->capture_default_str();
    cmd->add_option("--debug-mode", args->debug_mode, "debug render mode (>= 4: passthrough)")->capture_default_str();
    add_display_options(cmd, args->display);
    add_output_options(cmd, args->display);
    cmd->callback([args, &common, exit_code] {
        const Status st = run_tonemap(*args, common);
        *exit_code = st ? 0 : report(st.error());
    });
}

}  // namespace himalaya::app

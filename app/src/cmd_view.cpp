// himalaya view: the interactive viewer (window, swapchain, camera, control panel). Also scriptable:
// `--frames N --screenshot FILE.png` renders N frames, saves and exits.
#include "commands.h"
#include "render_args.h"

#ifdef HIMALAYA_HAS_VIEWER
#include "viewer.h"

#include <himalaya/denoise/denoise_backend.h>
#endif

#include <cstdio>
#include <filesystem>
#include <memory>

namespace himalaya::app {

namespace {

struct ViewArgs {
    RenderArgs common;  // shared with `render` (render_args.h)
    int64_t frames = -1;
    std::string screenshot;
    bool no_ui = false;
    std::string present_mode = "fifo";
    std::string hdr = "off";
    std::string test_resize;
    ViewArgs() {
        common.width = 1280;
        common.height = 720;
        common.spp = 2048;
        common.display.exposure_adaptation = 2.0f;  // the viewer adapts over ~0.5 s by default
    }
};

#ifdef HIMALAYA_HAS_VIEWER
// "WxH@frame", the hidden test hook.
Result<ViewerOptions::TestResize> parse_test_resize(const std::string& text) {
    ViewerOptions::TestResize r;
    unsigned w = 0, h = 0;
    unsigned long long frame = 0;
    char tail = 0;
    if (std::sscanf(text.c_str(), "%ux%u@%llu%c", &w, &h, &frame, &tail) != 3 || w == 0 || h == 0) {
        return make_error(ErrorCode::kInvalidArgument, "--test-resize wants WxH@frame, not '" + text + "'");
    }
    r.width = w;
    r.height = h;
    r.frame = frame;
    return r;
}

Status run_view(const ViewArgs& args, const CommonOptions& common) {
    if (args.common.describe) return print_scene_description(args.common.scene, args.common.env);
    auto settings = make_render_settings(args.common);  // validates before any window opens
    if (!settings) return settings.error();
    ViewerOptions options;
    if (args.present_mode == "fifo") {
        options.present_mode = VK_PRESENT_MODE_FIFO_KHR;
    } else if (args.present_mode == "mailbox") {
        options.present_mode = VK_PRESENT_MODE_MAILBOX_KHR;
    } else if (args.present_mode == "immediate") {
        options.present_mode = VK_PRESENT_MODE_IMMEDIATE_KHR;
    } else {
        return make_error(ErrorCode::kInvalidArgument,
                          "--present-mode must be fifo, mailbox or immediate, not '" + args.present_mode + "'");
    }
    if (args.hdr == "off") {
        options.hdr = rhi::SwapchainHdr::kOff;
    } else if (args.hdr == "auto") {
        options.hdr = rhi::SwapchainHdr::kAuto;
    } else if (args.hdr == "scrgb") {
        options.hdr = rhi::SwapchainHdr::kScRgb;
    } else if (args.hdr == "hdr10") {
        options.hdr = rhi::SwapchainHdr::kHdr10;
    } else {
        return make_error(ErrorCode::kInvalidArgument,
                          "--hdr must be off, auto, scrgb or hdr10, not '" + args.hdr + "'");
    }
    if (!args.screenshot.empty()) {
        const std::filesystem::path path(args.screenshot);
        if (extension_of(path) != "png") {
            return make_error(ErrorCode::kInvalidArgument,
                              "--screenshot '" + args.screenshot + "': must be a .png file");
        }
        const std::filesystem::path dir = path.has_parent_path() ? path.parent_path() : std::filesystem::path(".");
        if (!std::filesystem::is_directory(dir)) {
            return make_error(ErrorCode::kNotFound, "screenshot folder '" + dir.string() + "' does not exist");
        }
    }
    if (!args.test_resize.empty()) {
        auto r = parse_test_resize(args.test_resize);
        if (!r) return r.error();
        options.test_resize = *r;
    }
    options.scene = args.common.scene;
    options.env = args.common.env;
    options.width = args.common.width;
    options.height = args.common.height;
    options.ui = !args.no_ui;
    options.screenshot = args.screenshot;
    if (args.frames >= 0) options.frames = uint64_t(args.frames);
    options.settings = *settings;
    return run_viewer(options, common);
}
#else
Status run_view(const ViewArgs& args, const CommonOptions&) {
    if (args.common.describe) return print_scene_description(args.common.scene, args.common.env);
    auto settings = make_render_settings(args.common);  // bad flags are reported as in a build with a viewer
    if (!settings) return settings.error();
    return make_error(ErrorCode::kUnsupported,
                      "this build has no viewer (GLFW or Dear ImGui were missing); use `himalaya render` instead");
}
#endif

}  // namespace

void add_view_command(CLI::App& app, CommonOptions& common, int* exit_code) {
    auto args = std::make_shared<ViewArgs>();
    auto* cmd =
        app.add_subcommand("view", "interactive viewer: window, camera controls and a panel for every parameter");
    add_render_options(cmd, args->common, "target samples per pixel (0 = unlimited)");
    cmd->add_option("--frames", args->frames,
                    "render N frames, save --screenshot (if given) and exit; 0 = until the image is final");
    cmd->add_option("--screenshot", args->screenshot, "PNG written after --frames, and by F12 / the panel button");
    cmd->add_flag("--no-ui", args->no_ui, "hide the control panel");
    cmd->add_option("--present-mode", args->present_mode, "fifo, mailbox or immediate")->capture_default_str();
    cmd->add_option("--hdr", args->hdr,
                    "HDR presentation where the surface offers it: off, auto, scrgb (extended sRGB linear) or hdr10 "
                    "(PQ)")
        ->capture_default_str();
    cmd->add_option("--paper-white", args->common.display.paper_white, "HDR presentation: nits of display value 1.0")
        ->capture_default_str();
    cmd->add_option("--test-resize", args->test_resize, "test hook: WxH@frame resizes the window")->group("");
    cmd->callback([args, &common, exit_code] {
        const Status st = run_view(*args, common);
        *exit_code = st ? 0 : report(st.error());
    });
}

}  // namespace himalaya::app

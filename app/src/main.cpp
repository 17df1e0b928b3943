// himalaya: the command-line tool of the Himalaya post-processing stack.
#include "commands.h"

#include <spdlog/spdlog.h>

#include <cstdio>
#include <cstdlib>
#include <exception>

namespace {

// The whole tool. main() catches what escapes (CLI11 and spdlog may throw while building the app too).
int run(int argc, char** argv) {
    using namespace himalaya::app;
    spdlog::set_level(spdlog::level::warn);
    spdlog::set_pattern("himalaya [%l] %v");
    if (const char* level = std::getenv("HIMALAYA_LOG")) spdlog::set_level(spdlog::level::from_str(level));

    CLI::App app{
        "himalaya: HDR post-processing (ACES tonemapping, asynchronous denoising) for path tracers and "
        "rasterizers, on Vulkan"};
    app.require_subcommand(1);
    app.fallthrough();  // --device and --validation also work after the subcommand
    CommonOptions common;
    app.add_option("--device", common.device,
                   "Vulkan device: index or name substring (default: HIMALAYA_DEVICE, "
                   "else the first discrete GPU)");
    app.add_flag("--validation", common.validation, "enable the Khronos validation layer (also HIMALAYA_VALIDATION=1)");
    int exit_code = 0;
    add_devices_command(app, common, &exit_code);
    add_render_command(app, common, &exit_code);
    add_tonemap_command(app, common, &exit_code);
    add_denoise_command(app, common, &exit_code);
    add_bench_command(app, common, &exit_code);
    add_dataset_command(app, common, &exit_code);
    add_view_command(app, common, &exit_code);

    try {
        app.parse(argc, argv);
    } catch (const CLI::CallForHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForAllHelp& e) {
        return app.exit(e);
    } catch (const CLI::ParseError& e) {
        std::fprintf(stderr, "himalaya: %s (see --help)\n", e.what());
        return kExitBadInput;
    }
    return exit_code;
}

}  // namespace

int main(int argc, char** argv) {
    try {
        return run(argc, argv);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "himalaya: internal error: %s\n", e.what());
    } catch (...) {
        std::fprintf(stderr, "himalaya: internal error: unknown exception\n");
    }
    return himalaya::app::kExitFailure;
}

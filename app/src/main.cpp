// himalaya: the command-line tool of the Himalaya post-processing stack.
#include "commands.h"

#include <himalaya/base/atomic_file.h>
#include <himalaya/base/input_policy.h>

#include <spdlog/spdlog.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <string>

namespace {

// The subcommand path the arguments name ("bench frobnicate"), for the unknown-subcommand
// message CLI11 replaces by "A subcommand is required". Empty when every word names a subcommand.
std::string unknown_subcommand(const CLI::App& app, int argc, char** argv) {
    const CLI::App* current = &app;
    std::string path;
    for (int i = 1; i < argc; ++i) {
        const std::string word = argv[i];
        if (word == "--device") {
            ++i;  // its value
            continue;
        }
        if (word.empty() || word[0] == '-') continue;
        CLI::App* sub = nullptr;
        for (const CLI::App* candidate : current->get_subcommands([](const CLI::App*) { return true; })) {
            if (candidate->check_name(word)) sub = const_cast<CLI::App*>(candidate);
        }
        if (sub == nullptr) {
            if (current->get_require_subcommand_min() == 0) return {};
            std::string names;
            for (const CLI::App* candidate : current->get_subcommands([](const CLI::App*) { return true; })) {
                names += (names.empty() ? "" : ", ") + candidate->get_name();
            }
            std::string message = "unknown subcommand '" + himalaya::base::printable(word) + "'";
            if (!path.empty()) message += " of '" + path + "'";
            message += " (expected " + names + ")";
            return message;
        }
        path += (path.empty() ? "" : " ") + sub->get_name();
        current = sub;
    }
    return {};
}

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
    // The input policy (limits on what files may cost, input_policy.h): HIMALAYA_MAX_* first, the
    // flag below during parsing, both before any command runs.
    himalaya::base::InputPolicy policy = himalaya::base::input_policy();
    if (const himalaya::Status st = himalaya::base::apply_policy_environment(policy); !st) return report(st.error());
    himalaya::base::set_input_policy(policy);
    // Interrupted writes leave no temporary files behind.
    himalaya::base::remove_temporary_files_on_signals();
    CommonOptions common;
    app.add_option("--device", common.device,
                   "Vulkan device: index or name substring (default: HIMALAYA_DEVICE, "
                   "else the first discrete GPU)");
    app.add_flag("--validation", common.validation, "enable the Khronos validation layer (also HIMALAYA_VALIDATION=1)");
    app.add_flag_callback(
        "--allow-absolute-paths",
        [] {
            himalaya::base::InputPolicy p = himalaya::base::input_policy();
            p.allow_paths_outside_scene = true;
            himalaya::base::set_input_policy(p);
        },
        "let glTF scenes read buffers and images outside their folder (absolute paths, '..')");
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
        const std::string unknown = unknown_subcommand(app, argc, argv);
        std::fprintf(stderr, "himalaya: %s (see --help)\n",
                     unknown.empty() ? himalaya::base::printable(e.what()).c_str() : unknown.c_str());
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

#include <himalaya/denoise/gpu/coopmat_peak.h>
#include "commands.h"

#include <cstdio>
#include <string>

namespace himalaya::app {

void add_devices_command(CLI::App& app, CommonOptions& common, int* exit_code) {
    auto* cmd = app.add_subcommand("devices", "list Vulkan devices and the features Himalaya uses");
    cmd->callback([&common, exit_code] {
        rhi::ContextOptions options;
        options.validation = common.validation;
        auto devices = rhi::enumerate_devices(options);
        if (!devices) {
            *exit_code = report(devices.error());
            return;
        }
        if (devices->empty()) {
            *exit_code = report(make_error(ErrorCode::kUnsupported, "no Vulkan device found"));
            return;
        }
        auto yes = [](bool b) { return b ? "yes" : "no"; };
        for (const auto& d : *devices) {
            std::printf("%u: %s (%s, Vulkan %u.%u.%u)\n", d.index, d.name.c_str(), rhi::device_type_name(d.type),
                        VK_API_VERSION_MAJOR(d.api_version), VK_API_VERSION_MINOR(d.api_version),
                        VK_API_VERSION_PATCH(d.api_version));
            std::printf("   driver: %s\n", d.driver.c_str());
            std::printf("   device-local memory: %.1f GiB\n",
                        double(d.device_local_bytes) / (1024.0 * 1024.0 * 1024.0));
            std::printf(
                "   descriptor indexing: %s   cooperative matrix: NV %s, KHR %s   float16: %s   16-bit storage: %s\n",
                yes(d.features.descriptor_indexing), yes(d.features.cooperative_matrix),
                yes(d.features.cooperative_matrix_khr), yes(d.features.shader_float16), yes(d.features.storage_16bit));
            std::printf("   timestamps: %s (%.3f ns/tick)   swapchain: %s   ray query: %s\n",
                        yes(d.features.timestamps), double(d.timestamp_period_ns), yes(d.features.swapchain),
                        yes(d.features.ray_query));
            std::printf("   subgroup size: %u   compute shared memory: %u bytes\n", d.subgroup_size,
                        d.max_compute_shared_bytes);
        }
        std::string builds;
        for (const std::string& b : denoise::coopmat_builds()) builds += (builds.empty() ? "" : ", ") + b;
        std::printf("GPU UNet fast path built for: %s\n", builds.empty() ? "none" : builds.c_str());
        if (common.validation || !common.device.empty()) {
            // Creating a context runs device creation under the validation layer too, and checks
            // that --device names a usable device (exit 3 when it names none, as everywhere).
            auto ctx = make_context(common);
            if (!ctx) {
                *exit_code = report(ctx.error());
                return;
            }
            if (!common.device.empty()) std::printf("selected: %s\n", (*ctx)->info().name.c_str());
            if (common.validation) {
                std::printf("validation messages: %u\n", (*ctx)->validation_message_count());
                if ((*ctx)->validation_message_count() != 0) *exit_code = kExitFailure;
            }
        }
    });
}

}  // namespace himalaya::app

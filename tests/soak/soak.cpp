// Soak test (issue 14): N path-tracing frames of the Cornell box with auto-denoise every 16
// samples and a camera change every K frames (made while a denoise is in flight, when one is
// within 32 frames, so stale results get discarded), headless, under the validation layer (with
// synchronization validation). Reports host RSS and GPU memory (VMA heap budgets) after a
// warm-up and at the end, the denoise cycles (triggered, shown, discarded as stale) and the
// validation messages; fails (exit 1) on any validation message, denoise error, a camera view
// that never showed a denoised image, or memory growth over the limits.
//
// Usage: himalaya_soak [--frames N] [--width W] [--height H] [--camera-every K] [--denoiser NAME]
//                      [--max-rss-growth-mib M] [--max-gpu-growth-mib G]
// CTest runs a short one (soak.Short); docs/reliability.md has the long command and its numbers.
#include <himalaya/renderer/frame_loop.h>
#include <himalaya/renderer/renderer.h>
#include <himalaya/scene/builtin_scenes.h>

#include "support/gpu_fixture.h"

#include <vk_mem_alloc.h>

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

using namespace himalaya;

namespace {

struct Options {
    uint64_t frames = 20000;
    uint32_t width = 32;
    uint32_t height = 32;
    uint64_t camera_every = 500;
    std::string denoiser = "atrous";
    double max_rss_growth_mib = 64.0;
    double max_gpu_growth_mib = 1.0;
};

double rss_mib() {
    std::ifstream statm("/proc/self/statm");
    uint64_t size = 0, resident = 0;
    statm >> size >> resident;
    return double(resident) * double(sysconf(_SC_PAGESIZE)) / (1024.0 * 1024.0);
}

// Bytes of device memory in use by this process's allocator, over every heap (VMA's budget query).
double gpu_mib(const rhi::Context& ctx) {
    VmaBudget budgets[VK_MAX_MEMORY_HEAPS] = {};
    vmaGetHeapBudgets(ctx.allocator(), budgets);
    const VkPhysicalDeviceMemoryProperties* props = nullptr;
    vmaGetMemoryProperties(ctx.allocator(), &props);
    uint64_t bytes = 0;
    for (uint32_t i = 0; i < props->memoryHeapCount; ++i) bytes += budgets[i].statistics.blockBytes;
    return double(bytes) / (1024.0 * 1024.0);
}

bool parse(int argc, char** argv, Options& o) {
    for (int i = 1; i < argc; ++i) {
        const std::string arg = argv[i];
        const char* value = i + 1 < argc ? argv[i + 1] : nullptr;
        if (value == nullptr) return false;
        ++i;
        if (arg == "--frames") {
            o.frames = std::strtoull(value, nullptr, 10);
        } else if (arg == "--width") {
            o.width = uint32_t(std::strtoul(value, nullptr, 10));
        } else if (arg == "--height") {
            o.height = uint32_t(std::strtoul(value, nullptr, 10));
        } else if (arg == "--camera-every") {
            o.camera_every = std::strtoull(value, nullptr, 10);
        } else if (arg == "--denoiser") {
            o.denoiser = value;
        } else if (arg == "--max-rss-growth-mib") {
            o.max_rss_growth_mib = std::strtod(value, nullptr);
        } else if (arg == "--max-gpu-growth-mib") {
            o.max_gpu_growth_mib = std::strtod(value, nullptr);
        } else {
            return false;
        }
    }
    return o.frames > 0 && o.width > 0 && o.height > 0 && o.camera_every > 0;
}

int fail(const std::string& why) {
    std::fprintf(stderr, "soak: FAILED: %s\n", why.c_str());
    return 1;
}

}  // namespace

int main(int argc, char** argv) {
    Options o;
    if (!parse(argc, argv, o)) {
        std::fprintf(stderr,
                     "usage: himalaya_soak [--frames N] [--width W] [--height H] [--camera-every K] "
                     "[--denoiser NAME] [--max-rss-growth-mib M] [--max-gpu-growth-mib G]\n");
        return 2;
    }
    std::unique_ptr<rhi::Context> ctx = test::make_test_context();
    if (!ctx) return fail("no Vulkan context");
    renderer::RenderSettings settings;
    settings.target_samples = 0;  // unlimited: every frame traces one more sample
    settings.auto_denoise = true;
    settings.auto_denoise_interval = 16;
    settings.denoiser.name = o.denoiser;
    auto renderer = renderer::Renderer::create(*ctx, scene::make_cornell_box_scene(), VK_FORMAT_R8G8B8A8_SRGB,
                                               {o.width, o.height}, settings);
    if (!renderer) return fail(renderer.error().message);
    auto loop = renderer::FrameLoop::create(*ctx);
    if (!loop) return fail(loop.error().message);
    const scene::Camera home = (*renderer)->camera();

    const uint64_t warmup = std::min<uint64_t>(100, o.frames / 2);
    double rss_start = 0.0, gpu_start = 0.0;
    uint64_t triggered = 0, views = 1, views_shown = 0;
    uint32_t last_generation = UINT32_MAX, last_trigger = 0;
    uint64_t shown_at_view_start = 0;
    const auto t0 = std::chrono::steady_clock::now();
    uint64_t next_change = o.camera_every;
    for (uint64_t frame = 0; frame < o.frames; ++frame) {
        // A change is due every camera_every frames; it waits (up to 32 frames) for a denoise in
        // flight, so that changes land mid-denoise and the stale-result path is exercised.
        const bool in_flight = (*renderer)->stats().denoise_state != denoise::DenoiseState::kIdle;
        if (frame >= next_change && (in_flight || frame >= next_change + 32)) {
            next_change += o.camera_every;
            if ((*renderer)->stats().uploads_shown > shown_at_view_start) ++views_shown;
            shown_at_view_start = (*renderer)->stats().uploads_shown;
            scene::Camera camera = home;  // orbit a little: a new accumulation generation
            const float step = float(views % 8) * 0.05f;
            camera.position.x += step;
            camera.target.x += step * 0.5f;
            (*renderer)->set_camera(camera);
            ++views;
        }
        auto value = (*loop)->run(**renderer);
        if (!value) return fail("frame " + std::to_string(frame) + ": " + value.error().message);
        const renderer::RendererStats stats = (*renderer)->stats();
        if (stats.generation != last_generation) {
            last_generation = stats.generation;
            last_trigger = 0;
        }
        if (stats.last_trigger_sample_count != last_trigger && stats.last_trigger_sample_count != 0) {
            ++triggered;
            last_trigger = stats.last_trigger_sample_count;
        }
        if (!stats.denoise_error.empty()) return fail("frame " + std::to_string(frame) + ": " + stats.denoise_error);
        if (ctx->validation_message_count() > 0) return fail("validation: " + ctx->last_validation_message());
        if (frame + 1 == warmup) {
            rss_start = rss_mib();
            gpu_start = gpu_mib(*ctx);
        }
    }
    if (!ctx->wait_idle()) return fail("wait_idle");
    if ((*renderer)->stats().uploads_shown > shown_at_view_start) ++views_shown;
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double rss_end = rss_mib(), gpu_end = gpu_mib(*ctx);
    const renderer::RendererStats stats = (*renderer)->stats();
    const uint64_t in_flight = stats.denoise_state == denoise::DenoiseState::kIdle ? 0 : 1;
    const uint64_t discarded = triggered - stats.uploads_shown - in_flight;
    std::printf(
        "soak: %llu frames %ux%u (%s, auto-denoise every 16 samples, camera change every %llu frames) "
        "in %.1f s\n",
        static_cast<unsigned long long>(o.frames), o.width, o.height, o.denoiser.c_str(),
        static_cast<unsigned long long>(o.camera_every), seconds);
    std::printf("soak: host RSS %.1f MiB after %llu frames, %.1f MiB at the end (%+.1f MiB)\n", rss_start,
                static_cast<unsigned long long>(warmup), rss_end, rss_end - rss_start);
    std::printf("soak: GPU memory (VMA blocks) %.2f MiB after %llu frames, %.2f MiB at the end (%+.2f MiB)\n",
                gpu_start, static_cast<unsigned long long>(warmup), gpu_end, gpu_end - gpu_start);
    std::printf(
        "soak: denoises triggered %llu, shown %llu, discarded as stale %llu, in flight at the end %llu; "
        "camera views %llu, %llu with a denoised image shown; validation messages %u\n",
        static_cast<unsigned long long>(triggered), static_cast<unsigned long long>(stats.uploads_shown),
        static_cast<unsigned long long>(discarded), static_cast<unsigned long long>(in_flight),
        static_cast<unsigned long long>(views), static_cast<unsigned long long>(views_shown),
        ctx->validation_message_count());
    if (stats.uploads_shown == 0) return fail("no denoised image was ever shown");
    if (views_shown != views) return fail("a camera view never showed a denoised image");
    if (triggered < stats.uploads_shown + in_flight) return fail("more results shown than denoises triggered");
    if (rss_end - rss_start > o.max_rss_growth_mib) return fail("host memory grew beyond the limit");
    if (gpu_end - gpu_start > o.max_gpu_growth_mib) return fail("GPU memory grew beyond the limit");
    std::printf("soak: OK\n");
    return 0;
}

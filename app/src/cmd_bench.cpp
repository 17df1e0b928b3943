// himalaya bench: GPU timings from Vulkan timestamp queries (tonemapping against the measured
// memory-bandwidth floor, path-tracing and raster frames) and end-to-end denoise latency.
// Prints numbers; asserts nothing.
#include <himalaya/denoise/backends.h>
#include <himalaya/renderer/frame_loop.h>
#include <himalaya/renderer/renderer.h>
#include "commands.h"
#include "render_args.h"

#include <himalaya/denoise/gpu/coopmat_peak.h>
#include <himalaya/denoise/gpu/gpu_atrous.h>
#include <himalaya/denoise/gpu/gpu_unet.h>
#include <himalaya/denoise/unet/unet_denoiser.h>
#include <himalaya/denoise/unet/unet_synthetic.h>
#include <himalaya/denoise/unet/unet_weights.h>
#include <himalaya/graph/frame_resources.h>
#include <himalaya/graph/gpu_transfer.h>
#include <himalaya/passes/tonemapping_pass.h>
#include <himalaya/rhi/commands.h>
#include <himalaya/rhi/descriptors.h>
#include <himalaya/rhi/pipeline.h>
#include <himalaya/rhi/timestamps.h>
#include <himalaya/scene/builtin_scenes.h>
#include <himalaya/shaders_app.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <string>
#include <system_error>
#include <thread>
#include <vector>

namespace himalaya::app {

namespace {

struct BenchArgs {
    uint32_t width = 0;  // 0: the default sizes of each benchmark
    uint32_t height = 0;
    uint32_t iterations = 20;
    uint32_t frames = 0;  // frame bench: PT samples / raster frames (0 = default)
    bool denoise = false;
    std::vector<std::string> denoisers{"atrous", "unet", "oidn"};
    std::string weights;
    std::string synthetic_weights;  // denoise bench: OIDN network to fake when no --weights ("" = none)
    uint32_t threads = 0;
    // denoise bench: cpu (engine, host backends), gpu, or both; frame bench --denoise: auto, gpu or cpu
    std::string denoise_device = "cpu";
    std::string frame_denoiser = "atrous";  // frame bench --denoise: the backend
    std::string scene = "cornell";          // frame bench: the scene traced and rasterized
    bool describe = false;                  // frame bench: print the random scene's description and exit
    std::string tonemap = "aces";           // tonemap bench: an operator name or "all"
    std::string dither = "both";            // tonemap bench: off, on or both
    uint32_t lut_size = 65;                 // tonemap bench: samples per axis of the LUT path's LUT
    bool per_pass = false;                  // denoise bench: GPU time of each pass of the GPU filters
    bool tune = false;                      // denoise bench: GpuUnet::tune per kernel, then timed again
    bool coopmat_peak = false;              // denoise bench: only the cooperative-matrix throughput probe
    bool auto_exposure = false;             // tonemap bench: include the histogram and adaptation passes
    std::string path = "both";              // tonemap bench: compute, graphics or both
};

double median(std::vector<double> v) {
    if (v.empty()) return 0.0;
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
}

double percentile(std::vector<double> v, double p) {
    if (v.empty()) return 0.0;
    std::sort(v.begin(), v.end());
    return v[std::min(v.size() - 1, size_t(std::lround(p * double(v.size() - 1))))];
}

std::vector<VkExtent2D> sizes_of(const BenchArgs& args, std::vector<VkExtent2D> defaults) {
    if (args.width && args.height) return {{args.width, args.height}};
    return defaults;
}

// Memory bandwidth (bytes read + written per second) of a compute kernel streaming `bytes` from
// one buffer to another (shaders/bandwidth_copy.comp): the floor the tonemapping pass is held to.
// (vkCmdCopyBuffer is not used: on some GPUs it runs on a slower path than shader memory traffic.)
Result<double> copy_bandwidth(rhi::Context& ctx, VkDeviceSize bytes, uint32_t iterations) {
    const VkBufferUsageFlags usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT;
    auto a = rhi::Buffer::create(ctx, {bytes, usage, rhi::MemoryUsage::kGpuOnly, "bench copy src"});
    if (!a) return a.error();
    auto b = rhi::Buffer::create(ctx, {bytes, usage, rhi::MemoryUsage::kGpuOnly, "bench copy dst"});
    if (!b) return b.error();
    auto set = rhi::StorageBufferSet::create(ctx, 2, "bandwidth copy");
    if (!set) return set.error();
    rhi::write_storage_buffer(ctx, set->set, 0, a->handle());
    rhi::write_storage_buffer(ctx, set->set, 1, b->handle());
    rhi::ComputePipelineDesc desc;
    desc.shader.spirv = shaders_app::find("bandwidth_copy.comp");
    desc.set_layouts = {set->layout.handle()};
    desc.push_constants = {{VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof(uint32_t)}};
    auto pipeline = rhi::Pipeline::create_compute(ctx, desc);
    if (!pipeline) return pipeline.error();
    auto timer = rhi::GpuTimer::create(ctx, 2 * iterations);
    if (!timer) return timer.error();
    const uint32_t words = uint32_t(bytes / 16);
    graph::RenderGraph graph(&ctx);
    graph::ResourceState sa, sb;
    const graph::BufferId src = graph.import_buffer("src", a->handle(), bytes, sa);
    const graph::BufferId dst = graph.import_buffer("dst", b->handle(), bytes, sb);
    graph.add_pass("fill").use(src, graph::Use::kTransferDst).execute([&](VkCommandBuffer cmd) {
        vkCmdFillBuffer(cmd, a->handle(), 0, VK_WHOLE_SIZE, 0x3f800000u);
    });
    for (uint32_t i = 0; i < iterations; ++i) {
        graph.add_pass("copy")
            .use(src, graph::Use::kStorageReadCompute)
            .use(dst, graph::Use::kStorageWriteCompute)
            .execute([&, i](VkCommandBuffer cmd) {
                timer->write(cmd, 2 * i, VK_PIPELINE_STAGE_2_TOP_OF_PIPE_BIT);
                vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline->handle());
                vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline->layout(), 0, 1, &set->set, 0,
                                        nullptr);
                vkCmdPushConstants(cmd, pipeline->layout(), VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof(uint32_t), &words);
                vkCmdDispatch(cmd, (words + 255) / 256, 1, 1);
                timer->write(cmd, 2 * i + 1, VK_PIPELINE_STAGE_2_BOTTOM_OF_PIPE_BIT);
            });
    }
    HIMALAYA_TRY(graph.compile());
    HIMALAYA_TRY(rhi::one_time_submit(ctx, [&](VkCommandBuffer cmd) {
        timer->begin(cmd);
        graph.execute(cmd);
    }));
    auto ticks = timer->read(2 * iterations);
    if (!ticks) return ticks.error();
    std::vector<double> ms;
    for (size_t i = 1; i < iterations; ++i) ms.push_back(timer->ticks_to_ms((*ticks)[2 * i + 1] - (*ticks)[2 * i]));
    return 2.0 * double(bytes) / (median(ms) * 1e-3);
}

Status bench_tonemap(rhi::Context& ctx, const BenchArgs& args) {
    std::vector<passes::TonemapOperator> operators;
    if (args.tonemap == "all") {
        operators.assign(passes::kTonemapOperators.begin(), passes::kTonemapOperators.end());
        operators.push_back(passes::TonemapOperator::kLut);
    } else if (args.tonemap == "lut" || args.tonemap == "ocio") {
        operators = {passes::TonemapOperator::kLut};
    } else {
        auto op = passes::parse_tonemap_operator(args.tonemap);
        if (!op) {
            return make_error(ErrorCode::kInvalidArgument, "--tonemap: " + op.error().message +
                                                               ", lut (the OCIO "
                                                               "LUT path) or all");
        }
        operators = {*op};
    }
    if (args.lut_size < 2 || args.lut_size > 128) {
        return make_error(ErrorCode::kInvalidArgument, "--lut-size must lie in 2..128");
    }
    // The LUT path costs the same for any LUT of a size: an OpenColorIO bake or this shaper identity.
    const auto lut = std::make_shared<const passes::DisplayLut>(passes::make_shaper_display_lut(args.lut_size));
    std::vector<bool> dithers;
    if (args.dither == "off" || args.dither == "both") dithers.push_back(false);
    if (args.dither == "on" || args.dither == "both") dithers.push_back(true);
    if (dithers.empty()) {
        return make_error(ErrorCode::kInvalidArgument, "--dither must be off, on or both, not '" + args.dither + "'");
    }
    auto resources = graph::FrameResources::create(ctx);
    if (!resources) return resources.error();
    auto bandwidth = copy_bandwidth(ctx, 256ull << 20, args.iterations);
    if (!bandwidth) return bandwidth.error();
    std::printf("device: %s\nshader copy bandwidth (read+write): %.1f GB/s\n", ctx.info().name.c_str(),
                *bandwidth * 1e-9);
    std::printf("floor: source read + 4-byte target write at that bandwidth; lut: %u^3 LUT%s\n", args.lut_size,
                args.auto_exposure ? "; times include the automatic-exposure passes" : "");
    std::printf("%-10s %-20s %-9s %-12s %-6s %10s %10s %8s\n", "size", "source format", "path", "operator", "dither",
                "GPU ms", "floor ms", "ratio");
    struct Config {
        passes::OffscreenTonemapTarget variant;
        passes::TonemapSettings settings;
    };
    const passes::OffscreenTonemapTarget compute = passes::preferred_offscreen_target(ctx);
    if (args.path != "compute" && args.path != "graphics" && args.path != "both") {
        return make_error(ErrorCode::kInvalidArgument,
                          "--path must be compute, graphics or both, not '" + args.path + "'");
    }
    std::vector<passes::OffscreenTonemapTarget> variants;
    if (args.path != "compute") variants.push_back({passes::TonemapPath::kGraphics, VK_FORMAT_R8G8B8A8_SRGB});
    if (args.path != "graphics" && compute.path == passes::TonemapPath::kCompute) variants.push_back(compute);
    for (const VkExtent2D size : sizes_of(args, {{1920, 1080}, {3840, 2160}})) {
        for (const VkFormat format : {VK_FORMAT_R16G16B16A16_SFLOAT, VK_FORMAT_R32G32B32A32_SFLOAT}) {
            std::vector<Config> configs;
            for (const passes::OffscreenTonemapTarget& variant : variants) {
                for (const passes::TonemapOperator op : operators) {
                    for (const bool dither : dithers) {
                        passes::TonemapSettings settings;
                        settings.op = op;
                        settings.dither = dither;
                        settings.auto_exposure.enabled = args.auto_exposure;
                        if (op == passes::TonemapOperator::kLut) settings.lut = lut;
                        configs.push_back({variant, settings});
                    }
                }
            }
            for (const Config& config : configs) {
                const passes::OffscreenTonemapTarget& variant = config.variant;
                auto pass =
                    passes::TonemappingPass::create(ctx, **resources, variant.format, variant.path, config.settings);
                if (!pass) return pass.error();
                auto src = rhi::Image::create(
                    ctx, {size.width, size.height, format, VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT,
                          "bench source"});
                auto dst = rhi::Image::create(
                    ctx, {size.width, size.height, variant.format, (*pass)->target_usage(), "bench target"});
                if (!src) return src.error();
                if (!dst) return dst.error();
                auto timer = rhi::GpuTimer::create(ctx, 2 * args.iterations);
                if (!timer) return timer.error();
                graph::ResourceState ss, ds;
                graph::RenderGraph graph(&ctx);
                graph::FrameContext frame;
                (*resources)->fill(frame, 0);
                frame.hdr_color = graph.import_image("src", {src->handle(), src->view(), format, size}, ss);
                frame.target = graph.import_image("dst", {dst->handle(), dst->view(), dst->format(), size}, ds,
                                                  {false, std::nullopt});
                graph.add_pass("clear")
                    .use(frame.hdr_color, graph::Use::kTransferDst)
                    .execute([&](VkCommandBuffer cmd) {
                        const VkClearColorValue value{{0.5f, 1.0f, 2.0f, 1.0f}};
                        const VkImageSubresourceRange range{VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
                        vkCmdClearColorImage(cmd, src->handle(), VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, &value, 1,
                                             &range);
                    });
                for (uint32_t i = 0; i < args.iterations; ++i) {
                    graph.add_pass("t0").execute(
                        [&, i](VkCommandBuffer cmd) { timer->write(cmd, 2 * i, VK_PIPELINE_STAGE_2_TOP_OF_PIPE_BIT); });
                    (*pass)->record(graph, frame);
                    graph.add_pass("t1").execute([&, i](VkCommandBuffer cmd) {
                        timer->write(cmd, 2 * i + 1, VK_PIPELINE_STAGE_2_BOTTOM_OF_PIPE_BIT);
                    });
                }
                HIMALAYA_TRY(graph.compile());
                HIMALAYA_TRY(rhi::one_time_submit(ctx, [&](VkCommandBuffer cmd) {
                    timer->begin(cmd);
                    graph.execute(cmd);
                }));
                auto ticks = timer->read(2 * args.iterations);
                if (!ticks) return ticks.error();
                std::vector<double> ms;
                for (size_t i = 1; i < args.iterations; ++i) {
                    ms.push_back(timer->ticks_to_ms((*ticks)[2 * i + 1] - (*ticks)[2 * i]));
                }
                const double gpu = median(ms);
                const double bytes = double(size.width) * size.height * (rhi::format_texel_size(format) + 4.0);
                const double floor_ms = bytes / *bandwidth * 1e3;
                std::printf("%4ux%-5u %-20s %-9s %-12s %-6s %10.4f %10.4f %7.2fx\n", size.width, size.height,
                            format == VK_FORMAT_R16G16B16A16_SFLOAT ? "R16G16B16A16_SFLOAT" : "R32G32B32A32_SFLOAT",
                            variant.path == passes::TonemapPath::kCompute ? "compute" : "graphics",
                            passes::tonemap_operator_name(config.settings.op), config.settings.dither ? "on" : "off",
                            gpu, floor_ms, gpu / floor_ms);
            }
        }
    }
    return {};
}

// GPU time of the frame's passes, from timestamps around the whole graph.
Status bench_frame(rhi::Context& ctx, const BenchArgs& args) {
    auto loaded = scene::load_scene(args.scene);
    if (!loaded) return loaded.error();
    const scene::Scene& bench_scene = *loaded;
    std::printf("device: %s\nscene: %s (%zu triangles, %zu analytic spheres, %zu emissive triangles)\n",
                ctx.info().name.c_str(), args.scene.c_str(), bench_scene.triangle_count(), bench_scene.spheres.size(),
                bench_scene.emissive_triangles.size());
    for (const VkExtent2D size : sizes_of(args, {{1920, 1080}})) {
        for (const renderer::RenderMode mode : {renderer::RenderMode::kPathTracing, renderer::RenderMode::kRaster}) {
            renderer::RenderSettings settings;
            settings.mode = mode;
            settings.target_samples = 0;
            settings.denoise_enabled = false;
            auto renderer = renderer::Renderer::create(ctx, bench_scene, VK_FORMAT_R8G8B8A8_SRGB, size, settings);
            if (!renderer) return renderer.error();
            auto target = rhi::Image::create(ctx, {size.width, size.height, VK_FORMAT_R8G8B8A8_SRGB,
                                                   VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT, "bench target"});
            if (!target) return target.error();
            graph::ResourceState ts;
            auto timer = rhi::GpuTimer::create(ctx, 2);
            if (!timer) return timer.error();
            auto loop = renderer::FrameLoop::create(ctx);
            if (!loop) return loop.error();
            const uint32_t frames = args.frames ? args.frames : (mode == renderer::RenderMode::kPathTracing ? 16 : 30);
            std::vector<double> gpu_ms;
            renderer::FrameHooks hooks;
            hooks.before = [&](graph::RenderGraph& graph) {
                graph.add_pass("t0").execute([&](VkCommandBuffer c) {
                    timer->begin(c);
                    timer->write(c, 0, VK_PIPELINE_STAGE_2_TOP_OF_PIPE_BIT);
                });
            };
            hooks.target = [&](graph::RenderGraph& graph) -> std::optional<graph::ImageId> {
                return graph.import_image("target", {target->handle(), target->view(), target->format(), size}, ts,
                                          {false, std::nullopt});
            };
            hooks.after = [&](graph::RenderGraph& graph, std::optional<graph::ImageId>) {
                graph.add_pass("t1").execute(
                    [&](VkCommandBuffer c) { timer->write(c, 1, VK_PIPELINE_STAGE_2_BOTTOM_OF_PIPE_BIT); });
            };
            for (uint32_t f = 0; f < frames + 2; ++f) {
                auto value = (*loop)->run(**renderer, hooks);
                if (!value) return value.error();
                HIMALAYA_TRY(ctx.wait(*value));  // one timer: read each frame before reuse
                auto ticks = timer->read(2);
                if (!ticks) return ticks.error();
                if (f >= 2) gpu_ms.push_back(timer->ticks_to_ms((*ticks)[1] - (*ticks)[0]));
            }
            const double ms = median(gpu_ms);
            if (mode == renderer::RenderMode::kPathTracing) {
                std::printf("path tracing %ux%u (%s): %.3f ms/frame GPU (1 spp), %.1f spp/s, %.1f Msamples/s\n",
                            size.width, size.height, args.scene.c_str(), ms, 1e3 / ms,
                            double(size.width) * size.height / (ms * 1e3));
            } else {
                std::printf("raster %ux%u (%s): %.3f ms/frame GPU (forward + tonemapping)\n", size.width, size.height,
                            args.scene.c_str(), ms);
            }
        }
        if (args.denoise) {
            // Main-thread frame time (record + submit + wait for the slot) with and without a denoise
            // in flight: the worker must never stall the render thread.
            renderer::RenderSettings settings;
            settings.target_samples = 0;
            settings.auto_denoise = true;
            settings.auto_denoise_interval = 16;
            settings.denoiser.name = args.frame_denoiser;
            settings.denoiser.weights = args.weights;
            settings.denoiser.device = args.denoise_device == "both" ? "auto" : args.denoise_device;
            auto renderer = renderer::Renderer::create(ctx, bench_scene, VK_FORMAT_R8G8B8A8_SRGB, size, settings);
            if (!renderer) return renderer.error();
            auto loop = renderer::FrameLoop::create(ctx);
            if (!loop) return loop.error();
            std::vector<double> busy, idle, all;
            const uint32_t frames = args.frames ? args.frames * 4 : 240;
            for (uint32_t f = 0; f < frames; ++f) {
                const auto t0 = std::chrono::steady_clock::now();
                HIMALAYA_TRY((*loop)->run(**renderer));
                const double ms =
                    std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
                const auto state = (*renderer)->stats().denoise_state;
                if (f >= 4) {
                    (state == denoise::DenoiseState::kProcessing ? busy : idle).push_back(ms);
                    all.push_back(ms);
                }
            }
            HIMALAYA_TRY(ctx.wait_idle());
            std::printf(
                "main thread %ux%u: no denoise in flight p50 %.3f / p99 %.3f ms (%zu frames); "
                "denoise in flight p50 %.3f / p99 %.3f ms (%zu frames)\n",
                size.width, size.height, percentile(idle, 0.5), percentile(idle, 0.99), idle.size(),
                percentile(busy, 0.5), percentile(busy, 0.99), busy.size());
            const auto stats = (*renderer)->stats();
            std::printf(
                "all frames p50 %.3f / p99 %.3f ms; denoiser %s on the %s, %llu results shown, last %.2f ms "
                "(filter), memory %.1f MiB%s%s\n",
                percentile(all, 0.5), percentile(all, 0.99), args.frame_denoiser.c_str(),
                stats.denoise_device == "gpu" ? "GPU" : "CPU", (unsigned long long)stats.uploads_shown,
                stats.denoise_timings.filter_ms, double(stats.denoise_memory_bytes) / (1024.0 * 1024.0),
                stats.denoise_error.empty() ? "" : "; error: ", stats.denoise_error.c_str());
        }
    }
    return {};
}

// A file removed when it goes out of scope (synthetic weights live only as long as the bench).
struct TempFile {
    std::filesystem::path path;
    TempFile() = default;
    TempFile(const TempFile&) = delete;
    TempFile& operator=(const TempFile&) = delete;
    ~TempFile() {
        std::error_code ec;
        if (!path.empty()) std::filesystem::remove(path, ec);
    }
};

// The GPU UNet alone (docs/gpu-unet.md): device-local RGBA fp32 images, the network's passes
// recorded between two timestamps, one submission per run; nothing is uploaded or read back inside
// the timed span. The image content does not change the work, so the inputs are constant.
// One GPU filter of the denoise bench (GpuUnet, GpuAtrous): its name, the inputs it reads, how one
// run is recorded, and what follows the time on its line.
struct GpuFilterBench {
    const char* name = "";
    bool albedo = true;
    bool normal = true;
    bool half = false;  // albedo, normal and output RGBA fp16 (the engine's images), else all fp32
    std::function<Status(VkCommandBuffer, const denoise::GpuUnetRequest&)> record;
    std::function<std::string(VkExtent2D, double ms)> describe;
    // With --per-pass: the filter's passes into a graph, timed one by one.
    std::function<Status(graph::RenderGraph&, const denoise::GpuUnetRequest&)> add_passes;
};

// --per-pass: GPU time of each pass of `filter` (a timestamp after every pass; median of the
// iterations). The timestamps split the run where its barriers are, so the sum can differ a little
// from the run's time above.
Status bench_gpu_passes(rhi::Context& ctx, const BenchArgs& args, const GpuFilterBench& filter,
                        const denoise::GpuUnetRequest& req) {
    std::vector<std::vector<double>> ms;
    std::vector<std::string> names;
    rhi::GpuTimer timer;  // made at the first run, once the pass count is known
    for (uint32_t it = 0; it < std::max(1u, args.iterations) + 1; ++it) {  // one warm-up run
        graph::RenderGraph graph(&ctx);
        HIMALAYA_TRY(filter.add_passes(graph, req));
        HIMALAYA_TRY(graph.compile());
        const auto passes = uint32_t(graph.pass_count());
        if (it == 0) {
            auto made = rhi::GpuTimer::create(ctx, passes + 1);
            if (!made) return made.error();
            timer = std::move(*made);
        }
        graph.set_after_pass([&](VkCommandBuffer cmd, uint32_t pass) { timer.write(cmd, pass + 1); });
        HIMALAYA_TRY(rhi::one_time_submit(ctx, [&](VkCommandBuffer cmd) {
            timer.begin(cmd);
            timer.write(cmd, 0);
            graph.execute(cmd);
        }));
        auto ticks = timer.read(passes + 1);
        if (!ticks) return ticks.error();
        if (it == 0) {
            ms.assign(passes, {});
            for (uint32_t p = 0; p < passes; ++p) names.push_back(graph.pass_name(p));
            continue;
        }
        for (uint32_t p = 0; p < passes && p < ms.size(); ++p)
            ms[p].push_back(timer.ticks_to_ms((*ticks)[p + 1] - (*ticks)[p]));
    }
    double total = 0.0;
    for (const auto& m : ms) total += median(m);
    for (size_t p = 0; p < ms.size(); ++p) {
        const double t = median(ms[p]);
        std::printf("  %-36s %9.3f ms %5.1f %%\n", names[p].c_str(), t, total > 0.0 ? 100.0 * t / total : 0.0);
    }
    std::printf("  %-36s %9.3f ms (sum of %zu passes)\n", "total", total, ms.size());
    return {};
}

// GPU time (two timestamps around one run, one submission per run, after warm-up runs) of a
// filter on constant inputs, at each size.
Status bench_gpu_filter(rhi::Context& ctx, const BenchArgs& args, const GpuFilterBench& filter) {
    auto timer = rhi::GpuTimer::create(ctx, 2);
    if (!timer) return timer.error();
    const uint32_t iterations = std::max(1u, args.iterations);
    for (const VkExtent2D size : sizes_of(args, {{1920, 1080}, {3840, 2160}})) {
        rhi::Buffer images[4];
        graph::ResourceState states[4];
        denoise::GpuUnetRequest req;
        req.width = size.width;
        req.height = size.height;
        for (uint32_t i = 0; i < 4; ++i) {
            if ((i == 1 && !filter.albedo) || (i == 2 && !filter.normal)) continue;
            const bool half = filter.half && i > 0;
            const VkDeviceSize bytes = VkDeviceSize(size.width) * size.height * 4 * (half ? 2 : sizeof(float));
            auto b =
                rhi::Buffer::create(ctx, {bytes, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                                          rhi::MemoryUsage::kGpuOnly, "bench gpu filter image"});
            if (!b) return b.error();
            images[i] = std::move(*b);
            const denoise::GpuUnetImage image{images[i].handle(), bytes, 0, 0, &states[i], half};
            (i == 0 ? req.color : i == 1 ? req.albedo : i == 2 ? req.normal : req.output) = image;
        }
        // 0.25 in every channel of every input (0x3E800000 in fp32, 0x3400 in fp16), before the first run.
        HIMALAYA_TRY(rhi::one_time_submit(ctx, [&](VkCommandBuffer cmd) {
            for (uint32_t i = 0; i < 3; ++i) {
                if (!images[i].valid()) continue;
                vkCmdFillBuffer(cmd, images[i].handle(), 0, VK_WHOLE_SIZE,
                                filter.half && i > 0 ? 0x34003400u : 0x3E800000u);
            }
            const VkMemoryBarrier2 barrier{VK_STRUCTURE_TYPE_MEMORY_BARRIER_2,     nullptr,
                                           VK_PIPELINE_STAGE_2_CLEAR_BIT,          VK_ACCESS_2_TRANSFER_WRITE_BIT,
                                           VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_READ_BIT};
            const VkDependencyInfo dep{
                VK_STRUCTURE_TYPE_DEPENDENCY_INFO, nullptr, 0, 1, &barrier, 0, nullptr, 0, nullptr};
            vkCmdPipelineBarrier2(cmd, &dep);
        }));
        // Warm-up: at least two runs (scratch allocation, caches) and 0.3 s of them, so that a GPU
        // that just woke up has raised its clocks (an H100's first 1080p runs after a start took 3x).
        std::vector<double> ms;
        uint32_t warm_ups = 0;
        const auto warm_until = std::chrono::steady_clock::now() + std::chrono::milliseconds(300);
        for (uint32_t it = 0; it < iterations + warm_ups || warm_ups == 0; ++it) {
            const bool warming = warm_ups == 0;
            Status recorded;
            HIMALAYA_TRY(rhi::one_time_submit(ctx, [&](VkCommandBuffer cmd) {
                timer->begin(cmd);
                timer->write(cmd, 0);
                recorded = filter.record(cmd, req);
                timer->write(cmd, 1);
            }));
            HIMALAYA_TRY(recorded);
            auto ticks = timer->read(2);
            if (!ticks) return ticks.error();
            if (warming) {
                if (it >= 1 && std::chrono::steady_clock::now() >= warm_until) warm_ups = it + 1;
                continue;
            }
            ms.push_back(timer->ticks_to_ms((*ticks)[1] - (*ticks)[0]));
        }
        const double t = median(ms);
        std::printf("%-16s %4ux%-5u %9.3f ms GPU (p10 %.3f, p90 %.3f, %u runs), %s\n", filter.name, size.width,
                    size.height, t, percentile(ms, 0.1), percentile(ms, 0.9), iterations,
                    filter.describe(size, t).c_str());
        if (args.per_pass && filter.add_passes) HIMALAYA_TRY(bench_gpu_passes(ctx, args, filter, req));
    }
    return {};
}

// --tune: GpuUnet::tune at the first bench size (each variant of each layer between timestamps),
// the table it measured, then the whole network again with the variants it kept.
Status bench_gpu_unet_tuned(rhi::Context& ctx, const BenchArgs& args, denoise::GpuUnet& unet, GpuFilterBench filter,
                            const std::string& name) {
    const VkExtent2D size = sizes_of(args, {{1920, 1080}}).front();
    auto tuned = unet.tune(size.width, size.height, 3);
    if (!tuned) {
        std::printf("%s: not tuned: %s\n", filter.name, tuned.error().message.c_str());
        return {};
    }
    const std::vector<std::string> variants = unet.variants();
    std::printf("%s per-layer tuning at %ux%u (GPU ms, median of 3):\n  %-12s", filter.name, size.width, size.height,
                "layer");
    for (const std::string& v : variants) std::printf(" %16s", v.c_str());
    std::printf("  kept\n");
    for (const denoise::GpuUnetLayerTuning& t : *tuned) {
        std::printf("  %-12s", t.layer.c_str());
        for (const double ms : t.ms) std::printf(" %16.3f", ms);
        std::printf("  %s\n", variants[t.variant - 1].c_str());
    }
    filter.name = name.c_str();
    return bench_gpu_filter(ctx, args, filter);
}

// Each convolution kernel the device runs (the fast path with fp32, then fp16 accumulators, then the
// portable one), in the same run; each fast path's image against the portable one's (OIDN's --ref rule).
Status bench_gpu_unet(rhi::Context& ctx, const BenchArgs& args, const std::filesystem::path& weights) {
    auto network = denoise::UnetNetwork::load(weights);
    if (!network) return network.error();
    const auto shared = std::make_shared<const denoise::UnetNetwork>(std::move(*network));
    const Status coopmat = denoise::GpuUnet::coopmat_supported(ctx);
    const Status acc16 = denoise::GpuUnet::coopmat_supported(ctx, true);
    if (!coopmat) std::printf("%s: timing the portable kernel only\n", coopmat.error().message.c_str());
    if (coopmat && !acc16) std::printf("%s: no fp16-accumulator kernel\n", acc16.error().message.c_str());
    std::vector<std::pair<std::string, std::vector<float>>> outputs;  // the portable kernel's last
    for (const auto kernel :
         {denoise::GpuUnetKernel::kCoopmat, denoise::GpuUnetKernel::kCoopmatAcc16, denoise::GpuUnetKernel::kPortable}) {
        if (kernel == denoise::GpuUnetKernel::kCoopmat && !coopmat) continue;
        if (kernel == denoise::GpuUnetKernel::kCoopmatAcc16 && (!coopmat || !acc16)) continue;
        auto made = denoise::GpuUnet::create(ctx, shared, kernel);
        if (!made) return made.error();
        denoise::GpuUnet& unet = **made;
        const uint32_t inputs = unet.network().input_channels();
        const std::string name = std::string("unet-gpu ") + unet.kernel_name();
        GpuFilterBench filter;
        filter.name = name.c_str();
        filter.albedo = inputs >= 6;
        filter.normal = inputs >= 9;
        filter.record = [&](VkCommandBuffer cmd, const denoise::GpuUnetRequest& req) { return unet.record(cmd, req); };
        filter.add_passes = [&](graph::RenderGraph& graph, const denoise::GpuUnetRequest& req) {
            return unet.add_passes(graph, req);
        };
        filter.describe = [&](VkExtent2D size, double t) {
            const uint32_t pw = (size.width + 15) / 16 * 16;
            const uint32_t ph = (size.height + 15) / 16 * 16;
            const double flops = unet.network().flops(pw, ph);
            const double executed = unet.executed_flops(pw, ph);
            const double arena = double(unet.arena_bytes());
            char line[320];
            std::snprintf(line, sizeof(line),
                          "%7.2f TFLOP/s (dense network; executed %.1f GFLOP%s: %.2f TFLOP/s), %zu dispatches, "
                          "weights %.2f MiB, activations %.1f MiB (%.0f B/px)",
                          t > 0.0 ? flops / (t * 1e-3) * 1e-12 : 0.0, executed * 1e-9,
                          unet.subpixel() ? ", sub-pixel" : "", t > 0.0 ? executed / (t * 1e-3) * 1e-12 : 0.0,
                          unet.dispatch_count(true), double(unet.weight_bytes()) / (1024.0 * 1024.0),
                          arena / (1024.0 * 1024.0), arena / (double(size.width) * size.height));
            return std::string(line);
        };
        HIMALAYA_TRY(bench_gpu_filter(ctx, args, filter));
        const std::string tuned_name = name + " tuned";
        if (args.tune) HIMALAYA_TRY(bench_gpu_unet_tuned(ctx, args, unet, filter, tuned_name));
        auto out = unet.probe(256, 160);
        if (!out) return out.error();
        outputs.emplace_back(unet.kernel_name(), std::move(*out));
    }
    for (size_t k = 0; k + 1 < outputs.size(); ++k) {
        const denoise::KernelAgreement a = denoise::compare_kernel_outputs(outputs[k].second, outputs.back().second);
        std::printf("unet-gpu %s vs portable, 256x160: mean relErr %.3g, outliers %zu (%s)\n", outputs[k].first.c_str(),
                    a.mean_rel, a.outliers, a.agree() ? "agree" : "DISAGREE");
    }
    return {};
}

// The engine's GPU atrous (high quality: 5 passes; clean aux) on its formats: beauty RGBA fp32,
// albedo, normal and result RGBA fp16.
Status bench_gpu_atrous(rhi::Context& ctx, const BenchArgs& args) {
    denoise::DenoiseBackendOptions options;
    options.name = "atrous";
    auto settings = denoise::atrous_settings(options);
    if (!settings) return settings.error();
    auto made = denoise::GpuAtrous::create(ctx, *settings);
    if (!made) return made.error();
    const denoise::GpuAtrous& atrous = **made;
    GpuFilterBench filter;
    filter.name = "atrous-gpu";
    filter.half = true;
    filter.record = [&](VkCommandBuffer cmd, const denoise::GpuUnetRequest& req) {
        denoise::GpuAtrousRequest request;
        static_cast<denoise::GpuUnetRequest&>(request) = req;
        return (*made)->record(cmd, request);
    };
    filter.add_passes = [&](graph::RenderGraph& graph, const denoise::GpuUnetRequest& req) {
        denoise::GpuAtrousRequest request;
        static_cast<denoise::GpuUnetRequest&>(request) = req;
        return (*made)->add_passes(graph, request);
    };
    filter.describe = [&](VkExtent2D size, double t) {
        const double px = double(size.width) * size.height;
        const double scratch = double(atrous.scratch_bytes());
        char line[256];
        std::snprintf(line, sizeof(line), "%8.1f Mpx/s, %zu dispatches, %u passes, scratch %.1f MiB (%.0f B/px)",
                      t > 0.0 ? px / (t * 1e-3) * 1e-6 : 0.0, atrous.dispatch_count(true), atrous.settings().iterations,
                      scratch / (1024.0 * 1024.0), scratch / px);
        return std::string(line);
    };
    return bench_gpu_filter(ctx, args, filter);
}

// --per-pass on the CPU: where the unet backend spends its time on an image of `size` (random
// pixels; the median of 3 runs after a warm-up, each step's time from that run): the input and
// output transforms, every oneDNN step by kind (conv, pool, upsample, concat, reorder), and the
// convs one by one with their GFLOP/s.
Status bench_cpu_unet_steps(const std::filesystem::path& weights, VkExtent2D size, uint32_t threads) {
    denoise::UnetDenoiserOptions options;
    options.weights = weights;
    options.threads = threads;
    auto made = denoise::UnetDenoiser::create(options);
    if (!made) return made.error();
    denoise::UnetDenoiser& unet = **made;
    const uint32_t w = size.width, h = size.height;
    std::vector<float> color(size_t(w) * h * 3), albedo(color.size()), normal(color.size()), out(color.size());
    uint32_t state = 12345;
    auto next = [&] { return float((state = state * 1664525u + 1013904223u) >> 8) / float(1 << 24); };
    for (size_t i = 0; i < color.size(); ++i) {
        color[i] = 4.0f * next();
        albedo[i] = next();
        normal[i] = 2.0f * next() - 1.0f;
    }
    auto view = [&](std::vector<float>& v) {
        denoise::HostImageView image;
        image.data = v.data();
        image.format = denoise::PixelFormat::kFloat3;
        image.width = w;
        image.height = h;
        return image;
    };
    denoise::DenoiseRequest request;
    request.color = view(color);
    request.output = view(out);
    const uint32_t inputs = unet.network() ? unet.network()->input_channels() : 9;
    if (inputs >= 6) request.albedo = view(albedo);
    if (inputs == 9) request.normal = view(normal);
    HIMALAYA_TRY(unet.denoise(request, {}));
    std::vector<std::pair<double, std::vector<denoise::UnetStepTiming>>> runs;
    for (int i = 0; i < 3; ++i) {
        const auto t0 = std::chrono::steady_clock::now();
        HIMALAYA_TRY(unet.denoise(request, {}));
        runs.emplace_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count(),
                          unet.last_timings());
    }
    std::sort(runs.begin(), runs.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    const auto& [total, steps] = runs[1];
    std::vector<std::pair<std::string, double>> kinds;
    auto add = [&](const std::string& kind, double ms) {
        auto it = std::find_if(kinds.begin(), kinds.end(), [&](const auto& k) { return k.first == kind; });
        if (it == kinds.end()) {
            kinds.emplace_back(kind, ms);
        } else {
            it->second += ms;
        }
    };
    for (const denoise::UnetStepTiming& t : steps) add(t.flops > 0.0 ? "conv" : t.label, t.seconds * 1e3);
    std::printf("unet cpu steps %ux%u, %u threads, %zu tile(s): %.2f ms (median of 3)\n", w, h, threads,
                unet.last_tile_count(), total);
    for (const auto& [kind, ms] : kinds)
        std::printf("  %-10s %10.2f ms %6.1f %%\n", kind.c_str(), ms, 100.0 * ms / total);
    for (const denoise::UnetStepTiming& t : steps) {
        if (t.flops <= 0.0) continue;
        std::printf("    %-12s %9.2f ms %8.1f GFLOP/s\n", t.label.c_str(), t.seconds * 1e3,
                    t.seconds > 0.0 ? t.flops / t.seconds * 1e-9 : 0.0);
    }
    return {};
}

// The register-only cooperative-matrix probe (denoise::measure_coopmat_peak): the tensor rate each
// extension gives, the ceiling of the GPU UNet's fast path.
Status bench_coopmat_peak(rhi::Context& ctx) {
    std::printf("device: %s\n", ctx.info().name.c_str());
    auto peaks = denoise::measure_coopmat_peak(ctx);
    if (!peaks) return peaks.error();
    std::printf("%-26s %-12s %7s %10s %9s\n", "coopmat peak: extension", "accumulator", "chains", "ms", "TFLOP/s");
    for (const denoise::CoopmatPeak& p : *peaks) {
        std::printf("%-26s %-12s %7u %10.3f %9.1f\n", p.api.c_str(), p.acc16 ? "fp16" : "fp32", p.chains, p.ms,
                    p.tflops);
    }
    return {};
}

Status bench_denoise(rhi::Context& ctx, const BenchArgs& args) {
    if (args.coopmat_peak) return bench_coopmat_peak(ctx);
    std::printf("device: %s, host threads: %u\n", ctx.info().name.c_str(), std::thread::hardware_concurrency());
    // Random weights of the named OIDN network (9 inputs) for the unet backend when no real ones are given.
    TempFile synthetic;
    if (!args.synthetic_weights.empty()) {
        if (!args.weights.empty()) {
            std::printf("--synthetic-weights %s ignored: --weights %s given\n", args.synthetic_weights.c_str(),
                        args.weights.c_str());
        } else {
            std::error_code ec;
            const std::filesystem::path dir = std::filesystem::temp_directory_path(ec);
            if (ec)
                return make_error(ErrorCode::kIoError, "no temporary folder for synthetic weights: " + ec.message());
            const auto stamp = std::chrono::steady_clock::now().time_since_epoch().count();
            const std::filesystem::path path =
                dir / ("himalaya_synthetic_" + args.synthetic_weights + "_" + std::to_string(stamp) + ".tza");
            HIMALAYA_TRY(denoise::write_synthetic_unet_weights(path, args.synthetic_weights, 9, 1));
            synthetic.path = path;
            std::printf(
                "unet weights: synthetic %s, 9 inputs, random (%s): timings measure speed only, not "
                "quality\n",
                args.synthetic_weights.c_str(), path.string().c_str());
        }
    }
    std::printf("%-8s %-10s %12s %12s %12s %12s %10s %12s %10s\n", "backend", "size", "total ms", "readback ms",
                "filter ms", "upload ms", "GFLOP/s", "GFLOP/s/core", "MiB");
    size_t timed = 0;
    std::string skipped;
    const bool on_cpu = args.denoise_device != "gpu";
    const bool on_gpu = args.denoise_device != "cpu";
    for (const std::string& name : on_cpu ? args.denoisers : std::vector<std::string>{}) {
        denoise::DenoiseBackendOptions options;
        options.name = name;
        options.weights = name == "unet" && !synthetic.path.empty() ? synthetic.path.string() : args.weights;
        options.threads = args.threads;
        const uint32_t threads = options.threads ? options.threads : std::max(1u, std::thread::hardware_concurrency());
        auto probe = denoise::create_denoise_backend(options);
        if (!probe) {
            std::printf("%-8s skipped: %s\n", name.c_str(), probe.error().message.c_str());
            skipped += (skipped.empty() ? "" : ", ") + name;
            continue;
        }
        ++timed;
        for (const VkExtent2D size : sizes_of(args, {{512, 512}, {1920, 1080}})) {
            renderer::RenderSettings settings;
            settings.target_samples = 2;
            settings.auto_denoise = false;
            settings.denoiser = options;
            auto renderer = renderer::Renderer::create(ctx, scene::make_cornell_box_scene(), VK_FORMAT_R8G8B8A8_SRGB,
                                                       size, settings);
            if (!renderer) return renderer.error();
            auto loop = renderer::FrameLoop::create(ctx);
            if (!loop) return loop.error();
            std::vector<double> total, readback, filter, upload;
            const uint32_t runs = 3;
            uint32_t done_runs = 0;
            bool pending = false;
            for (uint32_t f = 0; done_runs < runs && f < 100000; ++f) {
                const auto before = (*renderer)->stats();
                if (!pending && before.converged && before.denoise_state == denoise::DenoiseState::kIdle) {
                    (*renderer)->request_manual_denoise();
                    pending = true;
                }
                HIMALAYA_TRY((*loop)->run(**renderer));
                if ((*renderer)->stats().uploads_shown != before.uploads_shown) {
                    const auto t = (*renderer)->stats().denoise_timings;
                    total.push_back(t.total_ms);
                    readback.push_back(t.readback_wait_ms);
                    filter.push_back(t.filter_ms);
                    upload.push_back(t.upload_ms);
                    ++done_runs;
                    pending = false;
                }
                const auto err = (*renderer)->stats().denoise_error;
                if (!err.empty()) return make_error(ErrorCode::kInternal, (name + ": ").append(err));
                std::this_thread::sleep_for(std::chrono::microseconds(200));
            }
            HIMALAYA_TRY(ctx.wait_idle());
            const double flops = (*probe)->flops(size.width, size.height);
            const double f_ms = median(filter);
            const double gflops = flops > 0.0 && f_ms > 0.0 ? flops / (f_ms * 1e-3) * 1e-9 : 0.0;
            // Per core only for the unet backend: its threads are the host cores it was given.
            char per_core[32] = "-";
            if (name == "unet" && gflops > 0.0) std::snprintf(per_core, sizeof(per_core), "%.1f", gflops / threads);
            std::printf("%-8s %4ux%-5u %12.2f %12.2f %12.2f %12.2f %10s %12s %10.1f\n", name.c_str(), size.width,
                        size.height, median(total), median(readback), f_ms, median(upload),
                        gflops > 0.0 ? std::to_string(int(gflops)).c_str() : "-", per_core,
                        double((*renderer)->stats().denoise_memory_bytes) / (1024.0 * 1024.0));
            if (args.per_pass && name == "unet") {
                denoise::UnetFeatures features;
                features.albedo = features.normal = features.clean_aux = true;
                auto weights = denoise::resolve_unet_weights(options.weights, features, denoise::DenoiseQuality::kHigh);
                if (!weights) return weights.error();
                HIMALAYA_TRY(bench_cpu_unet_steps(*weights, size, threads));
            }
        }
    }
    for (const std::string& name : on_gpu ? args.denoisers : std::vector<std::string>{}) {
        if (name == "atrous") {
            HIMALAYA_TRY(bench_gpu_atrous(ctx, args));
            ++timed;
            continue;
        }
        if (name != "unet") {
            std::printf("%-8s skipped on the GPU: only unet and atrous run there\n", name.c_str());
            skipped += (skipped.empty() ? "" : ", ") + name + " (gpu)";
            continue;
        }
        denoise::UnetFeatures features;  // the engine's request: HDR colour, albedo, normal, clean aux
        features.albedo = features.normal = features.clean_aux = true;
        Result<std::filesystem::path> weights = denoise::resolve_unet_weights(
            !synthetic.path.empty() ? synthetic.path.string() : args.weights, features, denoise::DenoiseQuality::kHigh);
        if (!weights) {
            std::printf("%-8s skipped: %s\n", "unet-gpu", weights.error().message.c_str());
            skipped += (skipped.empty() ? "" : ", ") + std::string("unet-gpu");
            continue;
        }
        std::printf("unet-gpu weights %s\n", weights->string().c_str());
        HIMALAYA_TRY(bench_gpu_unet(ctx, args, *weights));
        ++timed;
    }
    if (timed == 0) {
        return make_error(ErrorCode::kNotFound, "every backend was skipped (" + skipped + "): nothing was timed");
    }
    return {};
}

}  // namespace

void add_bench_command(CLI::App& app, CommonOptions& common, int* exit_code) {
    auto args = std::make_shared<BenchArgs>();
    auto* bench = app.add_subcommand("bench", "benchmarks (GPU timestamps; numbers only)");
    bench->require_subcommand(1);
    auto add_size = [&](CLI::App* cmd) {
        cmd->add_option("--width", args->width, "width (default: each benchmark's sizes)");
        cmd->add_option("--height", args->height, "height");
    };
    auto* tonemap = bench->add_subcommand("tonemap", "TonemappingPass GPU time vs the copy-bandwidth floor");
    add_size(tonemap);
    tonemap->add_option("--iterations", args->iterations, "timed repetitions")->capture_default_str();
    tonemap
        ->add_option("--tonemap", args->tonemap,
                     "operator to time (aces, aces-hill, agx, pbr-neutral, reinhard, none, lut = the OpenColorIO "
                     "LUT path) or all")
        ->capture_default_str();
    tonemap->add_option("--dither", args->dither, "time with dithering off, on or both")->capture_default_str();
    tonemap->add_option("--lut-size", args->lut_size, "LUT path (lut, the OpenColorIO path): samples per axis")
        ->capture_default_str();
    tonemap->add_option("--path", args->path, "time the compute path, the graphics path or both")
        ->capture_default_str();
    tonemap->add_flag("--auto-exposure", args->auto_exposure,
                      "include the automatic-exposure histogram and adaptation passes in the time");

    auto* frame = bench->add_subcommand("frame", "path-tracing samples/s and raster frame time of a scene");
    add_size(frame);
    frame->add_option("--scene", args->scene, "cornell, furnace, random:SEED, or a .gltf/.glb file")
        ->capture_default_str();
    add_describe_option(frame, args->describe);
    frame->add_option("--frames", args->frames, "frames to time");
    frame->add_flag("--denoise", args->denoise, "also main-thread frame times with and without a denoise in flight");
    frame->add_option("--denoiser", args->frame_denoiser, "with --denoise: atrous, unet or oidn")
        ->capture_default_str();
    frame->add_option("--weights", args->weights, "with --denoise: UNet weights (.tza or folder)");
    frame->add_option("--denoise-device", args->denoise_device, "with --denoise: auto, gpu or cpu")
        ->check(CLI::IsMember({"auto", "gpu", "cpu"}));
    auto* denoise = bench->add_subcommand("denoise", "end-to-end denoise latency per backend");
    add_size(denoise);
    denoise->add_option("--denoiser", args->denoisers, "backends to time (default: atrous unet oidn)");
    denoise->add_option("--weights", args->weights, "UNet weights (.tza or folder)");
    denoise->add_option("--synthetic-weights", args->synthetic_weights,
                        "without --weights: time unet on random weights of this OIDN network (unet, unet_small, "
                        "unet_large, unet_xl; 9 inputs); speed only, not quality");
    denoise->add_option("--threads", args->threads, "host worker threads (0 = all)");
    denoise
        ->add_option("--denoise-device", args->denoise_device,
                     "cpu: the engine's host backends (end-to-end latency); gpu: the GPU backends alone (unet, "
                     "atrous; GPU timestamps, default sizes 1080p and 4K); both")
        ->check(CLI::IsMember({"cpu", "gpu", "both"}))
        ->capture_default_str();
    denoise->add_option("--iterations", args->iterations, "timed runs per size of the GPU backends")
        ->capture_default_str();
    denoise->add_flag(
        "--per-pass", args->per_pass,
        "also the GPU time of each pass of the GPU UNet and atrous (a timestamp after every pass), and where the "
        "CPU unet spends its time (transforms, each oneDNN step)");
    denoise->add_flag("--coopmat-peak", args->coopmat_peak,
                      "only the cooperative-matrix throughput probe: TFLOP/s of register-only 16x16x16 "
                      "multiply-adds per extension (NV, KHR), accumulator type and chain count");
    denoise->add_flag("--tune", args->tune,
                      "with --denoise-device gpu: also tune the GPU UNet's kernel variant per layer at the first size "
                      "(timestamps around each layer) and time it again with the variants kept");
    auto run = [args, &common, exit_code](Status (*fn)(rhi::Context&, const BenchArgs&)) {
        if (const Status st = check_width_and_height(args->width != 0, args->height != 0, "the default sizes"); !st) {
            *exit_code = report(st.error());
            return;
        }
        auto ctx = make_context(common);
        if (!ctx) {
            *exit_code = report(ctx.error());
            return;
        }
        const Status st = fn(**ctx, *args);
        *exit_code = st ? 0 : report(st.error());
    };
    tonemap->callback([run] { run(bench_tonemap); });
    frame->callback([args, run, exit_code] {
        if (args->describe) {
            const Status st = print_scene_description(args->scene, {});
            *exit_code = st ? 0 : report(st.error());
            return;
        }
        run(bench_frame);
    });
    denoise->callback([run] { run(bench_denoise); });
}

}  // namespace himalaya::app

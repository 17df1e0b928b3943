// The engine's Denoiser with a GPU stage (backend.device "gpu"): the UNet recorded into the frame
// that traced the samples, the result copied into the denoised image in a later frame, on real
// Vulkan (lavapipe) under validation. Same protocol and states as the CPU path: generation change,
// stale result, resize, abort, release, faults (device lost, a frame that never completes), backend
// switching and "auto" falling back to the CPU.
#include <himalaya/base/half.h>
#include <himalaya/base/host_image.h>
#include <himalaya/denoise/atrous_backend.h>
#include <himalaya/denoise/backends.h>
#include <himalaya/denoise/denoiser.h>
#include <himalaya/denoise/gpu/gpu_atrous_stage.h>
#include <himalaya/denoise/gpu/gpu_unet_stage.h>
#include <himalaya/denoise/unet/unet_denoiser.h>
#include <himalaya/denoise/unet/unet_synthetic.h>
#include <himalaya/graph/gpu_transfer.h>
#include <himalaya/rhi/commands.h>
#include <himalaya/rhi/image.h>

#include "support/gpu_fixture.h"
#include "support/test_paths.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <functional>
#include <thread>
#include <vector>

namespace himalaya::denoise {
namespace {

using Clock = std::chrono::steady_clock;

class GpuDenoiserTest : public test::GpuTest {
protected:
    uint32_t w_ = 21;  // odd: padding and partial workgroups
    uint32_t h_ = 13;

    void SetUp() override {
        GpuTest::SetUp();
        if (!ctx_) return;
        weights_ = test::output_dir() / "gpu_denoiser_unet_small.tza";
        const Status written = write_synthetic_unet_weights(weights_, "unet_small", 9, 5);
        ASSERT_TRUE(written) << written.error().message;
        ASSERT_NO_FATAL_FAILURE(make_images(w_, h_));
        auto ring = rhi::FrameRing::create(ctx());
        ASSERT_TRUE(ring) << ring.error().message;
        ring_ = std::move(*ring);
        auto gate = rhi::TimelineSemaphore::create(ctx(), 0, "test gate");
        ASSERT_TRUE(gate) << gate.error().message;
        gate_ = std::move(*gate);
        graph_ = std::make_unique<graph::RenderGraph>(&ctx());
    }

    void TearDown() override {
        if (ctx_) {
            if (gate_.handle() && gate_.value() < gate_target_) {
                EXPECT_TRUE(gate_.signal(gate_target_));
            }
            denoiser_.reset();
            (void)ctx_->wait_idle();
            graph_.reset();
            ring_.reset();
            gate_.reset();
            beauty_.reset();
            albedo_.reset();
            normal_.reset();
            denoised_.reset();
        }
        GpuTest::TearDown();
    }

    // Smooth HDR colour with noise, albedo and normal patterns; the host copies keep what the GPU holds.
    void make_images(uint32_t w, uint32_t h) {
        w_ = w;
        h_ = h;
        beauty_host_ = base::HostImage(w, h, 4);
        albedo_host_ = base::HostImage(w, h, 4);
        normal_host_ = base::HostImage(w, h, 4);
        for (uint32_t y = 0; y < h; ++y) {
            for (uint32_t x = 0; x < w; ++x) {
                for (uint32_t c = 0; c < 3; ++c) {
                    const float n = float((x * 7 + y * 13 + c * 5) % 11) / 11.0f;
                    beauty_host_.at(x, y, c) = (0.3f + 0.5f * std::sin(0.3f * float(x + c))) * (0.5f + n) * 4.0f;
                    // fp16 images: the host copies hold the rounded values the GPU reads.
                    albedo_host_.at(x, y, c) = base::half_to_float(base::float_to_half(0.2f + 0.6f * n));
                    normal_host_.at(x, y, c) =
                        base::half_to_float(base::float_to_half(std::cos(0.2f * float(y + 3 * c))));
                }
                beauty_host_.at(x, y, 3) = albedo_host_.at(x, y, 3) = normal_host_.at(x, y, 3) = 1.0f;
            }
        }
        const VkImageUsageFlags usage = VK_IMAGE_USAGE_TRANSFER_SRC_BIT | VK_IMAGE_USAGE_SAMPLED_BIT;
        load(beauty_, beauty_state_, beauty_host_, VK_FORMAT_R32G32B32A32_SFLOAT, usage, "beauty");
        load(albedo_, albedo_state_, albedo_host_, VK_FORMAT_R16G16B16A16_SFLOAT, usage, "albedo");
        load(normal_, normal_state_, normal_host_, VK_FORMAT_R16G16B16A16_SFLOAT, usage, "normal");
        load(denoised_, denoised_state_, base::HostImage(w, h, 4, 7.0f), VK_FORMAT_R16G16B16A16_SFLOAT, usage,
             "denoised");
    }

    void load(rhi::Image& out, graph::ResourceState& state, const base::HostImage& image, VkFormat format,
              VkImageUsageFlags usage, const char* name) {
        state = {};
        auto uploaded = graph::upload_image(ctx(), image, format, usage, state, name);
        ASSERT_TRUE(uploaded) << uploaded.error().message;
        out = std::move(*uploaded);
    }

    // With declare_usage_ the graph knows the images' usage (as the Renderer imports them): the
    // stage samples them instead of copying.
    graph::ImportedImage imported(const rhi::Image& image) const {
        return graph::ImportedImage{image.handle(),
                                    image.view(),
                                    image.format(),
                                    image.extent(),
                                    VK_IMAGE_ASPECT_COLOR_BIT,
                                    declare_usage_ ? image.usage() : 0u};
    }
    bool declare_usage_ = false;

    DenoiserOptions gpu_options() {
        DenoiserOptions options;
        options.backend.name = "unet";
        options.backend.weights = weights_.string();
        options.backend.device = "gpu";
        options.failure_backoff_s = 0.0;
        options.backend_factory = create_denoise_backend;
        options.gpu_stage_factory = create_gpu_denoise_stage;
        return options;
    }

    Denoiser& make(const DenoiserOptions& options) {
        auto denoiser = Denoiser::create(ctx(), options);
        EXPECT_TRUE(denoiser) << denoiser.error().message;
        denoiser_ = std::move(*denoiser);
        return *denoiser_;
    }

    struct Ids {
        graph::ImageId beauty, albedo, normal, denoised;
    };
    using Build = std::function<void(graph::RenderGraph&, const Ids&, std::vector<VkSemaphoreSubmitInfo>&)>;
    // One frame; a gated frame cannot start on the GPU before the test signals the gate.
    void frame(const Build& build, bool gated = false) {
        auto cmd = ring_.begin();
        ASSERT_TRUE(cmd) << cmd.error().message;
        graph::RenderGraph& graph = *graph_;
        graph.reset();
        Ids ids;
        ids.beauty = graph.import_image("beauty", imported(beauty_), beauty_state_);
        ids.albedo = graph.import_image("albedo", imported(albedo_), albedo_state_);
        ids.normal = graph.import_image("normal", imported(normal_), normal_state_);
        ids.denoised = graph.import_image("denoised", imported(denoised_), denoised_state_);
        std::vector<VkSemaphoreSubmitInfo> signals;
        build(graph, ids, signals);
        ASSERT_TRUE(graph.compile());
        graph.execute(*cmd);
        std::vector<VkSemaphoreSubmitInfo> waits;
        if (gated) {
            VkSemaphoreSubmitInfo wait{VK_STRUCTURE_TYPE_SEMAPHORE_SUBMIT_INFO};
            wait.semaphore = gate_.handle();
            wait.value = ++gate_target_;
            wait.stageMask = VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT;
            waits.push_back(wait);
        }
        auto value = ring_.submit(waits, signals);
        ASSERT_TRUE(value) << value.error().message;
    }

    // Waits (bounded) until the GPU stage exists and a request is accepted.
    bool request(Denoiser& d, uint32_t generation, uint32_t samples = 8) {
        const auto deadline = Clock::now() + std::chrono::seconds(60);
        const uint32_t errors = d.error_count();
        while (Clock::now() < deadline) {
            auto accepted = d.request_denoise(generation, samples, w_, h_);
            EXPECT_TRUE(accepted) << accepted.error().message;
            if (!accepted) return false;
            if (*accepted) return true;
            if (d.error_count() != errors) {
                ADD_FAILURE() << d.last_error();
                return false;
            }
            std::this_thread::sleep_for(std::chrono::milliseconds(5));
        }
        ADD_FAILURE() << "request never accepted";
        return false;
    }

    // Request + the denoise passes recorded into a frame + launch; the frame is submitted.
    void start(Denoiser& d, uint32_t generation, bool gated = false) {
        ASSERT_TRUE(request(d, generation));
        ASSERT_EQ(d.state(), DenoiseState::kReadbackPending);
        frame(
            [&](graph::RenderGraph& graph, const Ids& ids, std::vector<VkSemaphoreSubmitInfo>& signals) {
                ASSERT_TRUE(d.record_readback(graph, ids.beauty, ids.albedo, ids.normal));
                auto signal = d.launch_processing();
                ASSERT_TRUE(signal) << signal.error().message;
                signals.push_back(signal->submit_info());
            },
            gated);
        EXPECT_EQ(d.state(), DenoiseState::kProcessing);
        EXPECT_FALSE(d.worker_running());  // no worker thread on the GPU path
    }

    // Polls (never blocking) until the result is ready, then uploads it in the next frame.
    void finish(Denoiser& d, uint32_t generation) {
        const auto deadline = Clock::now() + std::chrono::seconds(120);
        bool ready = false;
        while (!ready && Clock::now() < deadline) {
            ready = d.poll_upload_ready(generation);
            if (!ready) std::this_thread::sleep_for(std::chrono::milliseconds(5));
        }
        ASSERT_TRUE(ready) << d.last_error();
        frame([&](graph::RenderGraph& graph, const Ids& ids, std::vector<VkSemaphoreSubmitInfo>&) {
            ASSERT_TRUE(d.record_upload(graph, ids.denoised));
        });
        ASSERT_TRUE(d.complete_upload());
        EXPECT_EQ(d.state(), DenoiseState::kIdle);
    }

    base::HostImage read_denoised() {
        auto bytes = graph::download_texels(ctx(), imported(denoised_), denoised_state_);
        EXPECT_TRUE(bytes) << bytes.error().message;
        if (!bytes) return {};
        auto image = graph::unpack_texels(bytes->data(), w_, h_, VK_FORMAT_R16G16B16A16_SFLOAT);
        EXPECT_TRUE(image) << image.error().message;
        return image ? std::move(*image) : base::HostImage{};
    }

    // The CPU unet on the same inputs, rounded to fp16 like the denoised image.
    base::HostImage cpu_reference() {
        UnetDenoiserOptions options;
        options.weights = weights_;
        options.threads = 2;
        auto cpu = UnetDenoiser::create(options);
        EXPECT_TRUE(cpu) << cpu.error().message;
        base::HostImage out(w_, h_, 4);
        if (!cpu) return out;
        DenoiseRequest r;
        r.color = HostImageView{beauty_host_.pixels.data(), PixelFormat::kFloat4, w_, h_};
        r.albedo = HostImageView{albedo_host_.pixels.data(), PixelFormat::kFloat4, w_, h_};
        r.normal = HostImageView{normal_host_.pixels.data(), PixelFormat::kFloat4, w_, h_};
        r.output = HostImageView{out.pixels.data(), PixelFormat::kFloat4, w_, h_};
        const Status st = (*cpu)->denoise(r, {});
        EXPECT_TRUE(st) << st.error().message;
        return out;
    }

    // The CPU atrous (what the Denoiser's worker runs for device "cpu") on the same inputs.
    base::HostImage cpu_atrous_reference(bool clean_aux = true) {
        auto cpu = create_atrous_backend({});
        EXPECT_TRUE(cpu) << cpu.error().message;
        base::HostImage out(w_, h_, 4);
        if (!cpu) return out;
        DenoiseRequest r;
        r.color = HostImageView{beauty_host_.pixels.data(), PixelFormat::kFloat4, w_, h_};
        r.albedo = HostImageView{albedo_host_.pixels.data(), PixelFormat::kFloat4, w_, h_};
        r.normal = HostImageView{normal_host_.pixels.data(), PixelFormat::kFloat4, w_, h_};
        r.output = HostImageView{out.pixels.data(), PixelFormat::kFloat4, w_, h_};
        r.clean_aux = clean_aux;
        const Status st = (*cpu)->denoise(r, {});
        EXPECT_TRUE(st) << st.error().message;
        return out;
    }

    // Largest relative error of RGB against the CPU reference rounded to fp16.
    double max_rel_error(const base::HostImage& gpu, const base::HostImage& cpu) {
        double worst = 0.0;
        for (uint32_t y = 0; y < h_; ++y) {
            for (uint32_t x = 0; x < w_; ++x) {
                for (uint32_t c = 0; c < 3; ++c) {
                    const double e =
                        base::half_to_float(base::float_to_half(std::clamp(cpu.at(x, y, c), -65504.0f, 65504.0f)));
                    if (!std::isfinite(gpu.at(x, y, c))) return 1e9;
                    worst = std::max(worst, std::abs(double(gpu.at(x, y, c)) - e) / (std::abs(e) + 1e-2));
                }
            }
        }
        return worst;
    }

    // Mean relative error of RGB against the CPU reference (OIDN's --ref measure).
    double mean_rel_error(const base::HostImage& gpu, const base::HostImage& cpu) {
        double sum = 0.0;
        size_t n = 0;
        for (uint32_t y = 0; y < h_; ++y) {
            for (uint32_t x = 0; x < w_; ++x) {
                for (uint32_t c = 0; c < 3; ++c) {
                    // The denoised image is finite: clamped to the fp16 range, as the GPU writes it.
                    const double e =
                        base::half_to_float(base::float_to_half(std::clamp(cpu.at(x, y, c), -65504.0f, 65504.0f)));
                    if (!std::isfinite(gpu.at(x, y, c))) return 1e9;
                    sum += std::abs(double(gpu.at(x, y, c)) - e) / (std::abs(e) + 1e-2);
                    ++n;
                }
            }
        }
        return sum / double(n);
    }

    std::filesystem::path weights_;
    std::unique_ptr<Denoiser> denoiser_;
    base::HostImage beauty_host_, albedo_host_, normal_host_;
    rhi::Image beauty_, albedo_, normal_, denoised_;
    graph::ResourceState beauty_state_, albedo_state_, normal_state_, denoised_state_;
    rhi::FrameRing ring_;
    rhi::TimelineSemaphore gate_;
    uint64_t gate_target_ = 0;
    std::unique_ptr<graph::RenderGraph> graph_;
};

// The whole cycle on the GPU gives the CPU unet's result, alpha 1, with GPU memory reported and
// released, and timings from timestamps.
TEST_F(GpuDenoiserTest, CycleMatchesTheCpuUnet) {
    Denoiser& d = make(gpu_options());
    EXPECT_EQ(d.memory_bytes(), 0u);  // nothing before the first request
    start(d, 1);
    EXPECT_EQ(d.device(), "gpu");
    EXPECT_NE(d.gpu_detail().find("unet-gpu"), std::string::npos) << d.gpu_detail();
    EXPECT_NE(d.gpu_detail().find("portable kernel"), std::string::npos) << d.gpu_detail();  // lavapipe
    EXPECT_GT(d.memory_bytes(), 0u);
    EXPECT_EQ(d.staging_allocation_count(), 0u);  // no staging on the GPU path
    finish(d, 1);
    const base::HostImage gpu = read_denoised();
    const base::HostImage cpu = cpu_reference();
    const double err = mean_rel_error(gpu, cpu);
    std::printf("GPU engine vs CPU unet: mean relErr %.3g, filter %.2f ms GPU, total %.2f ms\n", err,
                d.last_timings().filter_ms, d.last_timings().total_ms);
    EXPECT_LE(err, 0.003);
    EXPECT_EQ(gpu.at(0, 0, 3), 1.0f);
    EXPECT_NE(gpu.at(3, 4, 0), 7.0f);  // the sentinel was overwritten
    EXPECT_EQ(d.last_timings().sample_count, 8u);
    if (ctx().info().features.timestamps) {
        EXPECT_GT(d.last_timings().filter_ms, 0.0);
    }
    EXPECT_TRUE(d.last_error().empty());
    d.release_memory();
    EXPECT_EQ(d.memory_bytes(), 0u);
    EXPECT_EQ(d.device(), "");
    start(d, 2);  // the stage is made again
    finish(d, 2);
    EXPECT_LE(mean_rel_error(read_denoised(), cpu), 0.003);
}

// Images the graph knows to be sampleable are read by the filter itself: no copies, 32 B/px less
// memory (beauty 16, albedo 8, normal 8), and the same denoised image bit for bit; one Denoiser
// switching between the two paths (copy, sample, copy: the stage reallocates), for the unet and
// the atrous stage.
TEST_F(GpuDenoiserTest, SampledInputsNeedNoCopies) {
    for (const char* backend : {"unet", "atrous"}) {
        SCOPED_TRACE(backend);
        DenoiserOptions options = gpu_options();
        options.backend.name = backend;
        Denoiser& d = make(options);
        std::vector<uint16_t> results[3];
        uint64_t memory[3] = {};
        for (uint32_t cycle = 0; cycle < 3; ++cycle) {
            declare_usage_ = cycle == 1;
            start(d, cycle + 1);
            memory[cycle] = d.memory_bytes();
            finish(d, cycle + 1);
            auto bytes = graph::download_texels(ctx(), imported(denoised_), denoised_state_);
            ASSERT_TRUE(bytes) << bytes.error().message;
            results[cycle].resize(bytes->size() / 2);
            std::memcpy(results[cycle].data(), bytes->data(), bytes->size());
        }
        EXPECT_EQ(memory[0] - memory[1], uint64_t(w_) * h_ * 32);
        EXPECT_EQ(memory[2], memory[0]);
        EXPECT_EQ(results[0], results[1]);
        EXPECT_EQ(results[2], results[1]);
        EXPECT_NE(results[1][0], base::float_to_half(7.0f));  // the sentinel was overwritten
        denoiser_.reset();
    }
    declare_usage_ = false;
}

// A generation change while the GPU works: the result is never offered; the next cycle works.
TEST_F(GpuDenoiserTest, GenerationChangeDiscardsTheJob) {
    Denoiser& d = make(gpu_options());
    start(d, 1, /*gated=*/true);
    EXPECT_FALSE(d.poll_upload_ready(2));
    EXPECT_EQ(d.state(), DenoiseState::kIdle);
    ASSERT_TRUE(gate_.signal(gate_target_));
    ASSERT_TRUE(ctx().wait_idle());
    EXPECT_FALSE(d.poll_upload_ready(2));  // the finished old job stays forgotten
    start(d, 2);
    finish(d, 2);
    EXPECT_TRUE(d.last_error().empty());
}

// Abort, then a resize: memory follows the new extent; the result has the new size.
TEST_F(GpuDenoiserTest, AbortAndResize) {
    Denoiser& d = make(gpu_options());
    start(d, 1);
    d.abort();
    EXPECT_EQ(d.state(), DenoiseState::kIdle);
    const uint64_t small = d.memory_bytes();
    ASSERT_TRUE(ctx().wait_idle());
    d.on_resize(33, 18);
    ASSERT_NO_FATAL_FAILURE(make_images(33, 18));
    start(d, 2);
    EXPECT_GT(d.memory_bytes(), small);
    finish(d, 2);
    const base::HostImage gpu = read_denoised(), cpu = cpu_reference();
    ASSERT_EQ(gpu.width, 33u);
    EXPECT_LE(mean_rel_error(gpu, cpu), 0.003);
}

// VK_ERROR_DEVICE_LOST where the job's completion is checked: one clean error, no hang, Idle.
TEST_F(GpuDenoiserTest, DeviceLostIsACleanError) {
    DenoiserOptions options = gpu_options();
    options.faults.readback_wait_result = VK_ERROR_DEVICE_LOST;
    Denoiser& d = make(options);
    start(d, 1);
    EXPECT_FALSE(d.poll_upload_ready(1));
    EXPECT_EQ(d.state(), DenoiseState::kIdle);
    EXPECT_EQ(d.error_count(), 1u);
    EXPECT_NE(d.last_error().find("VK_ERROR_DEVICE_LOST"), std::string::npos) << d.last_error();
}

// A frame that never completes (held on a gate): the job fails after readback_timeout_s, polling
// never blocks, and the next job works once the GPU moves again.
TEST_F(GpuDenoiserTest, FrameThatNeverCompletesTimesOut) {
    DenoiserOptions options = gpu_options();
    options.readback_timeout_s = 0.2;
    Denoiser& d = make(options);
    start(d, 1, /*gated=*/true);
    const auto t0 = Clock::now();
    while (d.state() == DenoiseState::kProcessing && Clock::now() - t0 < std::chrono::seconds(10)) {
        const auto p0 = Clock::now();
        EXPECT_FALSE(d.poll_upload_ready(1));
        EXPECT_LT(std::chrono::duration<double>(Clock::now() - p0).count(), 0.1);  // never waits
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    EXPECT_EQ(d.state(), DenoiseState::kIdle);
    EXPECT_NE(d.last_error().find("did not complete"), std::string::npos) << d.last_error();
    ASSERT_TRUE(gate_.signal(gate_target_));
    ASSERT_TRUE(ctx().wait_idle());
    start(d, 1);
    ASSERT_TRUE(ctx().wait_idle());  // lavapipe takes longer than 0.2 s: poll once the frame completed
    finish(d, 1);
    EXPECT_TRUE(d.last_error().empty());
}

// The atrous cycle on the GPU gives the CPU atrous's image (the same filter in fp32, rounded to
// the fp16 denoised image: gpu_atrous_test.cpp gives the tolerance), at two sizes, with the stage
// named, memory reported and GPU timings.
TEST_F(GpuDenoiserTest, AtrousCycleMatchesTheCpuAtrous) {
    DenoiserOptions options = gpu_options();
    options.backend.name = "atrous";
    options.backend.weights.clear();
    Denoiser& d = make(options);
    start(d, 1);
    EXPECT_EQ(d.device(), "gpu");
    EXPECT_NE(d.gpu_detail().find("atrous-gpu"), std::string::npos) << d.gpu_detail();
    EXPECT_GT(d.memory_bytes(), 0u);
    EXPECT_EQ(d.staging_allocation_count(), 0u);
    finish(d, 1);
    base::HostImage gpu = read_denoised();
    base::HostImage cpu = cpu_atrous_reference();
    const double mean = mean_rel_error(gpu, cpu), worst = max_rel_error(gpu, cpu);
    std::printf("GPU engine vs CPU atrous %ux%u: mean relErr %.3g, max %.3g, filter %.2f ms GPU\n", w_, h_, mean, worst,
                d.last_timings().filter_ms);
    EXPECT_LE(mean, 3e-4);
    EXPECT_LE(worst, 2e-3);
    EXPECT_GT(mean_rel_error(beauty_host_, cpu), 0.01);  // the filter changed the image
    EXPECT_EQ(gpu.at(0, 0, 3), 1.0f);
    if (ctx().info().features.timestamps) {
        EXPECT_GT(d.last_timings().filter_ms, 0.0);
    }
    EXPECT_TRUE(d.last_error().empty());

    ASSERT_TRUE(ctx().wait_idle());
    d.on_resize(67, 45);
    ASSERT_NO_FATAL_FAILURE(make_images(67, 45));
    start(d, 2);
    finish(d, 2);
    gpu = read_denoised();
    cpu = cpu_atrous_reference();
    ASSERT_EQ(gpu.width, 67u);
    EXPECT_LE(mean_rel_error(gpu, cpu), 3e-4);
    EXPECT_LE(max_rel_error(gpu, cpu), 2e-3);
    // The noisy-aux variant differs: the comparison can tell guides trusted differently apart.
    EXPECT_GT(mean_rel_error(gpu, cpu_atrous_reference(false)), 1e-3);
}

// The project's stage factory: unet and atrous have GPU stages, oidn none (kUnsupported, which
// "auto" takes as "run it on the CPU").
TEST_F(GpuDenoiserTest, StageFactoryCoversUnetAndAtrous) {
    DenoiseBackendOptions options;
    options.name = "atrous";
    auto atrous = create_gpu_denoise_stage(ctx(), options, true);
    ASSERT_TRUE(atrous) << atrous.error().message;
    EXPECT_EQ((*atrous)->name(), "atrous-gpu");
    options.quality = "fast";
    auto fast = create_gpu_denoise_stage(ctx(), options, true);
    ASSERT_TRUE(fast) << fast.error().message;
    EXPECT_EQ(static_cast<const GpuAtrousStage&>(**fast).atrous().settings().iterations, 4u);
    options.quality = "bogus";
    auto bad = create_gpu_denoise_stage(ctx(), options, true);
    ASSERT_FALSE(bad);
    EXPECT_EQ(bad.error().code, ErrorCode::kInvalidArgument);
    options.name = "oidn";
    options.quality = "high";
    auto oidn = create_gpu_denoise_stage(ctx(), options, true);
    ASSERT_FALSE(oidn);
    EXPECT_EQ(oidn.error().code, ErrorCode::kUnsupported);
}

// "gpu" for a backend without a GPU stage is an error; "auto" on this CPU device (lavapipe) runs
// on the CPU, even for a backend with a GPU stage; switching backends mid-job cancels it.
TEST_F(GpuDenoiserTest, DeviceSelectionAndBackendSwitch) {
    DenoiserOptions options = gpu_options();
    options.backend.name = "oidn";
    Denoiser& d = make(options);
    EXPECT_FALSE(*d.request_denoise(1, 4, w_, h_));  // creation starts on a helper thread
    const auto deadline = Clock::now() + std::chrono::seconds(30);
    while (d.error_count() == 0 && Clock::now() < deadline) {
        EXPECT_FALSE(*d.request_denoise(1, 4, w_, h_));
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    EXPECT_NE(d.last_error().find("no GPU stage for the 'oidn' denoiser"), std::string::npos) << d.last_error();

    DenoiseBackendOptions autosel = options.backend;
    autosel.name = "atrous";
    autosel.device = "auto";
    d.set_backend(autosel);
    ASSERT_TRUE(*d.request_denoise(1, 4, w_, h_));
    EXPECT_EQ(d.device(), "cpu");
    d.abort();

    DenoiseBackendOptions gpu = gpu_options().backend;
    d.set_backend(gpu);
    start(d, 1);
    d.set_backend(autosel);  // cancels the GPU job
    EXPECT_EQ(d.state(), DenoiseState::kIdle);
    EXPECT_EQ(d.device(), "");

    DenoiserOptions bad = gpu_options();
    bad.backend.device = "npu";
    auto refused = Denoiser::create(ctx(), bad);
    ASSERT_FALSE(refused);
    EXPECT_NE(refused.error().message.find("expected cpu, gpu or auto"), std::string::npos);
}

// Weights that cannot be found: the GPU stage's creation error is reported once per attempt.
TEST_F(GpuDenoiserTest, MissingWeightsAreReported) {
    DenoiserOptions options = gpu_options();
    options.backend.weights = (test::output_dir() / "no_such_weights.tza").string();
    Denoiser& d = make(options);
    const auto deadline = Clock::now() + std::chrono::seconds(30);
    while (d.error_count() == 0 && Clock::now() < deadline) {
        EXPECT_FALSE(*d.request_denoise(1, 4, w_, h_));
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    EXPECT_EQ(d.error_count(), 1u);
    EXPECT_NE(d.last_error().find("cannot create the GPU denoiser 'unet'"), std::string::npos) << d.last_error();
    EXPECT_EQ(d.state(), DenoiseState::kIdle);
}

}  // namespace
}  // namespace himalaya::denoise

namespace himalaya::denoise {
namespace {

// A host that records into its own command buffers (the command-buffer overloads, no render graph
// of its own): the images in the layouts the header comment names, its barriers before; the GPU
// stage's passes and the result copy go into those command buffers.
TEST_F(GpuDenoiserTest, HostCommandBuffers) {
    Denoiser& d = make(gpu_options());
    ASSERT_TRUE(request(d, 1));
    // The host's barriers: a graph of the fixture stands in for them (inputs -> TRANSFER_SRC).
    frame([&](graph::RenderGraph& graph, const Ids& ids, std::vector<VkSemaphoreSubmitInfo>& signals) {
        graph.add_pass("host: inputs to transfer source")
            .use(ids.beauty, graph::Use::kTransferSrc)
            .use(ids.albedo, graph::Use::kTransferSrc)
            .use(ids.normal, graph::Use::kTransferSrc)
            .execute([&](VkCommandBuffer cmd) {
                ASSERT_TRUE(d.record_readback(cmd, beauty_.handle(), albedo_.handle(), normal_.handle()));
                auto signal = d.launch_processing();
                ASSERT_TRUE(signal) << signal.error().message;
                signals.push_back(signal->submit_info());
            });
    });
    ASSERT_TRUE(ctx().wait_idle());
    ASSERT_TRUE(d.poll_upload_ready(1)) << d.last_error();
    frame([&](graph::RenderGraph& graph, const Ids& ids, std::vector<VkSemaphoreSubmitInfo>&) {
        graph.add_pass("host: denoised to transfer destination")
            .use(ids.denoised, graph::Use::kTransferDst)
            .execute([&](VkCommandBuffer cmd) { ASSERT_TRUE(d.record_upload(cmd, denoised_.handle())); });
    });
    ASSERT_TRUE(d.complete_upload());
    EXPECT_LE(mean_rel_error(read_denoised(), cpu_reference()), 0.003);
    EXPECT_TRUE(d.last_error().empty());
}

}  // namespace
}  // namespace himalaya::denoise

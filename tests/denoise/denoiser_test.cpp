// The asynchronous Denoiser on lavapipe, driven through the frame protocol of denoiser.h with a
// FrameRing and a RenderGraph: every state transition, the result actually uploaded, the races
// (generation change, abort, resize, destroy, disable mid-flight), staleness, errors and backoff.
// Races are made deterministic with an injected backend (DenoiserOptions::backend_factory) that
// blocks until released or cancelled, and with frames whose submission waits on a host-signalled
// "gate" semaphore, so the GPU work cannot finish before the test says so.
#include <himalaya/base/host_image.h>
#include <himalaya/denoise/backends.h>
#include <himalaya/denoise/denoiser.h>
#include <himalaya/graph/gpu_transfer.h>
#include <himalaya/rhi/commands.h>
#include <himalaya/rhi/image.h>

#include "support/gpu_fixture.h"

#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

using namespace himalaya;
using base::HostImage;
using denoise::DenoiseState;
using himalaya::ErrorCode;

namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point start) {
    return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

// Polls `done` every millisecond for up to `timeout_s` (generous: TSan builds are slow).
bool wait_until(const std::function<bool()>& done, double timeout_s = 20.0) {
    const Clock::time_point start = Clock::now();
    while (!done()) {
        if (ms_since(start) > timeout_s * 1000.0) return false;
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    return true;
}

// Test images: values exactly representable in binary16, different per pixel and channel.
float beauty_value(uint32_t x, uint32_t y, uint32_t c) {
    return c == 0 ? float(x + 1) / 64.0f : c == 1 ? float(y + 1) / 64.0f : 0.25f + float((x + y) % 4) / 8.0f;
}
float albedo_value(uint32_t x, uint32_t y, uint32_t c) {
    return c == 0 ? float(x % 8) / 8.0f : c == 1 ? float(y % 8) / 8.0f : 0.5f;
}
float normal_value(uint32_t x, uint32_t y, uint32_t c) {
    return c == 0 ? ((x + y) % 2 ? 0.5f : -0.5f) : c == 1 ? 0.25f : 0.75f;
}

// What the tests and their injected backends share. Outlives the Denoiser and its worker.
struct Probe {
    std::mutex mutex;
    std::condition_variable released_cv;
    bool released = false;             // a blocking job returns (or finishes) once set
    std::vector<std::string> created;  // names the factory was asked for

    std::atomic<bool> block{false};             // wait for `released` (or cancel) before filtering
    std::atomic<bool> linger_on_cancel{false};  // after seeing cancel, still wait for `released`
    std::atomic<bool> fail{false};              // return an error instead of filtering
    std::atomic<bool> factory_fails{false};
    std::atomic<bool> throws{false};  // throw from denoise() (a backend breaking its contract)
    float scale = 2.0f;               // output = scale * color

    std::atomic<int> calls{0}, started{0}, cancelled{0}, completed{0}, alive{0}, aux_mismatches{0};

    void release() {
        {
            const std::lock_guard lock(mutex);
            released = true;
        }
        released_cv.notify_all();
    }
    // Waits for `released`; false when cancelled first (polled every millisecond).
    bool wait_released(const denoise::DenoiseControl& control, bool honour_cancel) {
        std::unique_lock lock(mutex);
        while (!released) {
            if (honour_cancel && control.cancelled()) return false;
            released_cv.wait_for(lock, std::chrono::milliseconds(1));
        }
        return true;
    }
};

class ProbeBackend final : public denoise::DenoiseBackend {
public:
    explicit ProbeBackend(std::shared_ptr<Probe> probe) : probe_(std::move(probe)) { ++probe_->alive; }
    ~ProbeBackend() override { --probe_->alive; }
    ProbeBackend(const ProbeBackend&) = delete;
    ProbeBackend& operator=(const ProbeBackend&) = delete;

    [[nodiscard]] std::string_view name() const override { return "probe"; }

    [[nodiscard]] Status denoise(const denoise::DenoiseRequest& request,
                                 const denoise::DenoiseControl& control) override {
        ++probe_->calls;
        HIMALAYA_TRY(denoise::validate_request(request));
        ++probe_->started;
        if (probe_->block && !probe_->wait_released(control, true)) return cancelled();
        if (control.cancelled()) return cancelled();
        if (probe_->fail) return make_error(ErrorCode::kInternal, "probe failure on request");
        if (probe_->throws) throw std::runtime_error("probe throws from denoise");
        int mismatches = 0;
        for (uint32_t y = 0; y < request.color.height; ++y) {
            for (uint32_t x = 0; x < request.color.width; ++x) {
                for (uint32_t c = 0; c < 3; ++c) {
                    if (request.albedo.load(x, y, c) != albedo_value(x, y, c)) ++mismatches;
                    if (request.normal.load(x, y, c) != normal_value(x, y, c)) ++mismatches;
                    request.output.store(x, y, c, probe_->scale * request.color.load(x, y, c));
                }
            }
        }
        probe_->aux_mismatches += mismatches;
        control.report(1.0f);
        ++probe_->completed;
        return {};
    }

private:
    Status cancelled() {
        ++probe_->cancelled;
        if (probe_->linger_on_cancel) probe_->wait_released(denoise::DenoiseControl{}, false);
        return make_error(ErrorCode::kCancelled, "probe cancelled");
    }
    std::shared_ptr<Probe> probe_;
};

struct FrameIds {
    graph::ImageId beauty, albedo, normal, denoised;
};

}  // namespace

class DenoiserTest : public test::GpuTest {
protected:
    static constexpr uint32_t kW = 37;  // odd sizes: rows are not a power of two
    static constexpr uint32_t kH = 23;

    void SetUp() override {
        GpuTest::SetUp();
        if (!ctx_) return;
        probe_ = std::make_shared<Probe>();
        base::HostImage beauty(kW, kH, 4), albedo(kW, kH, 4), normal(kW, kH, 4), sentinel(kW, kH, 4, 7.0f);
        for (uint32_t y = 0; y < kH; ++y) {
            for (uint32_t x = 0; x < kW; ++x) {
                for (uint32_t c = 0; c < 3; ++c) {
                    beauty.at(x, y, c) = beauty_value(x, y, c);
                    albedo.at(x, y, c) = albedo_value(x, y, c);
                    normal.at(x, y, c) = normal_value(x, y, c);
                }
                beauty.at(x, y, 3) = 0.5f;  // the result's alpha must become 1 anyway
                albedo.at(x, y, 3) = normal.at(x, y, 3) = 1.0f;
            }
        }
        const VkImageUsageFlags src = VK_IMAGE_USAGE_TRANSFER_SRC_BIT | VK_IMAGE_USAGE_SAMPLED_BIT;
        ASSERT_TRUE(load(beauty_, beauty_state_, beauty, VK_FORMAT_R32G32B32A32_SFLOAT, src, "beauty"));
        ASSERT_TRUE(load(albedo_, albedo_state_, albedo, VK_FORMAT_R16G16B16A16_SFLOAT, src, "albedo"));
        ASSERT_TRUE(load(normal_, normal_state_, normal, VK_FORMAT_R16G16B16A16_SFLOAT, src, "normal"));
        ASSERT_TRUE(load(denoised_, denoised_state_, sentinel, VK_FORMAT_R16G16B16A16_SFLOAT, src, "denoised"));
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
            denoiser_.reset();  // joins the worker first: no host signal while it waits (see below)
            open_gate();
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

    bool load(rhi::Image& out, graph::ResourceState& state, const base::HostImage& image, VkFormat format,
              VkImageUsageFlags usage, const char* name) {
        auto uploaded = graph::upload_image(ctx(), image, format, usage, state, name);
        if (!uploaded) {
            ADD_FAILURE() << uploaded.error().message;
            return false;
        }
        out = std::move(*uploaded);
        return true;
    }

    static graph::ImportedImage imported(const rhi::Image& image) {
        return graph::ImportedImage{image.handle(), image.view(), image.format(), image.extent()};
    }

    // Options whose backend is a ProbeBackend sharing probe_.
    denoise::DenoiserOptions probe_options() {
        denoise::DenoiserOptions options;
        options.backend.name = "probe";
        options.failure_backoff_s = 0.0;
        options.backend_factory =
            [probe = probe_](
                const denoise::DenoiseBackendOptions& backend) -> Result<std::unique_ptr<denoise::DenoiseBackend>> {
            {
                const std::lock_guard lock(probe->mutex);
                probe->created.push_back(backend.name);
            }
            if (probe->factory_fails) {
                return make_error(ErrorCode::kNotFound, "probe factory refuses '" + backend.name + "'");
            }
            return std::unique_ptr<denoise::DenoiseBackend>(std::make_unique<ProbeBackend>(probe));
        };
        return options;
    }

    denoise::Denoiser& make(const denoise::DenoiserOptions& options) {
        auto denoiser = denoise::Denoiser::create(ctx(), options);
        EXPECT_TRUE(denoiser) << denoiser.error().message;
        denoiser_ = std::move(*denoiser);
        return *denoiser_;
    }

    // One frame: imports the four images, lets `build` add passes and signals, submits. A gated
    // frame waits on the next gate value, so its GPU work cannot start before open_gate().
    using Build = std::function<void(graph::RenderGraph&, const FrameIds&, std::vector<VkSemaphoreSubmitInfo>&)>;
    uint64_t frame(const Build& build, bool gated = false) {
        auto cmd = ring_.begin();
        EXPECT_TRUE(cmd) << cmd.error().message;
        if (!cmd) return 0;
        graph::RenderGraph& graph = *graph_;
        graph.reset();
        FrameIds ids;
        ids.beauty = graph.import_image("beauty", imported(beauty_), beauty_state_);
        ids.albedo = graph.import_image("albedo", imported(albedo_), albedo_state_);
        ids.normal = graph.import_image("normal", imported(normal_), normal_state_);
        ids.denoised = graph.import_image("denoised", imported(denoised_), denoised_state_);
        std::vector<VkSemaphoreSubmitInfo> signals;
        build(graph, ids, signals);
        const Status compiled = graph.compile();
        EXPECT_TRUE(compiled) << compiled.error().message;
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
        EXPECT_TRUE(value) << value.error().message;
        return value ? *value : 0;
    }

    void open_gate() {
        if (gate_.handle() && gate_.value() < gate_target_) {
            const Status s = gate_.signal(gate_target_);
            EXPECT_TRUE(s) << s.error().message;
        }
    }

    // Protocol step 1: request, readback pass, launch, signal in this frame's submit.
    denoise::TimelineSignal start_cycle(denoise::Denoiser& d, uint32_t generation, uint32_t samples = 4,
                                        bool gated = false) {
        auto accepted = d.request_denoise(generation, samples, kW, kH);
        EXPECT_TRUE(accepted && *accepted) << (accepted ? "refused" : accepted.error().message);
        EXPECT_EQ(d.state(), DenoiseState::kReadbackPending);
        denoise::TimelineSignal signal;
        frame(
            [&](graph::RenderGraph& graph, const FrameIds& ids, std::vector<VkSemaphoreSubmitInfo>& signals) {
                EXPECT_TRUE(d.record_readback(graph, ids.beauty, ids.albedo, ids.normal));
                auto launched = d.launch_processing();
                EXPECT_TRUE(launched) << launched.error().message;
                if (launched) signal = *launched;
                EXPECT_NE(signal.semaphore, VK_NULL_HANDLE);
                EXPECT_EQ(d.state(), DenoiseState::kProcessing);
                if (signal.semaphore) signals.push_back(signal.submit_info());
            },
            gated);
        return signal;
    }

    // Protocol step 2 (after poll_upload_ready returned true): upload pass, then complete_upload.
    uint64_t upload_cycle(denoise::Denoiser& d, bool gated = false) {
        const uint64_t value =
            frame([&](graph::RenderGraph& graph, const FrameIds& ids,
                      std::vector<VkSemaphoreSubmitInfo>&) { EXPECT_TRUE(d.record_upload(graph, ids.denoised)); },
                  gated);
        EXPECT_TRUE(d.complete_upload());
        EXPECT_EQ(d.state(), DenoiseState::kIdle);
        return value;
    }

    base::HostImage read_denoised() {
        auto bytes = graph::download_texels(ctx(), imported(denoised_), denoised_state_);
        EXPECT_TRUE(bytes) << bytes.error().message;
        if (!bytes) return {};
        auto image = graph::unpack_texels(bytes->data(), kW, kH, VK_FORMAT_R16G16B16A16_SFLOAT);
        EXPECT_TRUE(image) << image.error().message;
        return image ? std::move(*image) : base::HostImage{};
    }

    bool refused(denoise::Denoiser& d, uint32_t generation = 1) {
        auto accepted = d.request_denoise(generation, 1, kW, kH);
        EXPECT_TRUE(accepted) << accepted.error().message;
        return accepted && !*accepted;
    }

    std::shared_ptr<Probe> probe_;
    std::unique_ptr<denoise::Denoiser> denoiser_;
    rhi::Image beauty_, albedo_, normal_, denoised_;
    graph::ResourceState beauty_state_, albedo_state_, normal_state_, denoised_state_;
    rhi::FrameRing ring_;
    rhi::TimelineSemaphore gate_;
    uint64_t gate_target_ = 0;
    std::unique_ptr<graph::RenderGraph> graph_;
};

// The whole cycle with the weight-free default backend: a constant image (constant guides too)
// comes back unchanged (within binary16 precision) with alpha 1; every state on the way; timings;
// lazy staging.
TEST_F(DenoiserTest, DenoiserAtrousRoundTripOfConstantImage) {
    base::HostImage constant(kW, kH, 4);
    for (uint32_t y = 0; y < kH; ++y) {
        for (uint32_t x = 0; x < kW; ++x) {
            constant.at(x, y, 0) = 0.25f, constant.at(x, y, 1) = 0.5f, constant.at(x, y, 2) = 0.75f;
            constant.at(x, y, 3) = 0.3f;
        }
    }
    base::HostImage grey(kW, kH, 4, 0.5f), up(kW, kH, 4, 0.0f);
    for (uint32_t y = 0; y < kH; ++y) {
        for (uint32_t x = 0; x < kW; ++x) up.at(x, y, 2) = up.at(x, y, 3) = grey.at(x, y, 3) = 1.0f;
    }
    const VkImageUsageFlags usage = VK_IMAGE_USAGE_TRANSFER_SRC_BIT | VK_IMAGE_USAGE_SAMPLED_BIT;
    ASSERT_TRUE(load(beauty_, beauty_state_, constant, VK_FORMAT_R32G32B32A32_SFLOAT, usage, "beauty"));
    ASSERT_TRUE(load(albedo_, albedo_state_, grey, VK_FORMAT_R16G16B16A16_SFLOAT, usage, "albedo"));
    ASSERT_TRUE(load(normal_, normal_state_, up, VK_FORMAT_R16G16B16A16_SFLOAT, usage, "normal"));
    denoise::DenoiserOptions real;
    real.backend_factory = denoise::create_denoise_backend;
    denoise::Denoiser& d = make(real);
    EXPECT_EQ(d.state(), DenoiseState::kIdle);
    EXPECT_EQ(d.memory_bytes(), 0u);  // nothing allocated before the first request

    const denoise::TimelineSignal signal = start_cycle(d, 3, 9);
    EXPECT_EQ(signal.value, 1u);
    EXPECT_EQ(d.memory_bytes(), uint64_t(kW) * kH * 32);
    EXPECT_EQ(d.staging_allocation_count(), 1u);
    EXPECT_EQ(d.requested_generation(), 3u);
    EXPECT_EQ(d.requested_sample_count(), 9u);
    ASSERT_TRUE(wait_until([&] { return d.state() == DenoiseState::kUploadPending; }));
    EXPECT_TRUE(refused(d, 3));  // not idle
    ASSERT_TRUE(d.poll_upload_ready(3));
    EXPECT_EQ(d.state(), DenoiseState::kUploadPending);  // stays until complete_upload
    EXPECT_TRUE(d.poll_upload_ready(3));
    const uint64_t upload = upload_cycle(d);
    ASSERT_TRUE(ctx().wait(upload));

    const base::HostImage out = read_denoised();
    ASSERT_EQ(out.width, kW);
    for (uint32_t y = 0; y < kH; ++y) {
        for (uint32_t x = 0; x < kW; ++x) {
            for (uint32_t c = 0; c < 3; ++c) EXPECT_NEAR(out.at(x, y, c), constant.at(x, y, c), 1e-3f) << x << "," << y;
            EXPECT_EQ(out.at(x, y, 3), 1.0f);
        }
    }
    const denoise::DenoiseTimings t = d.last_timings();
    EXPECT_EQ(t.width, kW);
    EXPECT_EQ(t.height, kH);
    EXPECT_EQ(t.sample_count, 9u);
    EXPECT_GT(t.filter_ms, 0.0);
    EXPECT_GE(t.readback_wait_ms, 0.0);
    EXPECT_GE(t.upload_ms, 0.0);
    EXPECT_GE(t.total_ms + 1e-6, t.readback_wait_ms + t.filter_ms + t.upload_ms);
    EXPECT_EQ(d.progress(), 1.0f);
    EXPECT_EQ(d.error_count(), 0u);
    EXPECT_EQ(d.last_error(), "");

    // A second cycle reuses the staging and the timeline counts up.
    EXPECT_EQ(start_cycle(d, 3, 12).value, 2u);
    EXPECT_EQ(d.staging_allocation_count(), 1u);
    ASSERT_TRUE(wait_until([&] { return d.state() == DenoiseState::kUploadPending; }));
    ASSERT_TRUE(d.poll_upload_ready(3));
    upload_cycle(d);
    EXPECT_EQ(d.last_timings().sample_count, 12u);
}

// The backend sees exactly the three images read back (strides, formats) and what it writes is
// what the denoised image receives, pixel by pixel (checks the in-place RGBA32F -> RGBA16F step).
TEST_F(DenoiserTest, DenoiserUploadsExactlyTheBackendOutput) {
    denoise::Denoiser& d = make(probe_options());
    start_cycle(d, 1);
    ASSERT_TRUE(wait_until([&] { return d.state() == DenoiseState::kUploadPending; }));
    ASSERT_TRUE(d.poll_upload_ready(1));
    ASSERT_TRUE(ctx().wait(upload_cycle(d)));
    EXPECT_EQ(probe_->calls, 1);
    EXPECT_EQ(probe_->aux_mismatches, 0);
    const base::HostImage out = read_denoised();
    ASSERT_EQ(out.width, kW);
    int wrong = 0;
    for (uint32_t y = 0; y < kH; ++y) {
        for (uint32_t x = 0; x < kW; ++x) {
            for (uint32_t c = 0; c < 3; ++c) wrong += out.at(x, y, c) != 2.0f * beauty_value(x, y, c);
            wrong += out.at(x, y, 3) != 1.0f;
        }
    }
    EXPECT_EQ(wrong, 0);
    const std::lock_guard lock(probe_->mutex);
    EXPECT_EQ(probe_->created, std::vector<std::string>{"probe"});  // created once, lazily
}

// Calls made in the wrong state change nothing (and never hang or crash).
TEST_F(DenoiserTest, DenoiserIgnoresCallsInTheWrongState) {
    denoise::Denoiser& d = make(probe_options());
    EXPECT_EQ(d.launch_processing().error().code, ErrorCode::kInvalidOperation);
    EXPECT_FALSE(d.poll_upload_ready(0));
    EXPECT_EQ(d.complete_upload().error().code, ErrorCode::kInvalidOperation);
    frame([&](graph::RenderGraph& graph, const FrameIds& ids, std::vector<VkSemaphoreSubmitInfo>&) {
        const size_t passes = graph.pass_count();
        EXPECT_EQ(d.record_readback(graph, ids.beauty, ids.albedo, ids.normal).error().code,
                  ErrorCode::kInvalidOperation);
        EXPECT_EQ(d.record_upload(graph, ids.denoised).error().code, ErrorCode::kInvalidOperation);
        EXPECT_EQ(graph.pass_count(), passes);
    });
    EXPECT_EQ(d.state(), DenoiseState::kIdle);
    EXPECT_FALSE(d.request_denoise(1, 1, 0, kH).has_value());  // empty extent: an error

    // Launch without a recorded readback is refused; the cycle waits for its readback (abort ends it).
    ASSERT_TRUE(*d.request_denoise(1, 1, kW, kH));
    EXPECT_EQ(d.launch_processing().error().code, ErrorCode::kInvalidOperation);
    EXPECT_EQ(d.state(), DenoiseState::kReadbackPending);
    d.abort();
    EXPECT_EQ(d.state(), DenoiseState::kIdle);

    // Readback images of the wrong size: reported, cycle dropped, no pass.
    ASSERT_TRUE(*d.request_denoise(1, 1, kW + 1, kH));
    frame([&](graph::RenderGraph& graph, const FrameIds& ids, std::vector<VkSemaphoreSubmitInfo>&) {
        const size_t passes = graph.pass_count();
        EXPECT_EQ(d.record_readback(graph, ids.beauty, ids.albedo, ids.normal).error().code,
                  ErrorCode::kInvalidArgument);
        EXPECT_EQ(graph.pass_count(), passes);
    });
    EXPECT_EQ(d.state(), DenoiseState::kIdle);
    EXPECT_EQ(d.error_count(), 1u);
    EXPECT_NE(d.last_error().find("38x23"), std::string::npos) << d.last_error();

    // A ready result that was not polled cannot be uploaded.
    start_cycle(d, 2);
    ASSERT_TRUE(wait_until([&] { return d.state() == DenoiseState::kUploadPending; }));
    frame([&](graph::RenderGraph& graph, const FrameIds& ids, std::vector<VkSemaphoreSubmitInfo>&) {
        const size_t passes = graph.pass_count();
        EXPECT_EQ(d.record_upload(graph, ids.denoised).error().code, ErrorCode::kInvalidOperation);
        EXPECT_EQ(graph.pass_count(), passes);
    });
    EXPECT_EQ(d.complete_upload().error().code, ErrorCode::kInvalidOperation);  // nothing recorded
    EXPECT_EQ(d.state(), DenoiseState::kUploadPending);
    EXPECT_TRUE(d.poll_upload_ready(2));
    upload_cycle(d);
}

// The staging may be reused only once the upload frame has completed on the Context timeline.
TEST_F(DenoiserTest, DenoiserRefusesRequestsUntilTheUploadFrameCompletes) {
    denoise::Denoiser& d = make(probe_options());
    start_cycle(d, 1);
    ASSERT_TRUE(wait_until([&] { return d.state() == DenoiseState::kUploadPending; }));
    ASSERT_TRUE(d.poll_upload_ready(1));
    const uint64_t upload = upload_cycle(d, /*gated=*/true);
    EXPECT_EQ(d.state(), DenoiseState::kIdle);
    EXPECT_LT(ctx().completed_value(), upload);
    EXPECT_TRUE(refused(d));
    EXPECT_TRUE(refused(d));
    open_gate();
    ASSERT_TRUE(ctx().wait(upload));
    auto accepted = d.request_denoise(1, 1, kW, kH);
    ASSERT_TRUE(accepted);
    EXPECT_TRUE(*accepted);
}

// A generation change while the backend runs cancels it at once; its result is never uploaded.
TEST_F(DenoiserTest, DenoiserGenerationChangeMidFlightCancelsTheWork) {
    probe_->block = true;
    denoise::Denoiser& d = make(probe_options());
    start_cycle(d, 1);
    ASSERT_TRUE(wait_until([&] { return probe_->started == 1; }));
    d.cancel_stale(1);  // same generation: nothing happens
    EXPECT_EQ(d.state(), DenoiseState::kProcessing);
    d.cancel_stale(2);
    EXPECT_EQ(d.state(), DenoiseState::kIdle);
    ASSERT_TRUE(wait_until([&] { return !d.worker_running(); }));
    EXPECT_EQ(probe_->cancelled, 1);
    EXPECT_EQ(probe_->completed, 0);
    EXPECT_FALSE(d.poll_upload_ready(2));
    EXPECT_EQ(d.error_count(), 0u);  // a cancellation is not an error

    // poll_upload_ready with a new generation cancels a running job too.
    start_cycle(d, 2);
    ASSERT_TRUE(wait_until([&] { return probe_->started == 2; }));
    EXPECT_FALSE(d.poll_upload_ready(3));
    EXPECT_EQ(d.state(), DenoiseState::kIdle);
    ASSERT_TRUE(wait_until([&] { return !d.worker_running(); }));
    EXPECT_EQ(probe_->cancelled, 2);
    EXPECT_EQ(probe_->completed, 0);
    EXPECT_EQ(d.error_count(), 0u);
}

// A finished result of an old generation is discarded at the poll: never uploaded.
TEST_F(DenoiserTest, DenoiserDiscardsAStaleResult) {
    denoise::Denoiser& d = make(probe_options());
    start_cycle(d, 1);
    ASSERT_TRUE(wait_until([&] { return d.state() == DenoiseState::kUploadPending; }));
    EXPECT_FALSE(d.poll_upload_ready(2));
    EXPECT_EQ(d.state(), DenoiseState::kIdle);
    frame([&](graph::RenderGraph& graph, const FrameIds& ids, std::vector<VkSemaphoreSubmitInfo>&) {
        const size_t passes = graph.pass_count();
        EXPECT_EQ(d.record_upload(graph, ids.denoised).error().code,
                  ErrorCode::kInvalidOperation);  // the result is gone
        EXPECT_EQ(graph.pass_count(), passes);
    });
    ASSERT_TRUE(ctx().wait_idle());
    const base::HostImage out = read_denoised();
    ASSERT_EQ(out.width, kW);
    EXPECT_EQ(out.at(0, 0, 0), 7.0f);  // still the sentinel
    EXPECT_EQ(out.at(kW - 1, kH - 1, 2), 7.0f);
    EXPECT_EQ(probe_->completed, 1);
}

// Cancelling after the upload was recorded (before complete_upload): the staging stays reserved
// until the submission holding that upload has completed. abort() in UploadPending goes to Idle.
TEST_F(DenoiserTest, DenoiserCancelAfterRecordedUploadKeepsTheStagingReserved) {
    denoise::Denoiser& d = make(probe_options());
    start_cycle(d, 1);
    ASSERT_TRUE(wait_until([&] { return d.state() == DenoiseState::kUploadPending; }));
    ASSERT_TRUE(d.poll_upload_ready(1));
    const uint64_t upload = frame(
        [&](graph::RenderGraph& graph, const FrameIds& ids, std::vector<VkSemaphoreSubmitInfo>&) {
            EXPECT_TRUE(d.record_upload(graph, ids.denoised));
            d.abort();  // e.g. a scene switch between recording and submitting
            EXPECT_EQ(d.state(), DenoiseState::kIdle);
        },
        /*gated=*/true);
    EXPECT_EQ(d.complete_upload().error().code, ErrorCode::kInvalidOperation);  // too late
    EXPECT_LT(ctx().completed_value(), upload);
    EXPECT_TRUE(refused(d));
    open_gate();
    ASSERT_TRUE(ctx().wait(upload));
    start_cycle(d, 2);
    ASSERT_TRUE(wait_until([&] { return d.state() == DenoiseState::kUploadPending; }));
    d.abort();
    EXPECT_EQ(d.state(), DenoiseState::kIdle);
    EXPECT_FALSE(d.poll_upload_ready(2));
    EXPECT_TRUE(*d.request_denoise(3, 1, kW, kH));  // nothing was recorded: free at once
}

// abort() never waits, even for a backend slow to notice; new work waits until the old worker ends.
TEST_F(DenoiserTest, DenoiserAbortWhileProcessingReturnsAtOnce) {
    probe_->block = true;
    probe_->linger_on_cancel = true;
    denoise::Denoiser& d = make(probe_options());
    start_cycle(d, 1);
    ASSERT_TRUE(wait_until([&] { return probe_->started == 1; }));
    const Clock::time_point start = Clock::now();
    d.abort();
    EXPECT_LT(ms_since(start), 100.0);
    EXPECT_EQ(d.state(), DenoiseState::kIdle);
    ASSERT_TRUE(wait_until([&] { return probe_->cancelled == 1; }));
    EXPECT_TRUE(d.worker_running());  // the backend lingers until released
    EXPECT_TRUE(refused(d));
    probe_->release();
    ASSERT_TRUE(wait_until([&] { return !d.worker_running(); }));
    EXPECT_EQ(d.error_count(), 0u);
    start_cycle(d, 1);  // released: the next job runs to completion
    ASSERT_TRUE(wait_until([&] { return d.state() == DenoiseState::kUploadPending; }));
    EXPECT_TRUE(d.poll_upload_ready(1));
    upload_cycle(d);
    EXPECT_EQ(probe_->completed, 1);
}

// on_resize cancels only on a real extent change; staging is reallocated only then (on request).
TEST_F(DenoiserTest, DenoiserResizeCancelsAndReallocatesOnlyOnRealChange) {
    probe_->block = true;
    denoise::Denoiser& d = make(probe_options());
    start_cycle(d, 1);
    ASSERT_TRUE(wait_until([&] { return probe_->started == 1; }));
    d.on_resize(kW, kH);  // e.g. a present-mode change: same extent
    EXPECT_EQ(d.state(), DenoiseState::kProcessing);
    d.on_resize(2 * kW, kH);
    EXPECT_EQ(d.state(), DenoiseState::kIdle);
    ASSERT_TRUE(wait_until([&] { return !d.worker_running(); }));
    EXPECT_EQ(probe_->cancelled, 1);
    EXPECT_EQ(d.memory_bytes(), uint64_t(kW) * kH * 32);  // released on the next request, not here
    EXPECT_EQ(d.staging_allocation_count(), 1u);

    ASSERT_TRUE(*d.request_denoise(2, 1, 2 * kW, kH));
    EXPECT_EQ(d.staging_allocation_count(), 2u);
    EXPECT_EQ(d.memory_bytes(), uint64_t(2 * kW) * kH * 32);
    d.abort();
    ASSERT_TRUE(*d.request_denoise(3, 1, 2 * kW, kH));
    EXPECT_EQ(d.staging_allocation_count(), 2u);
    d.abort();
    d.on_resize(kW, kH);
    start_cycle(d, 4);  // back at the first extent: a third allocation, and the cycle works
    EXPECT_EQ(d.staging_allocation_count(), 3u);
    probe_->release();
    ASSERT_TRUE(wait_until([&] { return d.state() == DenoiseState::kUploadPending; }));
    EXPECT_TRUE(d.poll_upload_ready(4));
    upload_cycle(d);
}

// destroy() while a backend runs returns promptly, joins the worker and frees everything.
TEST_F(DenoiserTest, DenoiserDestroyWhileProcessingDoesNotHangOrLeak) {
    probe_->block = true;
    {
        denoise::Denoiser& d = make(probe_options());
        start_cycle(d, 1);
        ASSERT_TRUE(wait_until([&] { return probe_->started == 1; }));
        EXPECT_EQ(probe_->alive, 1);
        const Clock::time_point start = Clock::now();
        d.destroy();
        EXPECT_LT(ms_since(start), 500.0);
        EXPECT_EQ(probe_->alive, 0);  // the backend is gone, so the worker let go of it
        EXPECT_EQ(probe_->cancelled, 1);
        EXPECT_EQ(d.state(), DenoiseState::kIdle);
        EXPECT_EQ(d.memory_bytes(), 0u);
        EXPECT_FALSE(d.worker_running());
        d.destroy();  // idempotent
        EXPECT_FALSE(d.request_denoise(1, 1, kW, kH).has_value());
    }
    // The destructor does the same.
    denoise::Denoiser& d = make(probe_options());
    start_cycle(d, 1);
    ASSERT_TRUE(wait_until([&] { return probe_->started == 2; }));
    const Clock::time_point start = Clock::now();
    denoiser_.reset();
    EXPECT_LT(ms_since(start), 500.0);
    EXPECT_EQ(probe_->alive, 0);
}

// The worker waits in short slices: destroy() returns even if the readback frame never runs.
TEST_F(DenoiserTest, DenoiserDestroyWhileWaitingOnASemaphoreNeverSignalled) {
    denoise::Denoiser& d = make(probe_options());
    ASSERT_TRUE(*d.request_denoise(1, 1, kW, kH));
    graph::RenderGraph graph(&ctx());  // recorded but never submitted
    const graph::ImageId b = graph.import_image("beauty", imported(beauty_), beauty_state_);
    const graph::ImageId a = graph.import_image("albedo", imported(albedo_), albedo_state_);
    const graph::ImageId n = graph.import_image("normal", imported(normal_), normal_state_);
    EXPECT_TRUE(d.record_readback(graph, b, a, n));
    EXPECT_TRUE(d.launch_processing());
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
    EXPECT_EQ(d.state(), DenoiseState::kProcessing);
    EXPECT_TRUE(d.worker_running());
    const Clock::time_point start = Clock::now();
    d.destroy();
    EXPECT_LT(ms_since(start), 500.0);
    EXPECT_EQ(probe_->calls, 0);
}

// Denoising switched off while the GPU readback is still pending (= abort): the worker leaves its
// semaphore wait without the GPU ever finishing, and the backend never runs.
TEST_F(DenoiserTest, DenoiserDisabledDuringTheReadbackWait) {
    denoise::Denoiser& d = make(probe_options());
    start_cycle(d, 1, 4, /*gated=*/true);
    EXPECT_EQ(d.state(), DenoiseState::kProcessing);
    d.abort();
    EXPECT_EQ(d.state(), DenoiseState::kIdle);
    ASSERT_TRUE(wait_until([&] { return !d.worker_running(); }));  // the GPU is still blocked here
    EXPECT_EQ(probe_->calls, 0);
    open_gate();
    ASSERT_TRUE(ctx().wait_idle());
    EXPECT_FALSE(d.poll_upload_ready(1));
    EXPECT_EQ(d.state(), DenoiseState::kIdle);
    EXPECT_EQ(d.error_count(), 0u);
}

// A failing backend: the error is reported once at the next poll, requests are refused while
// backing off, the backoff doubles per consecutive failure and resets on success.
TEST_F(DenoiserTest, DenoiserBackendErrorIsReportedOnceAndBacksOff) {
    probe_->fail = true;
    denoise::DenoiserOptions options = probe_options();
    options.failure_backoff_s = 0.25;
    denoise::Denoiser& d = make(options);
    start_cycle(d, 1);
    ASSERT_TRUE(wait_until([&] { return !d.worker_running(); }));
    EXPECT_EQ(d.state(), DenoiseState::kIdle);
    EXPECT_EQ(d.error_count(), 0u);  // not yet reported: that happens at the next poll
    EXPECT_FALSE(d.poll_upload_ready(1));
    EXPECT_EQ(d.error_count(), 1u);
    EXPECT_NE(d.last_error().find("probe failure"), std::string::npos) << d.last_error();
    EXPECT_FALSE(d.poll_upload_ready(1));
    EXPECT_EQ(d.error_count(), 1u);  // once
    EXPECT_DOUBLE_EQ(d.backoff_s(), 0.25);
    EXPECT_TRUE(refused(d));

    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    start_cycle(d, 1);
    ASSERT_TRUE(wait_until([&] { return !d.worker_running(); }));
    EXPECT_FALSE(d.poll_upload_ready(1));
    EXPECT_EQ(d.error_count(), 2u);
    EXPECT_DOUBLE_EQ(d.backoff_s(), 0.5);
    EXPECT_TRUE(refused(d));

    probe_->fail = false;
    std::this_thread::sleep_for(std::chrono::milliseconds(550));
    start_cycle(d, 1);
    ASSERT_TRUE(wait_until([&] { return d.state() == DenoiseState::kUploadPending; }));
    EXPECT_TRUE(d.poll_upload_ready(1));
    EXPECT_EQ(d.backoff_s(), 0.0);
    EXPECT_EQ(d.last_error(), "");
    EXPECT_EQ(d.error_count(), 2u);
    upload_cycle(d);
}

// Backend creation happens on the worker; failing to create one is a worker error. set_backend
// cancels the job in flight, resets the backoff, and the next job uses the new backend.
TEST_F(DenoiserTest, DenoiserBackendCreationFailureAndSetBackend) {
    {
        denoise::DenoiserOptions options;
        options.backend_factory = denoise::create_denoise_backend;
        options.backend.name = "no-such-denoiser";
        denoise::Denoiser& d = make(options);
        start_cycle(d, 1);
        ASSERT_TRUE(wait_until([&] { return !d.worker_running(); }));
        EXPECT_FALSE(d.poll_upload_ready(1));
        EXPECT_EQ(d.error_count(), 1u);
        EXPECT_NE(d.last_error().find("unknown denoiser"), std::string::npos) << d.last_error();
        EXPECT_TRUE(refused(d));  // default backoff: 1 s
        EXPECT_DOUBLE_EQ(d.backoff_s(), 1.0);
    }
    probe_->factory_fails = true;
    denoise::DenoiserOptions options = probe_options();
    options.failure_backoff_s = 5.0;
    denoise::Denoiser& d = make(options);
    start_cycle(d, 1);
    ASSERT_TRUE(wait_until([&] { return !d.worker_running(); }));
    EXPECT_FALSE(d.poll_upload_ready(1));
    EXPECT_EQ(d.error_count(), 1u);
    EXPECT_NE(d.last_error().find("probe factory refuses"), std::string::npos) << d.last_error();
    EXPECT_TRUE(refused(d));

    probe_->factory_fails = false;
    probe_->block = true;
    denoise::DenoiseBackendOptions other;
    other.name = "probe-b";
    d.set_backend(other);  // resets the backoff
    EXPECT_EQ(d.backoff_s(), 0.0);
    EXPECT_EQ(d.options().backend.name, "probe-b");
    start_cycle(d, 1);
    ASSERT_TRUE(wait_until([&] { return probe_->started == 1; }));
    denoise::DenoiseBackendOptions third;
    third.name = "probe-c";
    d.set_backend(third);  // cancels the running job
    EXPECT_EQ(d.state(), DenoiseState::kIdle);
    ASSERT_TRUE(wait_until([&] { return !d.worker_running(); }));
    EXPECT_EQ(probe_->cancelled, 1);
    probe_->release();
    start_cycle(d, 1);
    ASSERT_TRUE(wait_until([&] { return d.state() == DenoiseState::kUploadPending; }));
    EXPECT_TRUE(d.poll_upload_ready(1));
    upload_cycle(d);
    EXPECT_EQ(d.error_count(), 1u);
    const std::lock_guard lock(probe_->mutex);
    EXPECT_EQ(probe_->created, (std::vector<std::string>{"probe", "probe-b", "probe-c"}));
}

// ---- Faults injected through DenoiserOptions::faults and hostile backends ----------------------

// Staging allocation failure: reported like a worker error (once, with backoff) and the request
// is refused, so the caller's frame goes on without denoising; nothing is allocated.
TEST_F(DenoiserTest, DenoiserStagingAllocationFailureIsReportedAndRefused) {
    denoise::DenoiserOptions options = probe_options();
    options.faults.fail_staging_allocation = true;
    options.failure_backoff_s = 0.5;
    denoise::Denoiser& d = make(options);
    auto accepted = d.request_denoise(1, 1, kW, kH);
    ASSERT_TRUE(accepted) << accepted.error().message;  // not a frame error
    EXPECT_FALSE(*accepted);
    EXPECT_EQ(d.state(), DenoiseState::kIdle);
    EXPECT_EQ(d.error_count(), 1u);
    EXPECT_NE(d.last_error().find("staging memory"), std::string::npos) << d.last_error();
    EXPECT_EQ(d.memory_bytes(), 0u);
    EXPECT_DOUBLE_EQ(d.backoff_s(), 0.5);
    EXPECT_TRUE(refused(d));  // backing off: no second report
    EXPECT_EQ(d.error_count(), 1u);
    EXPECT_EQ(probe_->calls, 0);
    EXPECT_FALSE(d.poll_upload_ready(1));
}

// A backend that throws (breaking the never-throws contract) is an error, not a crash; the next
// job with a well-behaved backend works.
TEST_F(DenoiserTest, DenoiserBackendThatThrowsIsReportedAndTheNextJobWorks) {
    probe_->throws = true;
    denoise::Denoiser& d = make(probe_options());
    start_cycle(d, 1);
    ASSERT_TRUE(wait_until([&] { return !d.worker_running(); }));
    EXPECT_EQ(d.state(), DenoiseState::kIdle);
    EXPECT_FALSE(d.poll_upload_ready(1));
    EXPECT_EQ(d.error_count(), 1u);
    EXPECT_NE(d.last_error().find("probe throws from denoise"), std::string::npos) << d.last_error();
    probe_->throws = false;
    start_cycle(d, 1);
    ASSERT_TRUE(wait_until([&] { return d.state() == DenoiseState::kUploadPending; }));
    EXPECT_TRUE(d.poll_upload_ready(1));
    upload_cycle(d);
    EXPECT_EQ(d.last_error(), "");
}

// The readback frame never completes (its GPU work waits on a gate nobody opens): the worker gives
// up after readback_timeout_s with a clear error instead of waiting forever, and the staging that
// copy may still write is replaced on the next request.
TEST_F(DenoiserTest, DenoiserReadbackNeverSignalledTimesOut) {
    denoise::DenoiserOptions options = probe_options();
    options.readback_timeout_s = 0.2;
    denoise::Denoiser& d = make(options);
    const Clock::time_point start = Clock::now();
    start_cycle(d, 1, 4, /*gated=*/true);
    ASSERT_TRUE(wait_until([&] { return !d.worker_running(); }, 5.0));
    EXPECT_GE(ms_since(start), 200.0);
    EXPECT_EQ(d.state(), DenoiseState::kIdle);
    EXPECT_FALSE(d.poll_upload_ready(1));
    EXPECT_EQ(d.error_count(), 1u);
    EXPECT_NE(d.last_error().find("did not complete within"), std::string::npos) << d.last_error();
    EXPECT_EQ(probe_->calls, 0);
    EXPECT_EQ(d.memory_bytes(), 0u);  // the old staging went to deferred destruction
    open_gate();
    ASSERT_TRUE(ctx().wait_idle());
    start_cycle(d, 1);  // fresh staging: the cycle works
    EXPECT_EQ(d.staging_allocation_count(), 2u);
    ASSERT_TRUE(wait_until([&] { return d.state() == DenoiseState::kUploadPending; }));
    EXPECT_TRUE(d.poll_upload_ready(1));
    upload_cycle(d);
}

// VK_ERROR_DEVICE_LOST where the worker waits for the readback (what a wait reports once a submit
// lost the device): a clean error naming it, no hang, the backend never runs.
TEST_F(DenoiserTest, DenoiserDeviceLostIsACleanErrorWithoutAHang) {
    denoise::DenoiserOptions options = probe_options();
    options.faults.readback_wait_result = VK_ERROR_DEVICE_LOST;
    denoise::Denoiser& d = make(options);
    // As start_cycle, without expecting kProcessing after the launch: the worker may fail first.
    ASSERT_TRUE(*d.request_denoise(1, 4, kW, kH));
    frame([&](graph::RenderGraph& graph, const FrameIds& ids, std::vector<VkSemaphoreSubmitInfo>& signals) {
        EXPECT_TRUE(d.record_readback(graph, ids.beauty, ids.albedo, ids.normal));
        auto launched = d.launch_processing();
        ASSERT_TRUE(launched) << launched.error().message;
        signals.push_back(launched->submit_info());
    });
    ASSERT_TRUE(wait_until([&] { return !d.worker_running(); }, 5.0));
    EXPECT_EQ(d.state(), DenoiseState::kIdle);
    EXPECT_FALSE(d.poll_upload_ready(1));
    EXPECT_EQ(d.error_count(), 1u);
    EXPECT_NE(d.last_error().find("VK_ERROR_DEVICE_LOST"), std::string::npos) << d.last_error();
    EXPECT_EQ(probe_->calls, 0);
    d.destroy();  // shutdown after the loss returns
    EXPECT_EQ(d.memory_bytes(), 0u);
}

TEST_F(DenoiserTest, DenoiserOptionsRefuseABadReadbackTimeout) {
    for (const double bad : {0.0, -1.0, std::nan("")}) {
        denoise::DenoiserOptions options = probe_options();
        options.readback_timeout_s = bad;
        auto made = denoise::Denoiser::create(ctx(), options);
        ASSERT_FALSE(made) << bad;
        EXPECT_EQ(made.error().code, ErrorCode::kInvalidArgument);
    }
}

// Resize, scene change (a new generation), abort and shutdown in every state of a cycle: each
// returns at once (never waits for a filter or the GPU), leaves the denoiser idle, counts no
// error, and (but for shutdown) the next cycle runs to an upload.
enum class CycleAt { kIdle, kReadbackPending, kWaitingForGpu, kFiltering, kUploadPending };
enum class Interrupt { kResize, kSceneChange, kAbort, kShutdown };

class DenoiserEveryState : public DenoiserTest, public testing::WithParamInterface<std::tuple<CycleAt, Interrupt>> {};

TEST_P(DenoiserEveryState, InterruptLeavesItIdleAndUsable) {
    const auto [at, interrupt] = GetParam();
    probe_->block = at == CycleAt::kFiltering;
    denoise::Denoiser& d = make(probe_options());
    switch (at) {
        case CycleAt::kIdle:
            start_cycle(d, 1);
            ASSERT_TRUE(wait_until([&] { return d.state() == DenoiseState::kUploadPending; }));
            ASSERT_TRUE(d.poll_upload_ready(1));
            upload_cycle(d);
            break;
        case CycleAt::kReadbackPending:
            ASSERT_TRUE(*d.request_denoise(1, 1, kW, kH));
            break;
        case CycleAt::kWaitingForGpu:
            start_cycle(d, 1, 4, /*gated=*/true);
            break;
        case CycleAt::kFiltering:
            start_cycle(d, 1);
            ASSERT_TRUE(wait_until([&] { return probe_->started == 1; }));
            break;
        case CycleAt::kUploadPending:
            start_cycle(d, 1);
            ASSERT_TRUE(wait_until([&] { return d.state() == DenoiseState::kUploadPending; }));
            ASSERT_TRUE(d.poll_upload_ready(1));
            break;
    }
    const Clock::time_point start = Clock::now();
    switch (interrupt) {
        case Interrupt::kResize:
            d.on_resize(kW + 1, kH);
            break;
        case Interrupt::kSceneChange:
            d.cancel_stale(2);
            break;
        case Interrupt::kAbort:
            d.abort();
            break;
        case Interrupt::kShutdown:
            d.destroy();
            break;
    }
    EXPECT_LT(ms_since(start), 500.0);
    EXPECT_EQ(d.state(), DenoiseState::kIdle);
    probe_->release();
    // The cancelled worker leaves its wait with the GPU still held on the gate (so the gate's host
    // signal never races a vkWaitSemaphores on the worker: validation layer 1.3.239 deadlocks on
    // that until its 10 s timeout and reports UNASSIGNED-VkSemaphore-state-timeout).
    ASSERT_TRUE(wait_until([&] { return !d.worker_running(); }));
    open_gate();
    ASSERT_TRUE(ctx().wait_idle());
    EXPECT_FALSE(d.poll_upload_ready(2));
    EXPECT_EQ(d.error_count(), 0u) << d.last_error();
    if (interrupt == Interrupt::kShutdown) {
        EXPECT_FALSE(d.request_denoise(2, 1, kW, kH).has_value());
        EXPECT_EQ(d.memory_bytes(), 0u);
        return;
    }
    start_cycle(d, 2);
    ASSERT_TRUE(wait_until([&] { return d.state() == DenoiseState::kUploadPending; }));
    EXPECT_TRUE(d.poll_upload_ready(2));
    upload_cycle(d);
    EXPECT_EQ(d.last_timings().sample_count, 4u);
}

std::string every_state_name(const testing::TestParamInfo<std::tuple<CycleAt, Interrupt>>& info) {
    static constexpr const char* kAt[] = {"Idle", "ReadbackPending", "WaitingForGpu", "Filtering", "UploadPending"};
    static constexpr const char* kInterrupt[] = {"Resize", "SceneChange", "Abort", "Shutdown"};
    return std::string(kAt[int(std::get<0>(info.param))]) + kInterrupt[int(std::get<1>(info.param))];
}

INSTANTIATE_TEST_SUITE_P(Faults, DenoiserEveryState,
                         testing::Combine(testing::Values(CycleAt::kIdle, CycleAt::kReadbackPending,
                                                          CycleAt::kWaitingForGpu, CycleAt::kFiltering,
                                                          CycleAt::kUploadPending),
                                          testing::Values(Interrupt::kResize, Interrupt::kSceneChange,
                                                          Interrupt::kAbort, Interrupt::kShutdown)),
                         every_state_name);

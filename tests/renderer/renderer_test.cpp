// The renderer's frame logic on lavapipe: accumulation generation and reset semantics, the final
// denoise at the target, manual requests with auto on, show/enable toggles, staleness.
#include <himalaya/renderer/frame_loop.h>
#include <himalaya/renderer/renderer.h>

#include <himalaya/rhi/commands.h>
#include <himalaya/scene/builtin_scenes.h>

#include "support/gpu_fixture.h"

#include <chrono>
#include <functional>
#include <thread>

using namespace himalaya;
using base::HostImage;
using renderer::Renderer;
using renderer::RenderSettings;

class RendererTest : public test::GpuTest {
protected:
    std::unique_ptr<renderer::Renderer> make(const renderer::RenderSettings& settings, VkExtent2D extent = {24, 24}) {
        auto r = renderer::Renderer::create(ctx(), scene::make_cornell_box_scene(), VK_FORMAT_R8G8B8A8_SRGB, extent,
                                            settings);
        EXPECT_TRUE(r) << (r ? "" : r.error().message);
        auto loop = renderer::FrameLoop::create(ctx());
        EXPECT_TRUE(loop);
        loop_ = std::move(*loop);
        return r ? std::move(*r) : nullptr;
    }
    void frame(renderer::Renderer& r) {
        auto value = loop_->run(r);
        ASSERT_TRUE(value) << value.error().message;
    }
    // Runs frames until `done` (at most `limit`), letting the denoiser's worker run in between.
    bool run_until(renderer::Renderer& r, const std::function<bool()>& done, int limit = 400) {
        for (int i = 0; i < limit; ++i) {
            if (done()) return true;
            frame(r);
            std::this_thread::sleep_for(std::chrono::milliseconds(2));
        }
        return done();
    }
    static renderer::RenderSettings base_settings(uint32_t target, bool denoise) {
        renderer::RenderSettings s;
        s.target_samples = target;
        s.denoise_enabled = denoise;
        s.path_tracing.max_bounces = 2;
        return s;
    }

    // The submission the device-lost tests lose the device at (rhi::ContextFaults).
    static constexpr uint64_t kDeviceLostAt = 40;
    // Replaces the context by one that loses the device at submission kDeviceLostAt, and runs a
    // path-tracing renderer (denoising on, no auto requests) up to the frame before it.
    std::unique_ptr<renderer::Renderer> make_before_device_lost(double readback_timeout_s) {
        rhi::ContextOptions options;
        options.faults.device_lost_at_submit = kDeviceLostAt;
        ctx_ = test::make_test_context(options);
        if (!ctx_) return nullptr;
        renderer::RenderSettings s = base_settings(0, true);
        s.auto_denoise = false;
        s.denoise_readback_timeout_s = readback_timeout_s;
        auto r = make(s);
        if (!r) return nullptr;
        frame(*r);  // the first frame also uploads the scene
        if (ctx().last_submitted_value() + 1 >= kDeviceLostAt) {
            ADD_FAILURE() << "setup took " << ctx().last_submitted_value() << " submissions: raise kDeviceLostAt";
            return nullptr;
        }
        for (int i = 0; i < 100 && ctx().last_submitted_value() + 1 < kDeviceLostAt; ++i) frame(*r);
        EXPECT_EQ(ctx().last_submitted_value() + 1, kDeviceLostAt);
        EXPECT_EQ(r->stats().denoise_state, denoise::DenoiseState::kIdle);
        return r;
    }

    void TearDown() override {
        loop_.reset();  // command pools go before the device
        test::GpuTest::TearDown();
    }

    std::unique_ptr<renderer::FrameLoop> loop_;
};

TEST_F(RendererTest, GenerationCountsResetsAndOnlyResets) {
    auto r = make(base_settings(4, false));
    ASSERT_TRUE(r);
    frame(*r);
    EXPECT_EQ(r->stats().generation, 1u);
    EXPECT_EQ(r->stats().sample_count, 1u);
    frame(*r);
    EXPECT_EQ(r->stats().sample_count, 2u);

    scene::Camera cam = r->camera();
    r->set_camera(cam);  // unchanged: no reset
    frame(*r);
    EXPECT_EQ(r->stats().generation, 1u);
    EXPECT_EQ(r->stats().sample_count, 3u);

    renderer::RenderSettings s = r->settings();
    s.ev = 2.0f;  // exposure is applied after accumulation: no reset
    s.debug_render_mode = 4;
    r->set_settings(s);
    frame(*r);
    EXPECT_EQ(r->stats().generation, 1u);
    EXPECT_EQ(r->stats().sample_count, 4u);
    frame(*r);
    EXPECT_EQ(r->stats().sample_count, 4u) << "stops at the target";
    EXPECT_TRUE(r->converged());

    cam.position.x += 10.0f;
    r->set_camera(cam);
    frame(*r);
    EXPECT_EQ(r->stats().generation, 2u);
    EXPECT_EQ(r->stats().sample_count, 1u);

    ASSERT_TRUE(r->resize({24, 24}));  // same size (e.g. a present-mode change): nothing resets
    frame(*r);
    EXPECT_EQ(r->stats().generation, 2u);
    ASSERT_TRUE(r->resize({20, 16}));
    frame(*r);
    EXPECT_EQ(r->stats().generation, 3u);
    EXPECT_EQ(r->stats().sample_count, 1u);

    s = r->settings();
    s.path_tracing.seed = 9;
    r->set_settings(s);
    frame(*r);
    EXPECT_EQ(r->stats().generation, 4u);

    r->reset_accumulation();
    frame(*r);
    EXPECT_EQ(r->stats().generation, 5u);
    EXPECT_EQ(r->stats().sample_count, 1u);
}

TEST_F(RendererTest, FinalDenoiseAtTargetEvenWhenNotAMultipleOfTheInterval) {
    renderer::RenderSettings s = base_settings(5, true);
    s.auto_denoise_interval = 64;  // larger than the target: the original never denoised here
    auto r = make(s);
    ASSERT_TRUE(r);
    ASSERT_TRUE(run_until(*r, [&] { return r->finished(); }));
    const renderer::RendererStats st = r->stats();
    EXPECT_EQ(st.sample_count, 5u);
    EXPECT_EQ(st.denoised_sample_count, 5u);
    EXPECT_EQ(st.last_trigger_sample_count, 5u) << "records the sample count actually read back";
    frame(*r);
    EXPECT_EQ(r->stats().source, renderer::DisplaySource::kDenoised);
    EXPECT_GT(st.denoise_timings.filter_ms, 0.0);
    EXPECT_GT(st.denoise_memory_bytes, 0u);
}

TEST_F(RendererTest, AutoDenoiseEveryIntervalAndManualRequestWithAutoOn) {
    renderer::RenderSettings s = base_settings(0, true);  // unlimited accumulation
    s.auto_denoise_interval = 3;
    auto r = make(s);
    ASSERT_TRUE(r);
    ASSERT_TRUE(run_until(*r, [&] { return r->stats().denoised_sample_count >= 3; }));
    s.auto_denoise_interval = 100000;
    r->set_settings(s);
    ASSERT_TRUE(run_until(*r, [&] { return r->stats().denoise_state == denoise::DenoiseState::kIdle; }));
    const uint32_t before = r->stats().last_trigger_sample_count;
    r->request_manual_denoise();
    EXPECT_TRUE(run_until(
        *r, [&] { return r->stats().last_trigger_sample_count > before; }, 50))
        << "manual request honoured with auto on";
}

TEST_F(RendererTest, ShowDenoisedOffStillDenoisesAndTogglesInstantly) {
    renderer::RenderSettings s = base_settings(3, true);
    s.show_denoised = false;
    auto r = make(s);
    ASSERT_TRUE(r);
    ASSERT_TRUE(run_until(*r, [&] { return r->finished(); }));
    frame(*r);
    EXPECT_EQ(r->stats().source, renderer::DisplaySource::kAccumulation);
    EXPECT_EQ(r->stats().denoised_sample_count, 3u);
    s.show_denoised = true;
    r->set_settings(s);
    frame(*r);
    EXPECT_EQ(r->stats().source, renderer::DisplaySource::kDenoised);
}

TEST_F(RendererTest, DisablingDenoiseCancelsAndShowsTheAccumulation) {
    renderer::RenderSettings s = base_settings(0, true);
    s.auto_denoise_interval = 1;
    auto r = make(s);
    ASSERT_TRUE(r);
    frame(*r);  // sample 1: triggers
    EXPECT_NE(r->stats().denoise_state, denoise::DenoiseState::kIdle);
    s.denoise_enabled = false;
    r->set_settings(s);
    frame(*r);
    EXPECT_EQ(r->stats().source, renderer::DisplaySource::kAccumulation);
    ASSERT_TRUE(run_until(
        *r, [&] { return r->stats().denoise_state == denoise::DenoiseState::kIdle; }, 50));
}

TEST_F(RendererTest, StaleResultIsNeverShown) {
    renderer::RenderSettings s = base_settings(0, true);
    s.auto_denoise_interval = 2;
    auto r = make(s);
    ASSERT_TRUE(r);
    frame(*r);
    frame(*r);  // sample 2 of generation 1: a denoise is in flight
    scene::Camera cam = r->camera();
    cam.position.y += 5.0f;
    r->set_camera(cam);
    for (int i = 0; i < 30; ++i) {
        frame(*r);
        const renderer::RendererStats st = r->stats();
        EXPECT_EQ(st.generation, 2u);
        if (st.source == renderer::DisplaySource::kDenoised) {
            // Only a result of generation 2 may be shown (denoised_sample_count is 0 for other ones).
            EXPECT_GT(st.denoised_sample_count, 0u);
            EXPECT_LE(st.denoised_sample_count, st.sample_count);
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
}

TEST_F(RendererTest, RasterModeShowsTheForwardHdr) {
    renderer::RenderSettings s = base_settings(4, true);
    s.mode = renderer::RenderMode::kRaster;
    auto r = make(s);
    ASSERT_TRUE(r);
    frame(*r);
    EXPECT_EQ(r->stats().source, renderer::DisplaySource::kRaster);
    auto hdr = r->read_display_hdr();
    ASSERT_TRUE(hdr) << hdr.error().message;
    EXPECT_EQ(hdr->width, 24u);
}

TEST_F(RendererTest, DisplayTransformChangesNeverResetAccumulation) {
    // Operator, look, dithering and automatic exposure change per frame while frames are in flight
    // into a real target: accumulation goes on, validation stays clean (GpuTest).
    auto r = make(base_settings(0, false));
    ASSERT_TRUE(r);
    auto target =
        rhi::Image::create(ctx(), {24, 24, VK_FORMAT_R8G8B8A8_SRGB, VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT, "t"});
    ASSERT_TRUE(target);
    graph::ResourceState state;
    renderer::FrameHooks hooks;
    hooks.target = [&](graph::RenderGraph& graph) -> std::optional<graph::ImageId> {
        return graph.import_image("target", {target->handle(), target->view(), target->format(), {24, 24}}, state,
                                  {false, std::nullopt});
    };
    for (uint32_t i = 0; i < 8; ++i) {
        renderer::RenderSettings s = r->settings();
        s.tonemap.op = passes::kTonemapOperators[i % passes::kTonemapOperators.size()];
        s.tonemap.agx_look = i % 2 ? passes::AgxLook::kPunchy : passes::AgxLook::kNone;
        s.tonemap.dither = i % 3 == 0;
        s.tonemap.auto_exposure.enabled = i >= 4;
        s.ev = float(i % 3) - 1.0f;
        r->set_settings(s);
        EXPECT_EQ(r->settings().tonemap.op, s.tonemap.op);
        auto value = loop_->run(*r, hooks);
        ASSERT_TRUE(value) << value.error().message;
        EXPECT_EQ(r->stats().generation, 1u);
        EXPECT_EQ(r->stats().sample_count, i + 1);
    }
    ASSERT_TRUE(ctx().wait_idle());
    // Invalid settings are refused by the pass; the renderer keeps the previous display transform.
    renderer::RenderSettings bad = r->settings();
    const passes::TonemapSettings before = bad.tonemap;
    bad.tonemap.op = passes::TonemapOperator::kReinhard;
    bad.tonemap.reinhard_white = -1.0f;
    r->set_settings(bad);
    EXPECT_EQ(r->settings().tonemap.op, before.op);
}

// Issue 14: the denoiser's staging allocation fails (DenoiserFaults through the settings). The
// error is in the stats, path tracing goes on accumulating, nothing denoised is shown; once the
// fault is cleared, the first request after the backoff allocates and a denoised image is shown.
TEST_F(RendererTest, StagingAllocationFailureKeepsTracingAndRecoversWhenCleared) {
    renderer::RenderSettings s = base_settings(0, true);  // unlimited accumulation
    s.auto_denoise_interval = 2;
    s.denoiser_faults.fail_staging_allocation = true;
    auto r = make(s);
    ASSERT_TRUE(r);
    ASSERT_TRUE(run_until(
        *r, [&] { return !r->stats().denoise_error.empty(); }, 10));
    EXPECT_NE(r->stats().denoise_error.find("staging memory"), std::string::npos) << r->stats().denoise_error;
    const uint32_t before = r->stats().sample_count;
    for (int i = 0; i < 8; ++i) frame(*r);
    renderer::RendererStats st = r->stats();
    EXPECT_EQ(st.sample_count, before + 8) << "path tracing goes on";
    EXPECT_EQ(st.source, renderer::DisplaySource::kAccumulation);
    EXPECT_EQ(st.denoised_sample_count, 0u);
    EXPECT_EQ(st.uploads_shown, 0u);
    EXPECT_EQ(st.last_trigger_sample_count, 0u) << "no request was accepted";
    EXPECT_EQ(st.denoise_state, denoise::DenoiseState::kIdle);
    EXPECT_EQ(st.denoise_memory_bytes, 0u);
    EXPECT_FALSE(st.denoise_error.empty()) << "kept until a job succeeds";

    s.denoiser_faults = {};
    r->set_settings(s);
    EXPECT_EQ(r->stats().generation, st.generation) << "clearing a fault is no reset";
    const auto start = std::chrono::steady_clock::now();
    while (r->stats().uploads_shown == 0 && std::chrono::steady_clock::now() - start < std::chrono::seconds(20)) {
        frame(*r);
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    ASSERT_GT(r->stats().uploads_shown, 0u) << "no denoised image after the fault was cleared";
    frame(*r);
    st = r->stats();
    EXPECT_EQ(st.source, renderer::DisplaySource::kDenoised);
    EXPECT_EQ(st.denoise_error, "");
    EXPECT_GT(st.denoise_memory_bytes, 0u);
    EXPECT_GT(st.denoised_sample_count, before);
}

// With the fault on and a sample target, the renderer still finishes (the raw accumulation is
// final), so `himalaya render` never waits for a denoise that cannot come.
TEST_F(RendererTest, StagingAllocationFailureStillFinishesAtTheTarget) {
    renderer::RenderSettings s = base_settings(6, true);
    s.denoiser_faults.fail_staging_allocation = true;
    auto r = make(s);
    ASSERT_TRUE(r);
    ASSERT_TRUE(run_until(
        *r, [&] { return r->finished(); }, 50));
    EXPECT_EQ(r->stats().sample_count, 6u);
    EXPECT_EQ(r->stats().source, renderer::DisplaySource::kAccumulation);
    EXPECT_NE(r->stats().denoise_error.find("staging memory"), std::string::npos);
}

// Issue 14: vkQueueSubmit2 returns VK_ERROR_DEVICE_LOST (ContextFaults) for the frame that records
// a denoise readback. The frame loop returns kDeviceLost naming it, every later frame fails the
// same way at once, the worker waiting for the lost frame's signal gives up after its bounded
// wait, and destroying everything afterwards is prompt and validation-clean (TearDown).
TEST_F(RendererTest, DeviceLostAtSubmitIsACleanErrorWithoutAHang) {
    auto r = make_before_device_lost(0.5);
    ASSERT_TRUE(r);

    r->request_manual_denoise();
    const auto lost_at = std::chrono::steady_clock::now();
    auto lost = loop_->run(*r);
    ASSERT_FALSE(lost) << "the submission did not fail";
    EXPECT_EQ(lost.error().code, ErrorCode::kDeviceLost);
    EXPECT_NE(lost.error().message.find("VK_ERROR_DEVICE_LOST"), std::string::npos) << lost.error().message;
    EXPECT_EQ(r->stats().denoise_state, denoise::DenoiseState::kProcessing) << "the readback frame was recorded";
    EXPECT_EQ(ctx().last_submitted_value(), kDeviceLostAt - 1);

    int failed_frames = 0;
    while (r->stats().denoise_error.empty() && std::chrono::steady_clock::now() - lost_at < std::chrono::seconds(10)) {
        auto again = loop_->run(*r);
        ASSERT_FALSE(again);
        EXPECT_EQ(again.error().code, ErrorCode::kDeviceLost);
        ++failed_frames;
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    const double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - lost_at).count();
    EXPECT_GT(failed_frames, 0);
    EXPECT_NE(r->stats().denoise_error.find("did not complete within"), std::string::npos) << r->stats().denoise_error;
    EXPECT_LT(waited, 5.0) << "the worker's wait is bounded by denoise_readback_timeout_s (0.5 s)";
    EXPECT_EQ(r->stats().denoise_state, denoise::DenoiseState::kIdle);
    EXPECT_EQ(r->stats().uploads_shown, 0u);

    const auto destroy_start = std::chrono::steady_clock::now();
    r.reset();
    loop_.reset();
    EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - destroy_start).count(), 2.0);
}

// The same, destroyed while the worker still waits for the lost frame: destroy() stops it at once
// instead of waiting out the readback timeout.
TEST_F(RendererTest, DeviceLostThenDestroyedWhileTheWorkerWaits) {
    auto r = make_before_device_lost(60.0);
    ASSERT_TRUE(r);
    r->request_manual_denoise();
    auto lost = loop_->run(*r);
    ASSERT_FALSE(lost);
    EXPECT_EQ(lost.error().code, ErrorCode::kDeviceLost);
    ASSERT_EQ(r->stats().denoise_state, denoise::DenoiseState::kProcessing);
    const auto destroy_start = std::chrono::steady_clock::now();
    r.reset();
    loop_.reset();
    EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - destroy_start).count(), 2.0);
}

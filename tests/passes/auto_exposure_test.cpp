// Automatic exposure of the TonemappingPass on lavapipe: the GPU histogram's key (log-average and
// percentile) against the CPU reference, compensation, temporal adaptation across frames in
// flight, and the tonemapped pixels using the adapted exposure. Validation clean (GpuTest).
#include <himalaya/base/color.h>
#include <himalaya/graph/frame_resources.h>
#include <himalaya/graph/gpu_transfer.h>
#include <himalaya/passes/offscreen_tonemap.h>
#include <himalaya/passes/tonemap_operators.h>
#include <himalaya/passes/tonemapping_pass.h>
#include <himalaya/rhi/commands.h>

#include "support/gpu_fixture.h"

#include <cmath>
#include <limits>
#include <random>

using namespace himalaya;
using base::HostImage;
using passes::AutoExposureSettings;
using passes::TonemapSettings;

namespace {

HostImage lognormal_image(uint32_t w, uint32_t h, float mu, uint32_t seed) {
    HostImage img(w, h, 4, 1.0f);
    std::mt19937 rng(seed);
    std::lognormal_distribution<float> d(mu, 1.5f);
    for (size_t i = 0; i < img.pixel_count(); ++i) {
        for (int c = 0; c < 3; ++c) img.pixels[i * 4 + c] = d(rng);
    }
    // Special values: black is not counted, NaN skipped, +Inf lands in the top bin.
    img.pixels[0] = img.pixels[1] = img.pixels[2] = 0.0f;
    img.pixels[4] = std::numeric_limits<float>::quiet_NaN();
    img.pixels[8] = std::numeric_limits<float>::infinity();
    return img;
}

std::vector<float> luminances(const HostImage& img) {
    std::vector<float> l(img.pixel_count());
    for (size_t i = 0; i < l.size(); ++i) {
        // The shader's dot product, in float.
        const float* p = &img.pixels[i * 4];
        l[i] = base::kLuminanceR * p[0] + base::kLuminanceG * p[1] + base::kLuminanceB * p[2];
    }
    return l;
}

TonemapSettings auto_settings() {
    TonemapSettings s;
    s.auto_exposure.enabled = true;
    return s;
}

struct ExposureRun {
    std::vector<uint8_t> pixels;
    passes::TonemappingPass::AutoExposureReading reading;
};

}  // namespace

class AutoExposureTest : public test::GpuTest {
protected:
    ExposureRun run(const HostImage& src, const TonemapSettings& settings, passes::TonemapPath path) {
        ExposureRun r;
        auto resources = graph::FrameResources::create(ctx());
        EXPECT_TRUE(resources);
        const VkFormat format =
            path == passes::TonemapPath::kCompute ? VK_FORMAT_R8G8B8A8_UNORM : VK_FORMAT_R8G8B8A8_SRGB;
        auto pass = passes::TonemappingPass::create(ctx(), **resources, format, path, settings);
        EXPECT_TRUE(pass) << pass.error().message;
        if (!pass) return r;
        graph::ResourceState state;
        auto gpu =
            graph::upload_image(ctx(), src, VK_FORMAT_R32G32B32A32_SFLOAT, VK_IMAGE_USAGE_SAMPLED_BIT, state, "source");
        EXPECT_TRUE(gpu);
        auto out = passes::tonemap_offscreen(
            ctx(), **resources, **pass, {gpu->handle(), gpu->view(), gpu->format(), gpu->extent()}, state, {1.0f, 0});
        EXPECT_TRUE(out) << out.error().message;
        if (out) r.pixels = *out;
        auto reading = (*pass)->read_auto_exposure();
        EXPECT_TRUE(reading) << reading.error().message;
        if (reading) r.reading = *reading;
        return r;
    }
};

TEST_F(AutoExposureTest, LogAverageKeyMatchesTheReferenceAndDrivesThePixels) {
    const HostImage src = lognormal_image(61, 37, -2.0f, 3);
    const std::vector<float> lum = luminances(src);
    for (const passes::TonemapPath path : {passes::TonemapPath::kGraphics, passes::TonemapPath::kCompute}) {
        TonemapSettings s = auto_settings();
        const ExposureRun r = run(src, s, path);
        ASSERT_TRUE(r.reading.valid);
        EXPECT_EQ(r.reading.counted, src.pixel_count() - 2);  // black and NaN not counted
        const double want = passes::auto_exposure_reference(lum, s.auto_exposure);
        EXPECT_NEAR(std::log2(r.reading.exposure), std::log2(want), 1e-3);
        // Mid grey of this image is 0.18 / exposure: the key is near the geometric mean.
        EXPECT_GT(r.reading.key_luminance, 0.0f);
        ASSERT_EQ(r.pixels.size(), src.pixel_count() * 4);
        for (size_t i = 0; i < src.pixel_count(); ++i) {
            const passes::Rgb y = passes::tonemap_reference(
                {src.pixels[i * 4], src.pixels[i * 4 + 1], src.pixels[i * 4 + 2]}, r.reading.exposure, s);
            const double w[3] = {y.r, y.g, y.b};
            for (int c = 0; c < 3; ++c) {
                ASSERT_LE(std::abs(int(r.pixels[i * 4 + c]) - int(passes::srgb8_reference(w[c]))), 1)
                    << "pixel " << i << " channel " << c;
            }
        }
    }
}

TEST_F(AutoExposureTest, PercentileKeyAndCompensation) {
    // Half the pixels at luminance 0.01, half at 1: the 25th percentile lies in the dark half, the
    // 75th in the bright one.
    HostImage src(64, 16, 4, 1.0f);
    for (uint32_t y = 0; y < src.height; ++y) {
        for (uint32_t x = 0; x < src.width; ++x) {
            for (uint32_t c = 0; c < 3; ++c) src.at(x, y, c) = x < 32 ? 0.01f : 1.0f;
        }
    }
    const std::vector<float> lum = luminances(src);
    for (const float percentile : {0.25f, 0.75f}) {
        TonemapSettings s = auto_settings();
        s.auto_exposure.percentile_key = true;
        s.auto_exposure.percentile = percentile;
        const ExposureRun r = run(src, s, passes::TonemapPath::kCompute);
        const double want = passes::auto_exposure_reference(lum, s.auto_exposure);
        EXPECT_NEAR(std::log2(r.reading.exposure), std::log2(want), 1e-3) << percentile;
        const double key = percentile < 0.5f ? 0.01 : 1.0;
        EXPECT_NEAR(std::log2(r.reading.exposure), std::log2(0.18 / key), 0.15) << percentile;  // within a bin
        s.auto_exposure.compensation_ev = 1.5f;
        const ExposureRun brighter = run(src, s, passes::TonemapPath::kCompute);
        EXPECT_NEAR(std::log2(brighter.reading.exposure), std::log2(r.reading.exposure) + 1.5, 1e-3);
    }
    TonemapSettings bad = auto_settings();
    bad.auto_exposure.percentile_key = true;
    bad.auto_exposure.percentile = 1.5f;
    EXPECT_FALSE(passes::validate(bad));
}

TEST_F(AutoExposureTest, AdaptsOverFramesInFlightWithoutRebuilding) {
    auto resources = graph::FrameResources::create(ctx());
    ASSERT_TRUE(resources);
    TonemapSettings s = auto_settings();
    s.auto_exposure.adaptation_rate = 3.0f;
    s.auto_exposure.frame_seconds = 0.05f;
    auto pass =
        passes::TonemappingPass::create(ctx(), **resources, VK_FORMAT_R8G8B8A8_SRGB, passes::TonemapPath::kGraphics, s);
    ASSERT_TRUE(pass);
    const HostImage dark = lognormal_image(32, 32, -3.0f, 5);
    HostImage bright = dark;
    for (float& v : bright.pixels) v *= 8.0f;  // 3 EV brighter: the target exposure drops by 3 EV
    graph::ResourceState sd, sb, st;
    auto gd = graph::upload_image(ctx(), dark, VK_FORMAT_R32G32B32A32_SFLOAT, VK_IMAGE_USAGE_SAMPLED_BIT, sd, "d");
    auto gb = graph::upload_image(ctx(), bright, VK_FORMAT_R32G32B32A32_SFLOAT, VK_IMAGE_USAGE_SAMPLED_BIT, sb, "b");
    auto target = rhi::Image::create(
        ctx(),
        {32, 32, VK_FORMAT_R8G8B8A8_SRGB, VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT, "t"});
    ASSERT_TRUE(gd && gb && target);
    auto ring = rhi::FrameRing::create(ctx());
    ASSERT_TRUE(ring);
    graph::RenderGraph graph(&ctx());
    const double e_dark = passes::auto_exposure_reference(luminances(dark), s.auto_exposure);
    const double e_bright = passes::auto_exposure_reference(luminances(bright), s.auto_exposure);
    ASSERT_NEAR(std::log2(e_dark) - std::log2(e_bright), 3.0, 0.1);
    const double a = 1.0 - std::exp(-3.0 * 0.05);
    const uint64_t builds = (*pass)->pipeline_builds();
    std::vector<double> seen;
    for (int frame = 0; frame < 12; ++frame) {
        auto cmd = ring->begin();
        ASSERT_TRUE(cmd);
        const uint32_t slot = ring->frame_index();
        graph::GlobalUniforms globals;
        globals.camera_position_and_exposure.w = 1234.0f;  // ignored with automatic exposure
        (*resources)->update_globals(slot, globals);
        graph.reset();
        graph::FrameContext fc;
        (*resources)->fill(fc, slot);
        const rhi::Image& src = frame == 0 ? *gd : *gb;
        fc.hdr_color =
            graph.import_image("src", {src.handle(), src.view(), src.format(), src.extent()}, frame == 0 ? sd : sb);
        fc.target = graph.import_image("target", {target->handle(), target->view(), target->format(), target->extent()},
                                       st, {false, std::nullopt});
        (*pass)->record(graph, fc);
        ASSERT_TRUE(graph.compile());
        graph.execute(*cmd);
        ASSERT_TRUE(ring->submit());
        if (frame % 3 == 2 || frame == 0) {
            auto reading = (*pass)->read_auto_exposure();  // waits for the GPU
            ASSERT_TRUE(reading);
            // Frame 0 adapts instantly; then each frame moves a of the way in log2.
            const double expect = frame == 0 ? std::log2(e_dark)
                                             : std::log2(e_bright) + (std::log2(e_dark) - std::log2(e_bright)) *
                                                                         std::pow(1.0 - a, double(frame));
            EXPECT_NEAR(std::log2(reading->exposure), expect, 2e-3) << "frame " << frame;
            seen.push_back(std::log2(reading->exposure));
        }
    }
    for (size_t i = 1; i < seen.size(); ++i) EXPECT_LT(seen[i], seen[i - 1]);  // monotonic towards the target
    EXPECT_EQ((*pass)->pipeline_builds(), builds);
    // Toggling automatic exposure and operators builds each pipeline once.
    TonemapSettings manual = s;
    manual.auto_exposure.enabled = false;
    for (int i = 0; i < 3; ++i) {
        ASSERT_TRUE((*pass)->set_settings(manual));
        ASSERT_TRUE((*pass)->set_settings(s));
    }
    EXPECT_EQ((*pass)->pipeline_builds(), builds + 1);
    // (The host path, record(cmd, ...), runs automatic exposure too: DirectRecordForHostGraphsRunsTheHistogramToo.)
}

TEST_F(AutoExposureTest, DirectRecordForHostGraphsRunsTheHistogramToo) {
    // record(cmd, ...) with automatic exposure: two frames into a host's command buffers, the key
    // against the reference and the pixels driven by it, validation clean.
    const HostImage src = lognormal_image(40, 24, -1.0f, 5);
    const std::vector<float> lum = luminances(src);
    auto resources = graph::FrameResources::create(ctx());
    ASSERT_TRUE(resources);
    TonemapSettings s = auto_settings();
    auto pass =
        passes::TonemappingPass::create(ctx(), **resources, VK_FORMAT_R8G8B8A8_SRGB, passes::TonemapPath::kGraphics, s);
    ASSERT_TRUE(pass) << pass.error().message;
    graph::ResourceState sa, st;
    auto ga = graph::upload_image(ctx(), src, VK_FORMAT_R32G32B32A32_SFLOAT, VK_IMAGE_USAGE_SAMPLED_BIT, sa, "a");
    auto target =
        rhi::Image::create(ctx(), {src.width, src.height, VK_FORMAT_R8G8B8A8_SRGB,
                                   VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT, "t"});
    ASSERT_TRUE(ga && target);
    for (uint32_t frame = 0; frame < 2; ++frame) {
        // The host's own barriers (here from a graph pass of its own): source readable by all shaders.
        graph::RenderGraph graph(&ctx());
        const graph::ImageId a = graph.import_image("src", {ga->handle(), ga->view(), ga->format(), ga->extent()}, sa);
        const graph::ImageId t = graph.import_image(
            "t", {target->handle(), target->view(), target->format(), target->extent()}, st, {false, std::nullopt});
        Status recorded;
        graph.add_pass("host tonemap")
            .use(a, graph::Use::kSampledAllShaders)
            .use(t, graph::Use::kColorAttachmentWrite)
            .execute([&](VkCommandBuffer cmd) {
                recorded = (*pass)->record(cmd, ga->view(), target->view(), {src.width, src.height}, {1.0f, 0, frame});
            });
        ASSERT_TRUE(graph.compile());
        ASSERT_TRUE(rhi::one_time_submit(ctx(), [&](VkCommandBuffer cmd) { graph.execute(cmd); }));
        ASSERT_TRUE(recorded) << recorded.error().message;
    }
    auto reading = (*pass)->read_auto_exposure();
    ASSERT_TRUE(reading);
    ASSERT_TRUE(reading->valid);
    EXPECT_NEAR(std::log2(reading->exposure), std::log2(passes::auto_exposure_reference(lum, s.auto_exposure)), 1e-3);
    auto bytes =
        graph::download_texels(ctx(), {target->handle(), target->view(), target->format(), target->extent()}, st);
    ASSERT_TRUE(bytes);
    for (size_t i = 0; i < src.pixel_count(); ++i) {
        const passes::Rgb y = passes::tonemap_reference(
            {src.pixels[i * 4], src.pixels[i * 4 + 1], src.pixels[i * 4 + 2]}, reading->exposure, s);
        ASSERT_LE(std::abs(int(uint8_t((*bytes)[i * 4])) - int(passes::srgb8_reference(y.r))), 1) << "pixel " << i;
    }
}

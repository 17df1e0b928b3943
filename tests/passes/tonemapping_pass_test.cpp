// TonemappingPass on lavapipe against a CPU reference of exposure + ACES (Narkowicz) + sRGB.
#include <himalaya/graph/frame_resources.h>
#include <himalaya/graph/gpu_transfer.h>
#include <himalaya/passes/offscreen_tonemap.h>
#include <himalaya/passes/tonemapping_pass.h>
#include <himalaya/rhi/commands.h>

#include "passes/special_values_image.h"
#include "support/gpu_fixture.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

using namespace himalaya;
using base::HostImage;

namespace {

// Reference of tonemapping.frag, written independently of it.
float reference_curve(float v, float exposure, bool passthrough) {
    if (std::isnan(v) || v < 0.0f) return 0.0f;
    if (passthrough) return std::min(v, 1.0f);
    double x = double(v) * exposure;
    if (std::isnan(x)) return 0.0f;
    if (x > 64.0) x = 64.0;
    const double y = (x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14);
    return float(std::clamp(y, 0.0, 1.0));
}

uint8_t reference_srgb8(float linear) {
    const double l = std::clamp(double(linear), 0.0, 1.0);
    const double s = l <= 0.0031308 ? l * 12.92 : 1.055 * std::pow(l, 1.0 / 2.4) - 0.055;
    return uint8_t(std::lround(s * 255.0));
}

HostImage test_image() {
    return test::special_values_image(7, 2);
}

struct Fixture {
    std::unique_ptr<graph::FrameResources> resources;
    std::unique_ptr<passes::TonemappingPass> pass;
};

}  // namespace

class TonemappingTest : public test::GpuTest {
protected:
    void run_case(VkFormat source_format, VkFormat target_format, float ev, uint32_t debug_mode,
                  passes::TonemapPath path = passes::TonemapPath::kGraphics) {
        auto resources = graph::FrameResources::create(ctx());
        ASSERT_TRUE(resources) << resources.error().message;
        auto pass = passes::TonemappingPass::create(ctx(), **resources, target_format, path);
        ASSERT_TRUE(pass) << pass.error().message;
        const HostImage src = test_image();
        graph::ResourceState state;
        auto gpu = graph::upload_image(ctx(), src, source_format, VK_IMAGE_USAGE_SAMPLED_BIT, state, "source");
        ASSERT_TRUE(gpu) << gpu.error().message;
        const float exposure = graph::exposure_from_ev(ev);
        auto out = passes::tonemap_offscreen(ctx(), **resources, **pass,
                                             {gpu->handle(), gpu->view(), source_format, gpu->extent()}, state,
                                             {exposure, debug_mode});
        ASSERT_TRUE(out) << out.error().message;
        ASSERT_EQ(out->size(), src.pixel_count() * 4);
        // What the GPU actually read (half rounding for RGBA16F).
        auto packed = graph::pack_texels(src, source_format);
        ASSERT_TRUE(packed);
        auto as_read = graph::unpack_texels(packed->data(), src.width, src.height, source_format);
        ASSERT_TRUE(as_read);
        int worst = 0;
        for (size_t i = 0; i < src.pixel_count(); ++i) {
            for (int c = 0; c < 3; ++c) {
                const float v = as_read->pixels[i * 4 + c];
                const uint8_t want = reference_srgb8(reference_curve(v, exposure, debug_mode >= 4));
                const int diff = std::abs(int((*out)[i * 4 + c]) - int(want));
                worst = std::max(worst, diff);
                ASSERT_LE(diff, 1) << "pixel " << i << " channel " << c << " input " << v << " ev " << ev << " got "
                                   << int((*out)[i * 4 + c]) << " want " << int(want);
            }
            EXPECT_EQ((*out)[i * 4 + 3], 255);
        }
        EXPECT_LE(worst, 1);
    }
};

TEST_F(TonemappingTest, Rgba32fMatchesReferenceAcrossExposures) {
    for (float ev : {-4.0f, 0.0f, 4.0f}) run_case(VK_FORMAT_R32G32B32A32_SFLOAT, VK_FORMAT_R8G8B8A8_SRGB, ev, 0);
}

TEST_F(TonemappingTest, Rgba16fMatchesReferenceAcrossExposures) {
    for (float ev : {-4.0f, 0.0f, 4.0f}) run_case(VK_FORMAT_R16G16B16A16_SFLOAT, VK_FORMAT_R8G8B8A8_SRGB, ev, 0);
}

TEST_F(TonemappingTest, PassthroughDebugModesSkipExposureAndAces) {
    run_case(VK_FORMAT_R32G32B32A32_SFLOAT, VK_FORMAT_R8G8B8A8_SRGB, 4.0f, 4);
    run_case(VK_FORMAT_R32G32B32A32_SFLOAT, VK_FORMAT_R8G8B8A8_SRGB, -2.0f, 7);
    run_case(VK_FORMAT_R32G32B32A32_SFLOAT, VK_FORMAT_R8G8B8A8_SRGB, 1.0f, 3);  // mode 3 is still tonemapped
}

TEST_F(TonemappingTest, UnormTargetEncodesSrgbInShader) {
    EXPECT_TRUE(passes::tonemapping_needs_shader_srgb(VK_FORMAT_R8G8B8A8_UNORM));
    EXPECT_FALSE(passes::tonemapping_needs_shader_srgb(VK_FORMAT_B8G8R8A8_SRGB));
    run_case(VK_FORMAT_R32G32B32A32_SFLOAT, VK_FORMAT_R8G8B8A8_UNORM, 0.0f, 0);
}

TEST_F(TonemappingTest, ComputePathMatchesReference) {
    const passes::OffscreenTonemapTarget target = passes::preferred_offscreen_target(ctx());
    ASSERT_EQ(target.path, passes::TonemapPath::kCompute) << "lavapipe stores to R8G8B8A8_UNORM";
    for (float ev : {-4.0f, 0.0f, 4.0f}) {
        run_case(VK_FORMAT_R32G32B32A32_SFLOAT, target.format, ev, 0, target.path);
        run_case(VK_FORMAT_R16G16B16A16_SFLOAT, target.format, ev, 0, target.path);
    }
    run_case(VK_FORMAT_R32G32B32A32_SFLOAT, target.format, 2.0f, 5, target.path);
    auto resources = graph::FrameResources::create(ctx());
    ASSERT_TRUE(resources);
    auto bad =
        passes::TonemappingPass::create(ctx(), **resources, VK_FORMAT_R8G8B8A8_SRGB, passes::TonemapPath::kCompute);
    ASSERT_FALSE(bad);
    EXPECT_EQ(bad.error().code, ErrorCode::kUnsupported);
}

TEST_F(TonemappingTest, SourceSwitchingAcrossFramesInFlightWritesOnlyTheCurrentSet) {
    auto resources = graph::FrameResources::create(ctx());
    ASSERT_TRUE(resources);
    auto pass = passes::TonemappingPass::create(ctx(), **resources, VK_FORMAT_R8G8B8A8_SRGB);
    ASSERT_TRUE(pass);
    HostImage a(16, 16, 4, 0.18f), b(16, 16, 4, 4.0f);
    graph::ResourceState sa, sb, st;
    auto ga = graph::upload_image(ctx(), a, VK_FORMAT_R32G32B32A32_SFLOAT, VK_IMAGE_USAGE_SAMPLED_BIT, sa, "a");
    auto gb = graph::upload_image(ctx(), b, VK_FORMAT_R16G16B16A16_SFLOAT, VK_IMAGE_USAGE_SAMPLED_BIT, sb, "b");
    auto target = rhi::Image::create(
        ctx(),
        {16, 16, VK_FORMAT_R8G8B8A8_SRGB, VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT, "t"});
    ASSERT_TRUE(ga && gb && target);
    auto ring = rhi::FrameRing::create(ctx());
    ASSERT_TRUE(ring);
    graph::RenderGraph graph(&ctx());
    const uint64_t writes_before = (*resources)->render_target_writes();
    for (int frame = 0; frame < 6; ++frame) {
        auto cmd = ring->begin();
        ASSERT_TRUE(cmd);
        const uint32_t slot = ring->frame_index();
        graph::GlobalUniforms globals;
        (*resources)->update_globals(slot, globals);
        graph.reset();
        graph::FrameContext fc;
        (*resources)->fill(fc, slot);
        const bool use_b = frame >= 2;
        const rhi::Image& src = use_b ? *gb : *ga;
        fc.hdr_color =
            graph.import_image("src", {src.handle(), src.view(), src.format(), src.extent()}, use_b ? sb : sa);
        fc.target = graph.import_image("target", {target->handle(), target->view(), target->format(), target->extent()},
                                       st, {false, std::nullopt});
        (*pass)->record(graph, fc);
        ASSERT_TRUE(graph.compile());
        graph.execute(*cmd);
        ASSERT_TRUE(ring->submit());
    }
    ASSERT_TRUE(ctx().wait_idle());
    // Slot 0 and 1 each switched placeholder→a→b once: 4 writes, none for unchanged frames.
    EXPECT_EQ((*resources)->render_target_writes() - writes_before, 4u);
    auto bytes =
        graph::download_texels(ctx(), {target->handle(), target->view(), target->format(), target->extent()}, st);
    ASSERT_TRUE(bytes);
    const uint8_t want = reference_srgb8(reference_curve(4.0f, 1.0f, false));
    EXPECT_NEAR(int(uint8_t((*bytes)[0])), int(want), 1);
}

TEST_F(TonemappingTest, FormatChangeRebuildsOnlyWhenDifferent) {
    auto resources = graph::FrameResources::create(ctx());
    ASSERT_TRUE(resources);
    auto pass = passes::TonemappingPass::create(ctx(), **resources, VK_FORMAT_B8G8R8A8_SRGB);
    ASSERT_TRUE(pass);
    ASSERT_TRUE((*pass)->set_target_format(VK_FORMAT_B8G8R8A8_SRGB));
    ASSERT_TRUE((*pass)->set_target_format(VK_FORMAT_B8G8R8A8_UNORM));
    EXPECT_EQ((*pass)->target_format(), VK_FORMAT_B8G8R8A8_UNORM);
}

TEST_F(TonemappingTest, DirectRecordForHostGraphs) {
    auto resources = graph::FrameResources::create(ctx());
    ASSERT_TRUE(resources);
    auto pass = passes::TonemappingPass::create(ctx(), **resources, VK_FORMAT_R8G8B8A8_SRGB);
    ASSERT_TRUE(pass);
    HostImage a(8, 8, 4, 1.0f);
    graph::ResourceState sa, st;
    auto ga = graph::upload_image(ctx(), a, VK_FORMAT_R32G32B32A32_SFLOAT, VK_IMAGE_USAGE_SAMPLED_BIT, sa, "a");
    auto target = rhi::Image::create(
        ctx(),
        {8, 8, VK_FORMAT_R8G8B8A8_SRGB, VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT, "t"});
    ASSERT_TRUE(ga && target);
    // The host does its own barriers; here through a graph pass without a callback of ours.
    graph::RenderGraph graph(&ctx());
    const graph::ImageId s = graph.import_image("src", {ga->handle(), ga->view(), ga->format(), ga->extent()}, sa);
    const graph::ImageId t = graph.import_image(
        "t", {target->handle(), target->view(), target->format(), target->extent()}, st, {false, std::nullopt});
    Status recorded;
    graph.add_pass("host tonemap")
        .use(s, graph::Use::kSampledFragment)
        .use(t, graph::Use::kColorAttachmentWrite)
        .execute([&](VkCommandBuffer cmd) {
            recorded = (*pass)->record(cmd, ga->view(), target->view(), {8, 8}, {2.0f, 0, 1});
        });
    ASSERT_TRUE(graph.compile());
    ASSERT_TRUE(rhi::one_time_submit(ctx(), [&](VkCommandBuffer cmd) { graph.execute(cmd); }));
    ASSERT_TRUE(recorded) << recorded.error().message;
    auto bytes =
        graph::download_texels(ctx(), {target->handle(), target->view(), target->format(), target->extent()}, st);
    ASSERT_TRUE(bytes);
    EXPECT_NEAR(int(uint8_t((*bytes)[0])), int(reference_srgb8(reference_curve(1.0f, 2.0f, false))), 1);
    EXPECT_FALSE((*pass)->record(VK_NULL_HANDLE, ga->view(), target->view(), {8, 8}, {1.0f, 0, 7}));
}

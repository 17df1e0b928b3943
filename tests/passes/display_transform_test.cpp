// The display transforms beyond the seed's ACES (tonemap_operators.h): CPU references against the
// published formulas, every operator on lavapipe (graphics sRGB, graphics UNORM and compute paths)
// within 1 LSB of its reference, monotonic grey ramps, operator switching across frames in flight,
// and dithering against banding.
#include <himalaya/graph/frame_resources.h>
#include <himalaya/graph/gpu_transfer.h>
#include <himalaya/passes/dither_noise.h>
#include <himalaya/passes/offscreen_tonemap.h>
#include <himalaya/passes/tonemap_operators.h>
#include <himalaya/passes/tonemapping_pass.h>
#include <himalaya/rhi/commands.h>

#include "passes/special_values_image.h"
#include "support/gpu_fixture.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <random>

using namespace himalaya;
using base::HostImage;
using passes::AgxLook;
using passes::Rgb;
using passes::TonemapOperator;
using passes::TonemapSettings;

namespace {

HostImage special_values_image() {
    return test::special_values_image(11, 3);
}

// A grey ramp from 0 to 64 (exposed), logarithmic above 1e-4.
HostImage grey_ramp(uint32_t width) {
    HostImage img(width, 1, 4, 1.0f);
    for (uint32_t x = 0; x < width; ++x) {
        const float v = x == 0 ? 0.0f : 1e-4f * std::pow(64.0f / 1e-4f, float(x) / float(width - 1));
        for (uint32_t c = 0; c < 3; ++c) img.at(x, 0, c) = v;
    }
    return img;
}

TonemapSettings make(TonemapOperator op, AgxLook look = AgxLook::kNone, float white = 4.0f) {
    TonemapSettings s;
    s.op = op;
    s.agx_look = look;
    s.reinhard_white = white;
    return s;
}

std::vector<TonemapSettings> all_settings() {
    std::vector<TonemapSettings> v;
    v.reserve(std::size(passes::kTonemapOperators) + 1);
    for (const TonemapOperator op : passes::kTonemapOperators) v.push_back(make(op));
    v.push_back(make(TonemapOperator::kAgx, AgxLook::kPunchy));
    v.push_back(make(TonemapOperator::kReinhard, AgxLook::kNone, 11.2f));
    return v;
}

std::string describe(const TonemapSettings& s) {
    std::string d = passes::tonemap_operator_name(s.op);
    if (s.agx_look == AgxLook::kPunchy) d += " (punchy)";
    if (s.op == TonemapOperator::kReinhard) d += " (white " + std::to_string(s.reinhard_white) + ")";
    return d;
}

}  // namespace

// --- GPU-free: the references themselves ---------------------------------------------------------

TEST(DisplayTransformReference, NamesRoundTripAndUnknownNamesListTheValidOnes) {
    for (const TonemapOperator op : passes::kTonemapOperators) {
        auto parsed = passes::parse_tonemap_operator(passes::tonemap_operator_name(op));
        ASSERT_TRUE(parsed);
        EXPECT_EQ(*parsed, op);
    }
    auto bad = passes::parse_tonemap_operator("bogus");
    ASSERT_FALSE(bad);
    EXPECT_EQ(bad.error().code, ErrorCode::kInvalidArgument);
    EXPECT_NE(bad.error().message.find("aces, aces-hill, agx, pbr-neutral, reinhard, none"), std::string::npos)
        << bad.error().message;
    EXPECT_FALSE(passes::parse_agx_look("golden"));
    EXPECT_FALSE(passes::validate(make(TonemapOperator::kReinhard, AgxLook::kNone, 0.0f)));
    EXPECT_FALSE(passes::validate(make(TonemapOperator::kReinhard, AgxLook::kNone, NAN)));
}

TEST(DisplayTransformReference, PbrNeutralFollowsTheKhronosFormulas) {
    // Below the start of compression (0.76) the curve only subtracts the toe offset: min < 0.08
    // subtracts min - 6.25 min^2, otherwise 0.04.
    Rgb a = passes::pbr_neutral_reference({0.5, 0.5, 0.5});
    EXPECT_NEAR(a.r, 0.46, 1e-12);
    Rgb b = passes::pbr_neutral_reference({0.05, 0.3, 0.6});
    const double off = 0.05 - 6.25 * 0.05 * 0.05;
    EXPECT_NEAR(b.r, 0.05 - off, 1e-12);
    EXPECT_NEAR(b.g, 0.3 - off, 1e-12);
    EXPECT_NEAR(b.b, 0.6 - off, 1e-12);
    // Above it: peak p = 2 - 0.04 compresses to 1 - 0.24^2 / (p + 0.24 - 0.76), then desaturation
    // towards the new peak by g = 1 - 1 / (0.15 (p - new_peak) + 1).
    Rgb c = passes::pbr_neutral_reference({2.0, 1.0, 0.5});
    const double p = 1.96;
    const double np = 1.0 - 0.24 * 0.24 / (p + 0.24 - 0.76);
    const double g = 1.0 - 1.0 / (0.15 * (p - np) + 1.0);
    auto expect = [&](double v) {
        const double s = (v - 0.04) * np / p;
        return s + (np - s) * g;
    };
    EXPECT_NEAR(c.r, expect(2.0), 1e-12);
    EXPECT_NEAR(c.g, expect(1.0), 1e-12);
    EXPECT_NEAR(c.b, expect(0.5), 1e-12);
    EXPECT_NEAR(c.r, np, 1e-12);  // the peak channel lands on the new peak
    // Huge values approach white.
    Rgb w = passes::pbr_neutral_reference({1e6, 1e6, 1e6});
    EXPECT_NEAR(w.g, 1.0, 1e-6);
}

TEST(DisplayTransformReference, KnownValuesOfTheOtherCurves) {
    // Hill: grey stays grey (both matrices' rows sum to ~1), so the value is the fitted curve of the
    // grey: (v (v + 0.0245786) - 0.000090537) / (v (0.983729 v + 0.432951) + 0.238081).
    const auto fit = [](double v) {
        return (v * (v + 0.0245786) - 0.000090537) / (v * (0.983729 * v + 0.4329510) + 0.238081);
    };
    const Rgb h = passes::aces_hill_reference({0.18, 0.18, 0.18});
    EXPECT_NEAR(h.g, fit(0.18), 1e-4);
    EXPECT_NEAR(h.g, 0.105591, 1e-5);
    EXPECT_NEAR(passes::aces_hill_reference({2.0, 2.0, 2.0}).r, 0.803562, 1e-5);
    EXPECT_EQ(passes::aces_hill_reference({100.0, 100.0, 100.0}).b, 1.0);  // clamped past ~60
    // AgX: mid grey sits at log position (log2 0.18 + 12.47393) / 16.5 = 10 / 16.5 of the sigmoid;
    // 0 gives black, 1e4 white.
    const double t = (std::log2(0.18) + 12.47393) / 16.499999;
    const double sig = 15.5 * std::pow(t, 6) - 40.14 * std::pow(t, 5) + 31.96 * std::pow(t, 4) -
                       6.868 * std::pow(t, 3) + 0.4298 * t * t + 0.1191 * t - 0.00232;
    const Rgb a = passes::agx_reference({0.18, 0.18, 0.18}, AgxLook::kNone);
    // Grey stays grey through inset/outset (their rows sum to 1 within 1e-6 of each other).
    EXPECT_NEAR(a.g, std::pow(sig * (1.19687900512017 - 0.0980208811401368 - 0.0990297440797205), 2.2), 2e-3);
    EXPECT_NEAR(passes::agx_reference({0.0, 0.0, 0.0}, AgxLook::kNone).g, 0.0, 1e-4);
    EXPECT_GT(passes::agx_reference({1e4, 1e4, 1e4}, AgxLook::kNone).g, 0.97);
    // Punchy raises contrast: darker below mid grey... and more saturated.
    const Rgb p = passes::agx_reference({0.18, 0.18, 0.18}, AgxLook::kPunchy);
    EXPECT_LT(p.g, a.g);
    // Reinhard extended: white maps to 1, x = 1 with w = 4 to (1 + 1/16) / 2.
    EXPECT_NEAR(passes::reinhard_reference({4.0, 4.0, 4.0}, 4.0).r, 1.0, 1e-12);
    EXPECT_NEAR(passes::reinhard_reference({1.0, 1.0, 1.0}, 4.0).r, (1.0 + 1.0 / 16.0) / 2.0, 1e-12);
    // The seed's curve is unchanged.
    EXPECT_NEAR(passes::aces_narkowicz_reference({1.0, 1.0, 1.0}).r, 2.54 / 3.16, 1e-12);
}

TEST(DisplayTransformReference, GreyRampsAreMonotonicPerChannel) {
    for (const TonemapSettings& s : all_settings()) {
        Rgb last{-1.0, -1.0, -1.0};
        for (int i = 0; i <= 4000; ++i) {
            const double v = i == 0 ? 0.0 : 1e-5 * std::pow(1e5 / 1e-5, i / 4000.0);
            const Rgb y = passes::tonemap_reference({v, v, v}, 1.0, s);
            ASSERT_GE(y.r, last.r - 1e-12) << describe(s) << " at " << v;
            ASSERT_GE(y.g, last.g - 1e-12) << describe(s) << " at " << v;
            ASSERT_GE(y.b, last.b - 1e-12) << describe(s) << " at " << v;
            ASSERT_LE(y.g, 1.0);
            last = y;
        }
    }
}

TEST(DitherNoise, BlueNoiseRanksAreAPermutationWithLittleLowFrequencyEnergy) {
    const uint32_t n = passes::kDitherNoiseSize, count = n * n;
    const std::vector<uint32_t> rank = passes::void_and_cluster_ranks(n, 7);
    ASSERT_EQ(rank.size(), count);
    std::vector<uint32_t> sorted = rank;
    std::sort(sorted.begin(), sorted.end());
    for (uint32_t i = 0; i < count; ++i) ASSERT_EQ(sorted[i], i);
    // Means of 8x8 blocks of the uniform values: white noise would give a variance of 1/12/64.
    double sum = 0.0, sum2 = 0.0;
    for (uint32_t by = 0; by < n; by += 8) {
        for (uint32_t bx = 0; bx < n; bx += 8) {
            double m = 0.0;
            for (uint32_t y = by; y < by + 8; ++y) {
                for (uint32_t x = bx; x < bx + 8; ++x) m += (rank[y * n + x] + 0.5) / count;
            }
            m /= 64.0;
            sum += m;
            sum2 += m * m;
        }
    }
    const double blocks = double(count) / 64.0;
    const double variance = sum2 / blocks - (sum / blocks) * (sum / blocks);
    EXPECT_LT(variance, 0.1 * (1.0 / 12.0 / 64.0));
    // The texture: a triangular PDF on (-1, 1) per channel, symmetric, mean 0, alpha 255.
    const std::span<const uint8_t> texels = passes::dither_noise_rgba8();
    ASSERT_EQ(texels.size(), size_t(count) * 4);
    for (int c = 0; c < 3; ++c) {
        double mean = 0.0, var = 0.0;
        int inner = 0;
        for (uint32_t i = 0; i < count; ++i) {
            const double v = texels[i * 4 + c] * 2.0 / 255.0 - 1.0;
            ASSERT_LT(std::abs(v), 1.0);
            mean += v;
            var += v * v;
            inner += std::abs(v) < 0.5 ? 1 : 0;
            ASSERT_EQ(texels[i * 4 + 3], 255);
        }
        EXPECT_NEAR(mean / count, 0.0, 1e-3);
        EXPECT_NEAR(var / count, 1.0 / 6.0, 2e-3);       // variance of the triangular PDF
        EXPECT_NEAR(double(inner) / count, 0.75, 2e-3);  // P(|n| < 1/2) = 3/4
    }
    EXPECT_NEAR(passes::triangular_from_rank(0, 2), -passes::triangular_from_rank(1, 2), 1e-15);
}

// --- GPU -----------------------------------------------------------------------------------------

class DisplayTransformTest : public test::GpuTest {
protected:
    // Runs `settings` over `src` into `target_format` through `path`; returns the 8-bit output.
    std::vector<uint8_t> run(const HostImage& src, VkFormat source_format, VkFormat target_format,
                             passes::TonemapPath path, const TonemapSettings& settings, float exposure) {
        auto resources = graph::FrameResources::create(ctx());
        EXPECT_TRUE(resources);
        if (!resources) return {};
        auto pass = passes::TonemappingPass::create(ctx(), **resources, target_format, path, settings);
        EXPECT_TRUE(pass) << pass.error().message;
        if (!pass) return {};
        graph::ResourceState state;
        auto gpu = graph::upload_image(ctx(), src, source_format, VK_IMAGE_USAGE_SAMPLED_BIT, state, "source");
        EXPECT_TRUE(gpu);
        if (!gpu) return {};
        auto out =
            passes::tonemap_offscreen(ctx(), **resources, **pass,
                                      {gpu->handle(), gpu->view(), source_format, gpu->extent()}, state, {exposure, 0});
        EXPECT_TRUE(out) << out.error().message;
        return out ? *out : std::vector<uint8_t>{};
    }

    void check_against_reference(VkFormat target_format, passes::TonemapPath path) {
        const HostImage src = special_values_image();
        for (const TonemapSettings& s : all_settings()) {
            for (const float ev : {-3.0f, 0.0f, 3.0f}) {
                const float exposure = graph::exposure_from_ev(ev);
                const std::vector<uint8_t> out =
                    run(src, VK_FORMAT_R32G32B32A32_SFLOAT, target_format, path, s, exposure);
                ASSERT_EQ(out.size(), src.pixel_count() * 4);
                int worst = 0;
                for (size_t i = 0; i < src.pixel_count(); ++i) {
                    const Rgb in{src.pixels[i * 4], src.pixels[i * 4 + 1], src.pixels[i * 4 + 2]};
                    const Rgb want = passes::tonemap_reference(in, exposure, s);
                    const double w[3] = {want.r, want.g, want.b};
                    for (int c = 0; c < 3; ++c) {
                        const int diff = std::abs(int(out[i * 4 + c]) - int(passes::srgb8_reference(w[c])));
                        worst = std::max(worst, diff);
                        ASSERT_LE(diff, 1) << describe(s) << " pixel " << i << " channel " << c << " input (" << in.r
                                           << ", " << in.g << ", " << in.b << ") ev " << ev << " got "
                                           << int(out[i * 4 + c]) << " want " << int(passes::srgb8_reference(w[c]));
                    }
                    ASSERT_EQ(out[i * 4 + 3], 255);
                }
                EXPECT_LE(worst, 1);
            }
        }
    }
};

TEST_F(DisplayTransformTest, EveryOperatorMatchesItsReferenceOnSrgbTargets) {
    check_against_reference(VK_FORMAT_R8G8B8A8_SRGB, passes::TonemapPath::kGraphics);
}

TEST_F(DisplayTransformTest, EveryOperatorMatchesItsReferenceOnUnormTargets) {
    check_against_reference(VK_FORMAT_R8G8B8A8_UNORM, passes::TonemapPath::kGraphics);
}

TEST_F(DisplayTransformTest, EveryOperatorMatchesItsReferenceOnTheComputePath) {
    const passes::OffscreenTonemapTarget target = passes::preferred_offscreen_target(ctx());
    ASSERT_EQ(target.path, passes::TonemapPath::kCompute);
    check_against_reference(target.format, target.path);
}

TEST_F(DisplayTransformTest, ComputeRowsPerInvocationChangeNothingButTheSpeed) {
    // HIMALAYA_TONEMAP_ROWS (a benchmark knob): every allowed value writes the same bytes, on an odd
    // size whose last workgroup is partly outside; another value is refused with the allowed ones.
    const passes::OffscreenTonemapTarget compute = passes::preferred_offscreen_target(ctx());
    ASSERT_EQ(compute.path, passes::TonemapPath::kCompute);
    HostImage src(37, 75, 4, 1.0f);
    for (uint32_t y = 0; y < src.height; ++y) {
        for (uint32_t x = 0; x < src.width; ++x) {
            for (uint32_t c = 0; c < 3; ++c) src.at(x, y, c) = 0.01f * float((x * 7 + y * 3 + c * 11) % 97);
        }
    }
    TonemapSettings s = make(TonemapOperator::kAgx);
    s.dither = true;
    const std::vector<uint8_t> want = run(src, VK_FORMAT_R32G32B32A32_SFLOAT, compute.format, compute.path, s, 1.0f);
    ASSERT_EQ(want.size(), src.pixel_count() * 4);
    for (const char* rows : {"1", "4", "8"}) {
        setenv("HIMALAYA_TONEMAP_ROWS", rows, 1);
        const std::vector<uint8_t> got = run(src, VK_FORMAT_R32G32B32A32_SFLOAT, compute.format, compute.path, s, 1.0f);
        unsetenv("HIMALAYA_TONEMAP_ROWS");
        EXPECT_EQ(got, want) << rows;
    }
    auto resources = graph::FrameResources::create(ctx());
    ASSERT_TRUE(resources);
    setenv("HIMALAYA_TONEMAP_ROWS", "3", 1);
    auto refused = passes::TonemappingPass::create(ctx(), **resources, compute.format, compute.path, s);
    auto graphics =
        passes::TonemappingPass::create(ctx(), **resources, VK_FORMAT_R8G8B8A8_SRGB, passes::TonemapPath::kGraphics, s);
    unsetenv("HIMALAYA_TONEMAP_ROWS");
    EXPECT_TRUE(graphics) << "the graphics path ignores HIMALAYA_TONEMAP_ROWS";
    ASSERT_FALSE(refused);
    EXPECT_EQ(refused.error().code, ErrorCode::kInvalidArgument);
    EXPECT_EQ(refused.error().message, "HIMALAYA_TONEMAP_ROWS must be 1, 2, 4 or 8, not '3'");
}

TEST_F(DisplayTransformTest, GreyRampsAreMonotonicOnTheGpu) {
    const HostImage ramp = grey_ramp(1024);
    const passes::OffscreenTonemapTarget target = passes::preferred_offscreen_target(ctx());
    for (const TonemapSettings& s : all_settings()) {
        for (const auto& [format, path] : {std::pair{VK_FORMAT_R8G8B8A8_SRGB, passes::TonemapPath::kGraphics},
                                           std::pair{target.format, target.path}}) {
            const std::vector<uint8_t> out = run(ramp, VK_FORMAT_R32G32B32A32_SFLOAT, format, path, s, 1.0f);
            ASSERT_EQ(out.size(), size_t(ramp.width) * 4);
            for (uint32_t x = 1; x < ramp.width; ++x) {
                for (int c = 0; c < 3; ++c) {
                    ASSERT_GE(out[x * 4 + c], out[(x - 1) * 4 + c]) << describe(s) << " x " << x << " channel " << c;
                }
            }
            EXPECT_EQ(out[0], 0) << describe(s);
            EXPECT_GE(out[(ramp.width - 1) * 4 + 1], 240) << describe(s);  // 64 is near white for all
        }
    }
}

TEST_F(DisplayTransformTest, SwitchingOperatorsAcrossFramesInFlightBuildsEachPipelineOnce) {
    auto resources = graph::FrameResources::create(ctx());
    ASSERT_TRUE(resources);
    auto pass = passes::TonemappingPass::create(ctx(), **resources, VK_FORMAT_R8G8B8A8_SRGB);
    ASSERT_TRUE(pass);
    EXPECT_EQ((*pass)->pipeline_builds(), 1u);
    HostImage a(16, 16, 4, 0.5f);
    graph::ResourceState sa, st;
    auto ga = graph::upload_image(ctx(), a, VK_FORMAT_R32G32B32A32_SFLOAT, VK_IMAGE_USAGE_SAMPLED_BIT, sa, "a");
    auto target = rhi::Image::create(
        ctx(),
        {16, 16, VK_FORMAT_R8G8B8A8_SRGB, VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT, "t"});
    ASSERT_TRUE(ga && target);
    auto ring = rhi::FrameRing::create(ctx());
    ASSERT_TRUE(ring);
    graph::RenderGraph graph(&ctx());
    const std::vector<TonemapSettings> sequence = all_settings();
    TonemapSettings last;
    float last_exposure = 1.0f;
    for (int frame = 0; frame < 3 * int(sequence.size()); ++frame) {
        auto cmd = ring->begin();
        ASSERT_TRUE(cmd);
        const uint32_t slot = ring->frame_index();
        last = sequence[size_t(frame) % sequence.size()];
        ASSERT_TRUE((*pass)->set_settings(last));
        last_exposure = graph::exposure_from_ev(float(frame % 5) - 2.0f);
        graph::GlobalUniforms globals;
        globals.camera_position_and_exposure.w = last_exposure;
        (*resources)->update_globals(slot, globals);
        graph.reset();
        graph::FrameContext fc;
        (*resources)->fill(fc, slot);
        fc.hdr_color = graph.import_image("src", {ga->handle(), ga->view(), ga->format(), ga->extent()}, sa);
        fc.target = graph.import_image("target", {target->handle(), target->view(), target->format(), target->extent()},
                                       st, {false, std::nullopt});
        (*pass)->record(graph, fc);
        ASSERT_TRUE(graph.compile());
        graph.execute(*cmd);
        ASSERT_TRUE(ring->submit());
    }
    ASSERT_TRUE(ctx().wait_idle());
    // One pipeline per operator, built when first selected; looks, white points and exposure
    // changes build nothing.
    EXPECT_EQ((*pass)->pipeline_builds(), passes::kTonemapOperators.size());
    auto bytes =
        graph::download_texels(ctx(), {target->handle(), target->view(), target->format(), target->extent()}, st);
    ASSERT_TRUE(bytes);
    const Rgb want = passes::tonemap_reference({0.5, 0.5, 0.5}, last_exposure, last);
    EXPECT_NEAR(int(uint8_t((*bytes)[0])), int(passes::srgb8_reference(want.r)), 1) << describe(last);
    // Bad settings are refused and change nothing.
    EXPECT_FALSE((*pass)->set_settings(make(TonemapOperator::kReinhard, AgxLook::kNone, -1.0f)));
    EXPECT_EQ((*pass)->settings(), last);
}

namespace {

// Longest run of consecutive columns whose 8-bit value, averaged over all rows, is identical: the
// width of the widest visible band of a horizontal gradient.
uint32_t widest_band(const std::vector<uint8_t>& rgba, uint32_t width, uint32_t height, int channel) {
    std::vector<double> mean(width, 0.0);
    for (uint32_t y = 0; y < height; ++y) {
        for (uint32_t x = 0; x < width; ++x) mean[x] += rgba[(size_t(y) * width + x) * 4 + channel];
    }
    uint32_t widest = 1, run = 1;
    for (uint32_t x = 1; x < width; ++x) {
        run = mean[x] == mean[x - 1] ? run + 1 : 1;
        widest = std::max(widest, run);
    }
    return widest;
}

}  // namespace

TEST_F(DisplayTransformTest, DitheringRemovesBandsFromASmoothGradient) {
    // A dark, slow gradient: 512 columns over ~12 8-bit steps, 64 rows.
    HostImage grad(512, 64, 4, 1.0f);
    for (uint32_t y = 0; y < grad.height; ++y) {
        for (uint32_t x = 0; x < grad.width; ++x) {
            const float v = 0.02f + 0.01f * float(x) / float(grad.width - 1);
            for (uint32_t c = 0; c < 3; ++c) grad.at(x, y, c) = v;
        }
    }
    const passes::OffscreenTonemapTarget compute = passes::preferred_offscreen_target(ctx());
    for (const auto& [format, path] : {std::pair{VK_FORMAT_R8G8B8A8_SRGB, passes::TonemapPath::kGraphics},
                                       std::pair{VK_FORMAT_R8G8B8A8_UNORM, passes::TonemapPath::kGraphics},
                                       std::pair{compute.format, compute.path}}) {
        // AgX into UNORM targets dithers on its own shortcut (tonemap_sdr in tonemap_pass.glsl).
        for (const TonemapOperator op : {TonemapOperator::kNone, TonemapOperator::kAgx}) {
            SCOPED_TRACE(passes::tonemap_operator_name(op));
            TonemapSettings s = make(op);
            s.dither = false;
            const std::vector<uint8_t> plain = run(grad, VK_FORMAT_R32G32B32A32_SFLOAT, format, path, s, 1.0f);
            s.dither = true;
            const std::vector<uint8_t> dithered = run(grad, VK_FORMAT_R32G32B32A32_SFLOAT, format, path, s, 1.0f);
            ASSERT_EQ(plain.size(), grad.pixel_count() * 4);
            ASSERT_EQ(dithered.size(), grad.pixel_count() * 4);
            constexpr uint32_t kMaxBand = 8;
            for (int c = 0; c < 3; ++c) {
                EXPECT_GT(widest_band(plain, grad.width, grad.height, c), 3 * kMaxBand) << "format " << format;
                EXPECT_LE(widest_band(dithered, grad.width, grad.height, c), kMaxBand) << "format " << format;
            }
            // The noise stays within one 8-bit step of the undithered value and keeps the mean.
            double sum_plain = 0.0, sum_dithered = 0.0;
            for (size_t i = 0; i < plain.size(); ++i) {
                if (i % 4 == 3) continue;
                ASSERT_LE(std::abs(int(plain[i]) - int(dithered[i])), 1) << "byte " << i;
                sum_plain += plain[i];
                sum_dithered += dithered[i];
            }
            EXPECT_NEAR(sum_dithered / sum_plain, 1.0, 0.01);
            // Exact black and white are never dithered (AgX's curve ends just below white).
            if (op != TonemapOperator::kNone) continue;
            HostImage flat(32, 8, 4, 0.0f);
            for (uint32_t y = 4; y < 8; ++y) {
                for (uint32_t x = 0; x < 32; ++x) {
                    for (uint32_t c = 0; c < 3; ++c) flat.at(x, y, c) = 100.0f;
                }
            }
            const std::vector<uint8_t> ends = run(flat, VK_FORMAT_R32G32B32A32_SFLOAT, format, path, s, 1.0f);
            ASSERT_EQ(ends.size(), flat.pixel_count() * 4);
            for (size_t i = 0; i < flat.pixel_count(); ++i) {
                EXPECT_EQ(ends[i * 4], i < flat.pixel_count() / 2 ? 0 : 255) << i;
            }
        }
    }
}

TEST_F(DisplayTransformTest, TemporalDitherMovesTheNoiseEveryFrame) {
    // A dark gradient on the compute path: with temporal dithering each recorded frame has other
    // noise, every frame stays within one step of the undithered value, and the average of 16
    // frames approaches the exact (unquantized) code value; without it every frame is the same.
    HostImage grad(128, 32, 4, 1.0f);
    for (uint32_t y = 0; y < grad.height; ++y) {
        for (uint32_t x = 0; x < grad.width; ++x) {
            for (uint32_t c = 0; c < 3; ++c) grad.at(x, y, c) = 0.02f + 0.01f * float(x) / float(grad.width - 1);
        }
    }
    const passes::OffscreenTonemapTarget target = passes::preferred_offscreen_target(ctx());
    TonemapSettings s = make(TonemapOperator::kNone);
    const std::vector<uint8_t> plain = run(grad, VK_FORMAT_R32G32B32A32_SFLOAT, target.format, target.path, s, 1.0f);
    ASSERT_EQ(plain.size(), grad.pixel_count() * 4);
    auto resources = graph::FrameResources::create(ctx());
    ASSERT_TRUE(resources);
    graph::ResourceState state;
    auto gpu =
        graph::upload_image(ctx(), grad, VK_FORMAT_R32G32B32A32_SFLOAT, VK_IMAGE_USAGE_SAMPLED_BIT, state, "grad");
    ASSERT_TRUE(gpu);
    const graph::ImportedImage source{gpu->handle(), gpu->view(), gpu->format(), gpu->extent()};
    for (const bool temporal : {false, true}) {
        s.dither = true;
        s.temporal_dither = temporal;
        auto pass = passes::TonemappingPass::create(ctx(), **resources, target.format, target.path, s);
        ASSERT_TRUE(pass);
        constexpr int kFrames = 16;
        std::vector<std::vector<uint8_t>> frames;
        for (int f = 0; f < kFrames; ++f) {
            auto out = passes::tonemap_offscreen(ctx(), **resources, **pass, source, state, {1.0f, 0});
            ASSERT_TRUE(out) << out.error().message;
            ASSERT_EQ(out->size(), plain.size());
            for (size_t i = 0; i < plain.size(); ++i) ASSERT_LE(std::abs(int(plain[i]) - int((*out)[i])), 1) << i;
            frames.push_back(std::move(*out));
        }
        if (!temporal) {
            for (int f = 1; f < kFrames; ++f) EXPECT_EQ(frames[f], frames[0]) << "frame " << f;
            continue;
        }
        for (int f = 1; f < kFrames; ++f) EXPECT_NE(frames[f], frames[f - 1]) << "frame " << f;
        double error_average = 0.0, error_single = 0.0;
        for (uint32_t x = 0; x < grad.width; ++x) {
            const double exact = base::srgb_encode(grad.at(x, 0, 0)) * 255.0;
            for (uint32_t y = 0; y < grad.height; ++y) {
                const size_t i = (size_t(y) * grad.width + x) * 4;
                double sum = 0.0;
                for (const std::vector<uint8_t>& frame : frames) sum += frame[i];
                error_average += std::abs(sum / kFrames - exact);
                error_single += std::abs(frames[0][i] - exact);
            }
        }
        error_average /= double(grad.pixel_count());
        error_single /= double(grad.pixel_count());
        EXPECT_LT(error_average, 0.5 * error_single) << "single frame " << error_single << " LSB";
    }
}

TEST_F(DisplayTransformTest, HdrOutputsMatchTheirReferences) {
    // PQ (HDR10) into R16G16B16A16_UNORM and scRGB into R16G16B16A16_SFLOAT, graphics and compute paths.
    const HostImage src = special_values_image();
    for (const passes::OutputTransform output : {passes::OutputTransform::kPq, passes::OutputTransform::kScRgb}) {
        for (const TonemapOperator op : {TonemapOperator::kNone, TonemapOperator::kAgx, TonemapOperator::kAces}) {
            TonemapSettings s = make(op);
            s.output = output;
            s.paper_white_nits = 250.0f;
            s.dither = true;  // never applied to HDR outputs
            const passes::OffscreenTonemapTarget preferred = passes::preferred_offscreen_target(ctx(), output);
            ASSERT_EQ(preferred.path, passes::TonemapPath::kCompute);  // lavapipe stores to both formats
            for (const passes::TonemapPath path : {passes::TonemapPath::kGraphics, passes::TonemapPath::kCompute}) {
                const passes::OffscreenTonemapTarget target{path, preferred.format};
                const std::vector<uint8_t> out =
                    run(src, VK_FORMAT_R32G32B32A32_SFLOAT, target.format, target.path, s, 2.0f);
                ASSERT_EQ(out.size(), src.pixel_count() * 8);
                auto decoded = graph::unpack_texels(reinterpret_cast<const std::byte*>(out.data()), src.width,
                                                    src.height, target.format);
                std::vector<double> got(src.pixel_count() * 4);
                if (output == passes::OutputTransform::kPq) {
                    for (size_t i = 0; i < got.size(); ++i) {
                        got[i] = double(reinterpret_cast<const uint16_t*>(out.data())[i]) / 65535.0;
                    }
                } else {
                    ASSERT_TRUE(decoded) << decoded.error().message;
                    for (size_t i = 0; i < got.size(); ++i) got[i] = decoded->pixels[i];
                }
                for (size_t i = 0; i < src.pixel_count(); ++i) {
                    const Rgb want = passes::tonemap_hdr_reference(
                        {src.pixels[i * 4], src.pixels[i * 4 + 1], src.pixels[i * 4 + 2]}, 2.0, s);
                    const double w[3] = {want.r, want.g, want.b};
                    for (int c = 0; c < 3; ++c) {
                        const double tol =
                            output == passes::OutputTransform::kPq ? 4.0 / 65535.0 : 2e-3 * std::max(1.0, w[c]);
                        ASSERT_NEAR(got[i * 4 + c], w[c], tol)
                            << describe(s) << " output " << int(output) << " path " << int(path) << " pixel " << i
                            << " channel " << c << " input " << src.pixels[i * 4 + c];
                    }
                }
            }
        }
    }
    // PQ reference points: 0 nits -> 0, 100 nits -> 0.508, 10000 nits -> 1 (SMPTE ST 2084 tables).
    EXPECT_NEAR(passes::pq_encode_reference(0.0), 7.3e-7, 1e-6);
    EXPECT_NEAR(passes::pq_encode_reference(100.0), 0.5081, 1e-3);
    EXPECT_NEAR(passes::pq_encode_reference(10000.0), 1.0, 1e-9);
    // LUT transforms refuse HDR outputs; the compute path refuses formats it has no shader for.
    auto resources = graph::FrameResources::create(ctx());
    ASSERT_TRUE(resources);
    TonemapSettings pq = make(TonemapOperator::kNone);
    pq.output = passes::OutputTransform::kPq;
    EXPECT_FALSE(passes::TonemappingPass::create(ctx(), **resources, VK_FORMAT_R8G8B8A8_SRGB,
                                                 passes::TonemapPath::kCompute, pq));
    pq.op = TonemapOperator::kLut;
    pq.lut = std::make_shared<const passes::DisplayLut>(passes::make_shaper_display_lut(4));
    EXPECT_FALSE(passes::validate(pq));
}

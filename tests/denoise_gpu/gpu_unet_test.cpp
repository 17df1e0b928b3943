// The GPU UNet (portable path) against the CPU `unet` backend on synthetic weights: unet,
// unet_small, unet_large; 9, 6 and 3 inputs; HDR with GPU autoexposure and with input_scale;
// LDR and sRGB; odd sizes; NaN/Inf inputs; in place. Pass rule: OIDN's --ref criterion
// (oidn-compat.md §7.7). Also the arena planner, GPU-free.
#include <himalaya/base/half.h>
#include <himalaya/denoise/gpu/arena_plan.h>
#include <himalaya/denoise/gpu/coopmat_peak.h>
#include <himalaya/denoise/gpu/gpu_unet.h>
#include <himalaya/denoise/gpu/gpu_unet_denoiser.h>
#include <himalaya/denoise/unet/unet_denoiser.h>
#include <himalaya/denoise/unet/unet_synthetic.h>
#include <himalaya/graph/gpu_transfer.h>
#include <himalaya/rhi/commands.h>

#include "support/gpu_fixture.h"
#include "support/packed_run.h"
#include "support/ref_rule.h"
#include "support/test_paths.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <tuple>
#include <vector>

namespace himalaya::denoise {
namespace {

struct Case {
    const char* variant = "unet";
    uint32_t channels = 9;
    uint32_t width = 67;
    uint32_t height = 45;
    bool hdr = true;
    bool srgb = false;
    float input_scale = std::numeric_limits<float>::quiet_NaN();
    size_t special = 0;     // pixels set to NaN, +-Inf, negatives, huge values in each input
    bool in_place = false;  // output = color buffer
    bool half = false;      // every image RGBA fp16 (the engine's aux and denoised images)
    GpuUnetKernel kernel = GpuUnetKernel::kPortable;
    const char* rows = nullptr;  // fast path: HIMALAYA_GPU_UNET_ROWS / _NF tuning overrides
    const char* nf = nullptr;
    const char* subpixel =
        nullptr;                    // HIMALAYA_GPU_UNET_SUBPIXEL ("0": the upsample through the loads, "1": decomposed)
    const char* weights = nullptr;  // a file of the shipped weights/ (trained) instead of synthetic ones
    std::vector<float>* gpu_output = nullptr;  // receives the GPU's image (RGBA fp32)
};

// RGBA fp32 images, smooth structure plus noise, HDR range when asked.
struct Inputs {
    std::vector<float> color, albedo, normal;
};

Inputs make_inputs(const Case& c) {
    std::mt19937 rng(1234);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    const size_t n = size_t(c.width) * c.height * 4;
    Inputs in{std::vector<float>(n), std::vector<float>(n), std::vector<float>(n)};
    for (uint32_t y = 0; y < c.height; ++y) {
        for (uint32_t x = 0; x < c.width; ++x) {
            const size_t p = (size_t(y) * c.width + x) * 4;
            const float base = 0.5f + 0.4f * std::sin(0.21f * float(x)) * std::cos(0.17f * float(y));
            for (uint32_t k = 0; k < 3; ++k) {
                float v = base * (0.6f + 0.8f * u(rng));
                if (c.hdr) v *= (x > c.width / 2 ? 8.0f : 1.0f) * (y % 7 == 0 ? 20.0f : 1.0f);
                in.color[p + k] = v;
                in.albedo[p + k] = 0.2f + 0.6f * u(rng);
                in.normal[p + k] = 2.0f * u(rng) - 1.0f;
            }
            in.color[p + 3] = in.albedo[p + 3] = in.normal[p + 3] = 1.0f;
        }
    }
    if (c.special > 0) {
        const float nan = std::numeric_limits<float>::quiet_NaN();
        const float inf = std::numeric_limits<float>::infinity();
        const float values[] = {nan, inf, -inf, -3.0f, 1e30f, 3e38f};
        for (size_t i = 0; i < c.special; ++i) {
            const size_t p = (size_t(rng()) % (n / 4)) * 4 + rng() % 3;
            in.color[p] = values[i % 6];
            in.albedo[(p + 8) % n] = values[(i + 1) % 6];
            in.normal[(p + 16) % n] = values[(i + 2) % 6];
        }
    }
    return in;
}

using LayoutInputs = test::LayoutInputs<Inputs, GpuUnetRequest>;
LayoutInputs layout_inputs(uint32_t width, uint32_t height) {
    return LayoutInputs(make_inputs(Case{.width = width, .height = height}), width, height);
}

HostImageView view_of(std::vector<float>& v, const Case& c) {
    HostImageView view;
    view.data = v.data();
    view.format = PixelFormat::kFloat4;
    view.width = c.width;
    view.height = c.height;
    return view;
}

using test::ref_compare;
using test::RefResult;

// The GPU stores activations in fp16 (the CPU in fp32). With synthetic He-scaled weights every
// layer passes the rounding on at full gain: measured 1.3e-4 to 3.5e-3 mean relErr over the cases
// below (docs/gpu-unet.md, "Accuracy"), against OIDN's 0.003 for trained weights. An indexing or
// fusion bug gives 0.1 or more, and outliers.
constexpr double kSyntheticMeanRel = 0.005;

class GpuUnetTest : public test::GpuTest {
protected:
    // Runs one case on the CPU and the GPU and checks the --ref rule.
    void check(const Case& c) {
        const auto dir = test::output_dir();
        const auto weights =
            c.weights ? std::filesystem::path(HIMALAYA_SOURCE_DIR) / "weights" / c.weights : dir / "weights.tza";
        if (!c.weights) {
            const Status written = write_synthetic_unet_weights(weights, c.variant, c.channels, 11);
            ASSERT_TRUE(written) << written.error().message;
        }
        Inputs in = make_inputs(c);
        if (c.half) {  // the CPU reference sees exactly the fp16 values the GPU reads
            for (std::vector<float>* v : {&in.color, &in.albedo, &in.normal})
                for (float& f : *v) f = base::half_to_float(base::float_to_half(f));
        }

        // CPU reference.
        UnetDenoiserOptions options;
        options.weights = weights;
        options.threads = 2;
        auto cpu = UnetDenoiser::create(options);
        ASSERT_TRUE(cpu) << cpu.error().message;
        std::vector<float> expected(in.color.size(), -1.0f);
        DenoiseRequest request;
        request.color = view_of(in.color, c);
        if (c.channels >= 6) request.albedo = view_of(in.albedo, c);
        if (c.channels == 9) request.normal = view_of(in.normal, c);
        request.output = view_of(expected, c);
        request.hdr = c.hdr;
        request.srgb = c.srgb;
        request.input_scale = c.input_scale;
        const Status cpu_status = (*cpu)->denoise(request, {});
        ASSERT_TRUE(cpu_status) << cpu_status.error().message;

        // GPU.
        auto network = UnetNetwork::load(weights);
        ASSERT_TRUE(network) << network.error().message;
        // The tuning overrides are read when the kernel is created.
        if (c.rows) setenv("HIMALAYA_GPU_UNET_ROWS", c.rows, 1);
        if (c.nf) setenv("HIMALAYA_GPU_UNET_NF", c.nf, 1);
        if (c.subpixel)
            setenv("HIMALAYA_GPU_UNET_SUBPIXEL", c.subpixel, 1);
        else
            unsetenv("HIMALAYA_GPU_UNET_SUBPIXEL");
        auto gpu = GpuUnet::create(ctx(), std::make_shared<const UnetNetwork>(std::move(*network)), c.kernel);
        unsetenv("HIMALAYA_GPU_UNET_ROWS");
        unsetenv("HIMALAYA_GPU_UNET_NF");
        unsetenv("HIMALAYA_GPU_UNET_SUBPIXEL");
        ASSERT_TRUE(gpu) << gpu.error().message;
        // Sub-pixel decomposition: the portable kernel's default, not the fast path's.
        EXPECT_EQ((*gpu)->subpixel(),
                  c.subpixel ? std::string(c.subpixel) != "0" : c.kernel == GpuUnetKernel::kPortable);
        EXPECT_STREQ((*gpu)->kernel_name(), c.kernel == GpuUnetKernel::kCoopmatEmulated ? "coopmat-emulated"
                                            : c.kernel == GpuUnetKernel::kCoopmatAcc16Emulated
                                                ? "coopmat-acc16-emulated"
                                                : "portable");
        const VkDeviceSize bytes = in.color.size() * (c.half ? sizeof(uint16_t) : sizeof(float));
        auto upload = [&](const std::vector<float>& data, rhi::MemoryUsage memory) {
            auto buffer = rhi::Buffer::create(ctx(), {bytes, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, memory, "test image"});
            EXPECT_TRUE(buffer);
            if (c.half) {
                auto* dst = static_cast<uint16_t*>(buffer->mapped());
                for (size_t i = 0; i < data.size(); ++i) dst[i] = base::float_to_half(data[i]);
            } else {
                std::memcpy(buffer->mapped(), data.data(), bytes);
            }
            EXPECT_TRUE(buffer->flush());
            return std::move(*buffer);
        };
        rhi::Buffer color = upload(in.color, c.in_place ? rhi::MemoryUsage::kGpuToCpu : rhi::MemoryUsage::kCpuToGpu);
        rhi::Buffer albedo = upload(in.albedo, rhi::MemoryUsage::kCpuToGpu);
        rhi::Buffer normal = upload(in.normal, rhi::MemoryUsage::kCpuToGpu);
        rhi::Buffer output;
        if (!c.in_place) output = upload(std::vector<float>(in.color.size(), -1.0f), rhi::MemoryUsage::kGpuToCpu);
        graph::ResourceState states[4];
        GpuUnetRequest req;
        req.color = {color.handle(), bytes, 0, 0, &states[0], c.half};
        if (c.channels >= 6) req.albedo = {albedo.handle(), bytes, 0, 0, &states[1], c.half};
        if (c.channels == 9) req.normal = {normal.handle(), bytes, 0, 0, &states[2], c.half};
        req.output = c.in_place ? req.color : GpuUnetImage{output.handle(), bytes, 0, 0, &states[3], c.half};
        req.width = c.width;
        req.height = c.height;
        req.hdr = c.hdr;
        req.srgb = c.srgb;
        req.input_scale = c.input_scale;
        graph::RenderGraph graph(&ctx());
        const Status added = (*gpu)->add_passes(graph, req);
        ASSERT_TRUE(added) << added.error().message;
        const graph::BufferId out_id = graph.import_buffer("test output", req.output.buffer, bytes, *req.output.state);
        graph.add_pass("test readback").use(out_id, graph::Use::kHostRead);
        ASSERT_TRUE(graph.compile());
        const auto start = std::chrono::steady_clock::now();
        const Status submitted = rhi::one_time_submit(ctx(), [&](VkCommandBuffer cmd) { graph.execute(cmd); });
        ASSERT_TRUE(submitted) << submitted.error().message;
        const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        const rhi::Buffer& out = c.in_place ? color : output;
        ASSERT_TRUE(out.invalidate());
        std::vector<float> actual(in.color.size());
        if (c.half) {
            const auto* src = static_cast<const uint16_t*>(out.mapped());
            for (size_t i = 0; i < actual.size(); ++i) actual[i] = base::half_to_float(src[i]);
            // fp16 output: the CPU result rounded the same way (finite: clamped to +-65504).
            for (float& f : expected) f = base::half_to_float(base::float_to_half(std::clamp(f, -65504.0f, 65504.0f)));
        } else {
            std::memcpy(actual.data(), out.mapped(), bytes);
        }

        const RefResult r = ref_compare(expected, actual);
        if (c.gpu_output) *c.gpu_output = actual;
        const uint32_t pw = (c.width + 15) / 16 * 16;
        const uint32_t ph = (c.height + 15) / 16 * 16;
        std::printf(
            "%s %u inputs %ux%u %s: mean relErr %.3g, max %.3g, outliers %zu, non-finite %zu; GPU %.2f s (%.2f "
            "GFLOP/s), "
            "arena %.2f MiB, weights %.2f MiB\n",
            c.variant, c.channels, c.width, c.height,
            c.hdr ? (std::isnan(c.input_scale) ? "hdr auto" : "hdr scale") : (c.srgb ? "srgb" : "ldr"), r.mean_rel,
            r.max_rel, r.outliers, r.infinite, seconds, (*gpu)->network().flops(pw, ph) / seconds * 1e-9,
            double((*gpu)->arena_bytes()) / (1 << 20), double((*gpu)->weight_bytes()) / (1 << 20));
        // Not a flat image (a zero or constant output would match trivially).
        float lo = std::numeric_limits<float>::max(), hi = -lo;
        for (size_t i = 0; i < expected.size(); i += 4) {
            lo = std::min(lo, expected[i]);
            hi = std::max(hi, expected[i]);
        }
        std::printf("expected red channel in [%g, %g]\n", lo, hi);
        EXPECT_GT(hi - lo, 1e-3f * std::max(1.0f, std::abs(hi)));
        EXPECT_EQ(r.nonfinite, 0u);
        EXPECT_EQ(r.outliers, 0u);
        EXPECT_LE(r.mean_rel, c.weights ? 0.003 : kSyntheticMeanRel);  // trained weights: OIDN's own rule
        EXPECT_EQ(actual[3], 1.0f);                                    // alpha
    }
};

TEST_F(GpuUnetTest, Unet9HdrAutoexposure) {
    check({});
}

TEST_F(GpuUnetTest, Unet6HdrInputScale) {
    Case c;
    c.channels = 6;
    c.input_scale = 0.37f;
    check(c);
}

TEST_F(GpuUnetTest, Unet3Ldr) {
    Case c;
    c.channels = 3;
    c.hdr = false;
    check(c);
}

TEST_F(GpuUnetTest, Unet9Srgb) {
    Case c;
    c.hdr = false;
    c.srgb = true;
    c.input_scale = 0.8f;
    check(c);
}

TEST_F(GpuUnetTest, UnetSmall9Odd201x123) {
    Case c;
    c.variant = "unet_small";
    c.width = 201;
    c.height = 123;
    check(c);
}

TEST_F(GpuUnetTest, UnetSmall3Hdr) {
    Case c;
    c.variant = "unet_small";
    c.channels = 3;
    c.width = 45;
    c.height = 67;
    check(c);
}

TEST_F(GpuUnetTest, UnetLarge9HdrAutoexposure) {
    Case c;
    c.variant = "unet_large";
    check(c);
}

TEST_F(GpuUnetTest, UnetLarge6Ldr) {
    Case c;
    c.variant = "unet_large";
    c.channels = 6;
    c.hdr = false;
    c.width = 33;
    c.height = 21;
    check(c);
}

TEST_F(GpuUnetTest, UnetXl3Hdr) {
    Case c;
    c.variant = "unet_xl";
    c.channels = 3;
    c.width = 20;
    c.height = 23;
    check(c);
}

TEST_F(GpuUnetTest, Unet9NanInfInputs) {
    Case c;
    c.special = 60;
    c.input_scale = 1.0f;
    check(c);
}

// A few +Inf / FLT_MAX pixels in the autoexposure bins: their bins stay finite (sums of
// luminance / area), as the CPU's double sums do.
TEST_F(GpuUnetTest, Unet9NanInfAutoexposure) {
    Case c;
    c.special = 6;
    check(c);
}

TEST_F(GpuUnetTest, Unet9InPlace) {
    Case c;
    c.in_place = true;
    c.width = 40;
    c.height = 37;
    check(c);
}

// The engine's formats: RGBA fp16 albedo, normal and output (and colour), special values included.
TEST_F(GpuUnetTest, Unet9HalfImagesNanInf) {
    Case c;
    c.half = true;
    c.special = 6;  // huge finite fp32 values become +Inf in fp16: a given scale keeps the image unsaturated
    c.input_scale = 0.5f;
    check(c);
}

TEST_F(GpuUnetTest, UnetSmall6HalfInPlaceOdd) {
    Case c;
    c.variant = "unet_small";
    c.channels = 6;
    c.width = 37;
    c.height = 29;
    c.half = true;
    c.in_place = true;
    check(c);
}

// The fast-path kernel (shaders/unet_conv_cm.comp) through its emulated build: the same tiles,
// halos, fused upsample + concatenation, pooling epilogue, padded N-blocks and edge guards as on the
// GPU, each matrix operation done by plain code (shaders/common/coopmat.glsl). Excluded from the
// TSan preset (no host threads of their own; lavapipe runs them slowly).
TEST_F(GpuUnetTest, EmulatedFastPathUnet9HdrOdd) {
    Case c;
    c.kernel = GpuUnetKernel::kCoopmatEmulated;
    c.width = 33;  // 48x32 padded: partial 32-px tiles at every level, 3x2 at the bottom
    c.height = 21;
    check(c);
}

// With the sub-pixel decomposition (not the fast path's default: its CM_SUBPIXEL build).
TEST_F(GpuUnetTest, EmulatedFastPathUnetSmall6HalfInPlace) {
    Case c;
    c.kernel = GpuUnetKernel::kCoopmatEmulated;
    c.subpixel = "1";
    c.variant = "unet_small";
    c.channels = 6;
    c.width = 37;
    c.height = 29;
    c.half = true;
    c.in_place = true;
    check(c);
}

// The fast path with fp16 accumulators (rounded after every 16x16x16 step in the emulation) on our
// trained 9-input weights: within OIDN's --ref rule of the fp32 CPU network. (On synthetic
// He-scaled weights, whose every layer passes the rounding on at full gain, it is not: 0.0062 mean
// relErr and outliers at 35x22 — fp16 accumulation is for trained weights only.)
// The fp32-accumulator fast path on the same case gives another image: the _h variants really
// accumulate in fp16.
TEST_F(GpuUnetTest, EmulatedFastPathAcc16ShippedWeights) {
    std::vector<float> acc16, acc32;
    Case c;
    c.kernel = GpuUnetKernel::kCoopmatAcc16Emulated;
    c.weights = "rt_hdr_alb_nrm.tza";
    c.width = 35;
    c.height = 22;
    c.gpu_output = &acc16;
    check(c);
    c.kernel = GpuUnetKernel::kCoopmatEmulated;
    c.gpu_output = &acc32;
    check(c);
    ASSERT_EQ(acc16.size(), acc32.size());
    size_t differ = 0;
    for (size_t i = 0; i < acc16.size(); ++i) differ += acc16[i] != acc32[i] ? 1 : 0;
    std::printf("fp16 vs fp32 accumulators: %zu of %zu values differ\n", differ, acc16.size());
    EXPECT_GT(differ, acc16.size() / 10);
}

// The decoder's upsampled layers run sub-pixel decomposed by default on the portable kernel (4
// phases of 2x2 summed taps on the upsampled source). Against reading the upsample through the loads: both within the
// rule, not the same image (the decomposition ran: other weights, other summation), and the executed work of OIDN's
// unet at 1920x1088 (9 inputs) goes from 565 to 430 GFLOP (docs/gpu-unet.md; the dense network is 524).
TEST_F(GpuUnetTest, SubpixelDecompositionMatchesTheUpsampleLoads) {
    std::vector<float> decomposed, loaded;
    Case c;
    c.gpu_output = &decomposed;
    check(c);
    c.subpixel = "0";
    c.gpu_output = &loaded;
    check(c);
    ASSERT_EQ(decomposed.size(), loaded.size());
    size_t differ[4] = {0, 0, 0, 0};
    for (size_t i = 0; i < decomposed.size(); ++i) differ[i % 4] += decomposed[i] != loaded[i] ? 1 : 0;
    std::printf("sub-pixel vs upsample loads: %zu, %zu, %zu, %zu of %zu values differ\n", differ[0], differ[1],
                differ[2], differ[3], decomposed.size() / 4);
    EXPECT_GT(differ[0], decomposed.size() / 40);

    const auto weights = test::output_dir() / "subpixel.tza";
    ASSERT_TRUE(write_synthetic_unet_weights(weights, "unet", 9, 11));
    auto network = UnetNetwork::load(weights);
    ASSERT_TRUE(network) << network.error().message;
    const auto shared = std::make_shared<const UnetNetwork>(std::move(*network));
    auto on = GpuUnet::create(ctx(), shared, GpuUnetKernel::kPortable);
    ASSERT_TRUE(on) << on.error().message;
    setenv("HIMALAYA_GPU_UNET_SUBPIXEL", "0", 1);
    auto off = GpuUnet::create(ctx(), shared, GpuUnetKernel::kPortable);
    unsetenv("HIMALAYA_GPU_UNET_SUBPIXEL");
    ASSERT_TRUE(off) << off.error().message;
    EXPECT_NEAR((*on)->executed_flops(1920, 1088) * 1e-9, 429.649, 1e-3);
    EXPECT_NEAR((*off)->executed_flops(1920, 1088) * 1e-9, 564.846, 1e-3);
    EXPECT_NEAR(shared->flops(1920, 1088) * 1e-9, 523.936, 1e-3);
}

// The fast path's default (the faster on the H100): the upsample read through the loads,
// fragments of 16 consecutive pixels, in the emulated build.
TEST_F(GpuUnetTest, EmulatedFastPathUpsampleLoads) {
    Case c;
    c.kernel = GpuUnetKernel::kCoopmatEmulated;
    c.subpixel = "0";
    c.variant = "unet_small";
    c.channels = 6;
    c.width = 37;
    c.height = 29;
    check(c);
}

TEST_F(GpuUnetTest, EmulatedFastPathRows4Blocks2Ldr) {
    Case c;
    c.kernel = GpuUnetKernel::kCoopmatEmulated;
    c.rows = "4";  // 16-row workgroups (the GPU's choice for large layers)
    c.nf = "2";    // two N-blocks per workgroup on every layer: 48/80/112-channel layers padded
    c.channels = 3;
    c.hdr = false;
    c.width = 45;
    c.height = 38;
    c.special = 4;
    check(c);
}

TEST_F(GpuUnetTest, RejectsMismatchedInputs) {
    const auto weights = test::output_dir() / "weights.tza";
    ASSERT_TRUE(write_synthetic_unet_weights(weights, "unet_small", 9, 3));
    auto network = UnetNetwork::load(weights);
    ASSERT_TRUE(network);
    auto gpu = GpuUnet::create(ctx(), std::make_shared<const UnetNetwork>(std::move(*network)));
    ASSERT_TRUE(gpu) << gpu.error().message;
    auto buffer =
        rhi::Buffer::create(ctx(), {1024, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, rhi::MemoryUsage::kGpuOnly, "x"});
    ASSERT_TRUE(buffer);
    graph::ResourceState state;
    GpuUnetRequest req;
    req.color = req.output = {buffer->handle(), 1024, 0, 0, &state};
    req.width = req.height = 8;
    graph::RenderGraph graph(&ctx());
    const Status missing = (*gpu)->add_passes(graph, req);  // 3 inputs given, 9 needed
    ASSERT_FALSE(missing);
    EXPECT_EQ(missing.error().code, ErrorCode::kInvalidArgument);
    req.albedo = req.normal = req.color;
    req.width = 9;  // 9x8 px need 1152 bytes
    const Status small = (*gpu)->add_passes(graph, req);
    ASSERT_FALSE(small);
    EXPECT_NE(small.error().message.find("needs"), std::string::npos) << small.error().message;
}

// The DenoiseBackend wrapper on packed float3 host views, in place, against the CPU backend.
TEST_F(GpuUnetTest, BackendOnHostViewsInPlace) {
    const auto weights = test::output_dir() / "weights.tza";
    ASSERT_TRUE(write_synthetic_unet_weights(weights, "unet_small", 6, 21));
    Case c;
    c.width = 35;
    c.height = 19;
    Inputs in = make_inputs(c);
    auto packed = [&](const std::vector<float>& rgba) {
        std::vector<float> rgb;
        for (size_t i = 0; i < rgba.size(); ++i)
            if (i % 4 != 3) rgb.push_back(rgba[i]);
        return rgb;
    };
    std::vector<float> color = packed(in.color), albedo = packed(in.albedo), expected(color.size());
    auto view = [&](std::vector<float>& v) {
        HostImageView r;
        r.data = v.data();
        r.format = PixelFormat::kFloat3;
        r.width = c.width;
        r.height = c.height;
        return r;
    };
    UnetDenoiserOptions cpu_options;
    cpu_options.weights = weights;
    cpu_options.threads = 2;
    auto cpu = UnetDenoiser::create(cpu_options);
    ASSERT_TRUE(cpu);
    DenoiseRequest request;
    request.color = view(color);
    request.albedo = view(albedo);
    request.output = view(expected);
    ASSERT_TRUE((*cpu)->denoise(request, {}));

    GpuUnetDenoiserOptions options;
    options.weights = weights;
    options.context = &ctx();
    auto gpu = GpuUnetDenoiser::create(options);
    ASSERT_TRUE(gpu) << gpu.error().message;
    request.output = request.color;  // in place
    const Status status = (*gpu)->denoise(request, {});
    ASSERT_TRUE(status) << status.error().message;
    double mean = 0.0;
    for (size_t i = 0; i < color.size(); ++i) {
        const double e = expected[i], a = color[i];
        const double rel = std::abs(e - a) / (std::abs(e) + std::abs(a) + 0.01);
        EXPECT_FALSE(std::abs(e - a) > 0.02 && rel > 0.05) << i;
        mean += rel;
    }
    mean /= double(color.size());
    EXPECT_LE(mean, 0.003);
    EXPECT_GT((*gpu)->flops(c.width, c.height), 0.0);
    std::printf("backend unet_small 6 inputs %ux%u in place: mean relErr %.3g, GPU timestamps %.1f ms\n", c.width,
                c.height, mean, (*gpu)->last_gpu_ms());
}

// record() twice into one command buffer, the second at another size (the arena is reallocated
// while the first denoise still needs the old one), then both outputs against the CPU.
TEST_F(GpuUnetTest, RecordTwiceWithResize) {
    const auto weights = test::output_dir() / "weights.tza";
    ASSERT_TRUE(write_synthetic_unet_weights(weights, "unet_small", 3, 8));
    auto network = UnetNetwork::load(weights);
    ASSERT_TRUE(network);
    auto gpu = GpuUnet::create(ctx(), std::make_shared<const UnetNetwork>(std::move(*network)));
    ASSERT_TRUE(gpu) << gpu.error().message;
    UnetDenoiserOptions cpu_options;
    cpu_options.weights = weights;
    cpu_options.threads = 2;
    auto cpu = UnetDenoiser::create(cpu_options);
    ASSERT_TRUE(cpu);

    Case sizes[2];
    sizes[0].width = 24;
    sizes[0].height = 20;
    sizes[1].width = 50;
    sizes[1].height = 18;
    std::vector<float> expected[2];
    std::vector<rhi::Buffer> buffers;
    for (int k = 0; k < 2; ++k) {
        Case& c = sizes[k];
        c.channels = 3;
        Inputs in = make_inputs(c);
        expected[k].assign(in.color.size(), 0.0f);
        DenoiseRequest request;
        request.color = view_of(in.color, c);
        request.output = view_of(expected[k], c);
        ASSERT_TRUE((*cpu)->denoise(request, {}));
        const VkDeviceSize bytes = in.color.size() * sizeof(float);
        for (int b = 0; b < 2; ++b) {
            auto buffer = rhi::Buffer::create(
                ctx(), {bytes, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, rhi::MemoryUsage::kGpuToCpu, "t"});
            ASSERT_TRUE(buffer);
            std::memcpy(buffer->mapped(), in.color.data(), bytes);
            ASSERT_TRUE(buffer->flush());
            buffers.push_back(std::move(*buffer));
        }
    }
    const Status submitted = rhi::one_time_submit(ctx(), [&](VkCommandBuffer cmd) {
        for (int k = 0; k < 2; ++k) {
            GpuUnetRequest req;
            const VkDeviceSize bytes = buffers[2 * size_t(k)].size();
            req.color = {buffers[2 * size_t(k)].handle(), bytes, 0, 0, nullptr};
            req.output = {buffers[2 * size_t(k) + 1].handle(), bytes, 0, 0, nullptr};
            req.width = sizes[k].width;
            req.height = sizes[k].height;
            ASSERT_TRUE((*gpu)->record(cmd, req));
        }
        test::compute_writes_to_host(cmd);
    });
    ASSERT_TRUE(submitted) << submitted.error().message;
    for (int k = 0; k < 2; ++k) {
        const rhi::Buffer& out = buffers[2 * size_t(k) + 1];
        ASSERT_TRUE(out.invalidate());
        std::vector<float> actual(expected[k].size());
        std::memcpy(actual.data(), out.mapped(), out.size());
        const RefResult r = ref_compare(expected[k], actual);
        EXPECT_EQ(r.outliers, 0u);
        EXPECT_EQ(r.nonfinite, 0u);
        EXPECT_LE(r.mean_rel, 0.003);
        std::printf("record %ux%u: mean relErr %.3g\n", sizes[k].width, sizes[k].height, r.mean_rel);
    }
}

// Four images in one buffer, each at its own first pixel, rows padded (row_pixels > width).
TEST_F(GpuUnetTest, StridedImagesInOneBuffer) {
    const auto weights = test::output_dir() / "weights.tza";
    ASSERT_TRUE(write_synthetic_unet_weights(weights, "unet_small", 9, 4));
    Case c;
    c.width = 29;
    c.height = 21;
    Inputs in = make_inputs(c);
    std::vector<float> expected(in.color.size());
    UnetDenoiserOptions cpu_options;
    cpu_options.weights = weights;
    cpu_options.threads = 2;
    auto cpu = UnetDenoiser::create(cpu_options);
    ASSERT_TRUE(cpu);
    DenoiseRequest request;
    request.color = view_of(in.color, c);
    request.albedo = view_of(in.albedo, c);
    request.normal = view_of(in.normal, c);
    request.output = view_of(expected, c);
    ASSERT_TRUE((*cpu)->denoise(request, {}));

    const uint32_t row = 37;
    const uint32_t first[4] = {3, 3 + row * c.height + 5, 3 + 2 * (row * c.height + 5), 3 + 3 * (row * c.height + 5)};
    const size_t pixels = first[3] + size_t(row) * c.height;
    std::vector<float> packed(pixels * 4, -7.0f);
    const std::vector<float>* sources[3] = {&in.color, &in.albedo, &in.normal};
    for (int k = 0; k < 3; ++k) {
        for (uint32_t y = 0; y < c.height; ++y)
            std::memcpy(&packed[(first[k] + size_t(y) * row) * 4], &(*sources[k])[size_t(y) * c.width * 4],
                        size_t(c.width) * 4 * sizeof(float));
    }
    const VkDeviceSize bytes = packed.size() * sizeof(float);
    auto buffer =
        rhi::Buffer::create(ctx(), {bytes, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, rhi::MemoryUsage::kGpuToCpu, "images"});
    ASSERT_TRUE(buffer);
    std::memcpy(buffer->mapped(), packed.data(), bytes);
    ASSERT_TRUE(buffer->flush());
    auto network = UnetNetwork::load(weights);
    ASSERT_TRUE(network);
    auto gpu = GpuUnet::create(ctx(), std::make_shared<const UnetNetwork>(std::move(*network)));
    ASSERT_TRUE(gpu) << gpu.error().message;
    graph::ResourceState state;
    GpuUnetRequest req;
    req.color = {buffer->handle(), bytes, first[0], row, &state};
    req.albedo = {buffer->handle(), bytes, first[1], row, &state};
    req.normal = {buffer->handle(), bytes, first[2], row, &state};
    req.output = {buffer->handle(), bytes, first[3], row, &state};
    req.width = c.width;
    req.height = c.height;
    graph::RenderGraph graph(&ctx());
    const Status added = (*gpu)->add_passes(graph, req);
    ASSERT_TRUE(added) << added.error().message;
    const graph::BufferId id = graph.import_buffer("images", buffer->handle(), bytes, state);
    graph.add_pass("test readback").use(id, graph::Use::kHostRead);
    ASSERT_TRUE(graph.compile());
    ASSERT_TRUE(rhi::one_time_submit(ctx(), [&](VkCommandBuffer cmd) { graph.execute(cmd); }));
    ASSERT_TRUE(buffer->invalidate());
    const float* result = static_cast<const float*>(buffer->mapped());
    std::vector<float> actual(expected.size());
    for (uint32_t y = 0; y < c.height; ++y)
        std::memcpy(&actual[size_t(y) * c.width * 4], result + (first[3] + size_t(y) * row) * 4,
                    size_t(c.width) * 4 * sizeof(float));
    const RefResult r = ref_compare(expected, actual);
    EXPECT_EQ(r.outliers, 0u);
    EXPECT_EQ(r.nonfinite, 0u);
    EXPECT_LE(r.mean_rel, 0.003);
    // The inputs and the padding between rows are untouched.
    for (uint32_t y = 0; y < c.height; ++y) {
        for (uint32_t x = c.width; x < row; ++x) EXPECT_EQ(result[(first[3] + size_t(y) * row + x) * 4], -7.0f);
    }
    EXPECT_EQ(0, std::memcmp(result, packed.data(), size_t(first[3]) * 4 * sizeof(float)));
    std::printf("strided: mean relErr %.3g\n", r.mean_rel);
}

// Tiles under a memory cap (OIDN's rule): the 96-px overlap covers the receptive field and the
// tiles keep the 16-px pooling grid, so the tiled image is bit-identical to the untiled one.
TEST_F(GpuUnetTest, TiledOutputIsBitIdentical) {
    const auto weights = test::output_dir() / "weights.tza";
    ASSERT_TRUE(write_synthetic_unet_weights(weights, "unet_small", 9, 5));
    Case c;
    c.width = 250;
    c.height = 40;
    c.special = 3;
    const Inputs in = make_inputs(c);
    auto network = UnetNetwork::load(weights);
    ASSERT_TRUE(network);
    auto gpu =
        GpuUnet::create(ctx(), std::make_shared<const UnetNetwork>(std::move(*network)), GpuUnetKernel::kPortable);
    ASSERT_TRUE(gpu) << gpu.error().message;
    const VkDeviceSize bytes = in.color.size() * sizeof(float);
    auto run = [&](uint64_t max_arena, uint32_t min_tile) {
        rhi::Buffer buffers[4];
        graph::ResourceState states[4];
        const std::vector<float>* data[3] = {&in.color, &in.albedo, &in.normal};
        for (int k = 0; k < 4; ++k) {
            auto b = rhi::Buffer::create(
                ctx(), {bytes, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT,
                        k == 3 ? rhi::MemoryUsage::kGpuToCpu : rhi::MemoryUsage::kCpuToGpu, "tiled test image"});
            EXPECT_TRUE(b);
            buffers[k] = std::move(*b);
            if (k < 3)
                std::memcpy(buffers[k].mapped(), data[k]->data(), bytes);
            else
                std::memset(buffers[k].mapped(), 0xff, bytes);  // NaN: every pixel must be written
            EXPECT_TRUE(buffers[k].flush());
        }
        GpuUnetRequest req;
        req.color = {buffers[0].handle(), bytes, 0, 0, &states[0]};
        req.albedo = {buffers[1].handle(), bytes, 0, 0, &states[1]};
        req.normal = {buffers[2].handle(), bytes, 0, 0, &states[2]};
        req.output = {buffers[3].handle(), bytes, 0, 0, &states[3]};
        req.width = c.width;
        req.height = c.height;
        req.max_arena_bytes = max_arena;
        req.min_tile = min_tile;
        graph::RenderGraph graph(&ctx());
        const Status added = (*gpu)->add_passes(graph, req);
        EXPECT_TRUE(added) << added.error().message;
        const graph::BufferId id = graph.import_buffer("out", buffers[3].handle(), bytes, states[3]);
        graph.add_pass("test readback").use(id, graph::Use::kHostRead);
        EXPECT_TRUE(graph.compile());
        EXPECT_TRUE(rhi::one_time_submit(ctx(), [&](VkCommandBuffer cmd) { graph.execute(cmd); }));
        EXPECT_TRUE(buffers[3].invalidate());
        const auto* out = static_cast<const float*>(buffers[3].mapped());
        return std::vector<float>(out, out + in.color.size());
    };
    const std::vector<float> whole = run(0, 0);
    EXPECT_EQ((*gpu)->last_tile_count(), 1u);
    // A cap that holds a 224-px-wide tile but not the 256-px image: two tiles of 224 (kept 128 + 122 px).
    const std::vector<float> tiled = run((*gpu)->plan_arena_bytes(224, 48), 224);
    EXPECT_EQ((*gpu)->last_tile_count(), 2u);
    EXPECT_LT((*gpu)->arena_bytes(), (*gpu)->plan_arena_bytes(256, 48));
    size_t differ = 0, nan = 0;
    for (size_t i = 0; i < whole.size(); ++i) {
        if (std::isnan(tiled[i])) ++nan;
        if (std::bit_cast<uint32_t>(whole[i]) != std::bit_cast<uint32_t>(tiled[i])) ++differ;
    }
    EXPECT_EQ(nan, 0u);
    EXPECT_EQ(differ, 0u) << "of " << whole.size() << " values";
    float lo = whole[0], hi = whole[0];
    for (size_t i = 0; i < whole.size(); i += 4) {
        lo = std::min(lo, whole[i]);
        hi = std::max(hi, whole[i]);
    }
    EXPECT_GT(hi - lo, 1e-3f);
    // Several tiles in place would read denoised pixels back: refused.
    graph::RenderGraph graph(&ctx());
    auto buffer =
        rhi::Buffer::create(ctx(), {bytes, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, rhi::MemoryUsage::kGpuOnly, "x"});
    ASSERT_TRUE(buffer);
    graph::ResourceState state;
    GpuUnetRequest req;
    req.color = req.output = {buffer->handle(), bytes, 0, 0, &state};
    req.albedo = req.normal = {buffer->handle(), bytes, 0, 0, &state};
    req.width = c.width;
    req.height = c.height;
    req.max_arena_bytes = (*gpu)->plan_arena_bytes(224, 48);
    req.min_tile = 224;
    const Status refused = (*gpu)->add_passes(graph, req);
    ASSERT_FALSE(refused);
    EXPECT_EQ(refused.error().code, ErrorCode::kInvalidArgument);
    EXPECT_NE(refused.error().message.find("tiles"), std::string::npos) << refused.error().message;
}

// Speed and memory at 256x256 (unet, 9 inputs): run with
// --gtest_also_run_disabled_tests --gtest_filter='GpuUnetPerf*'.
class GpuUnetPerf : public test::GpuTest {};

TEST_F(GpuUnetPerf, DISABLED_Unet9At256) {
    const auto weights = test::output_dir() / "weights.tza";
    ASSERT_TRUE(write_synthetic_unet_weights(weights, "unet", 9, 2));
    Case c;
    c.width = c.height = 256;
    Inputs in = make_inputs(c);
    std::vector<float> output(in.color.size());
    DenoiseRequest request;
    request.color = view_of(in.color, c);
    request.albedo = view_of(in.albedo, c);
    request.normal = view_of(in.normal, c);
    request.output = view_of(output, c);
    GpuUnetDenoiserOptions options;
    options.weights = weights;
    options.context = &ctx();
    auto gpu = GpuUnetDenoiser::create(options);
    ASSERT_TRUE(gpu) << gpu.error().message;
    for (int run = 0; run < 2; ++run) {
        ASSERT_TRUE((*gpu)->denoise(request, {}));
        const double ms = (*gpu)->last_gpu_ms();
        std::printf("unet 9 inputs 256x256 on %s: %.1f ms GPU (timestamps), %.2f GFLOP/s, arena %.1f MiB = %.0f B/px\n",
                    ctx().info().name.c_str(), ms, (*gpu)->flops(256, 256) / (ms * 1e-3) * 1e-9,
                    double((*gpu)->unet()->arena_bytes()) / (1 << 20),
                    double((*gpu)->unet()->arena_bytes()) / (256.0 * 256.0));
    }
}

// Random unet_small weights (9 inputs) written to `path` and loaded; null (with a failure) if not.
std::shared_ptr<const UnetNetwork> synthetic_unet_small(const std::filesystem::path& path, uint32_t seed) {
    const Status written = write_synthetic_unet_weights(path, "unet_small", 9, seed);
    EXPECT_TRUE(written) << written.error().message;
    auto network = UnetNetwork::load(path);
    EXPECT_TRUE(network) << network.error().message;
    if (!written || !network) return nullptr;
    return std::make_shared<const UnetNetwork>(std::move(*network));
}

// Caller images as packed RGB (OIDN's FLOAT3 / HALF3): the same pixels as RGBA images of the same
// precision, bit for bit (test::expect_packed_matches_rgba; the fast path's emulated build: its
// output epilogue).
TEST_F(GpuUnetTest, PackedRgbBuffersMatchRgba) {
    const auto network = synthetic_unet_small(test::output_dir() / "packed.tza", 7);
    ASSERT_TRUE(network);
    const LayoutInputs c = layout_inputs(29, 21);
    GpuUnetRequest request = c.request;
    for (const GpuUnetKernel kernel : {GpuUnetKernel::kPortable, GpuUnetKernel::kCoopmatEmulated}) {
        auto gpu = GpuUnet::create(ctx(), network, kernel);
        ASSERT_TRUE(gpu) << gpu.error().message;
        SCOPED_TRACE((*gpu)->kernel_name());
        test::expect_packed_matches_rgba(ctx(), **gpu, request, c.ptrs, kernel != GpuUnetKernel::kPortable);
    }
    // Tiles write a packed fp16 output in separate dispatches; the words shared across the tile
    // boundary keep both tiles' halves: the tiled image is the untiled one, bit for bit.
    const LayoutInputs wide = layout_inputs(250, 40);
    auto gpu = GpuUnet::create(ctx(), network, GpuUnetKernel::kPortable);
    ASSERT_TRUE(gpu) << gpu.error().message;
    GpuUnetRequest wide_request = wide.request;
    const test::ImageLayout layouts[4] = {{}, {}, {}, {true, true, 1, 251}};
    const test::PackedRun whole = test::run_packed(ctx(), **gpu, wide_request, wide.ptrs, layouts, false);
    EXPECT_EQ((*gpu)->last_tile_count(), 1u);
    wide_request.max_arena_bytes = (*gpu)->plan_arena_bytes(224, 48);  // two tiles (kept 128 + 122 px)
    wide_request.min_tile = 224;
    const test::PackedRun tiled = test::run_packed(ctx(), **gpu, wide_request, wide.ptrs, layouts, false);
    EXPECT_EQ((*gpu)->last_tile_count(), 2u);
    EXPECT_EQ(test::rgb_mismatches(whole.output, tiled.output), 0u);
    EXPECT_EQ(tiled.changed_outside, 0u);
}

// Sampled-image inputs (the engine stage's path): the buffer runs' pixels bit for bit
// (test::expect_images_match_buffers), also with the autoexposure bins read from the image, and
// tiled (each tile's texel offsets) against the untiled buffer run.
TEST_F(GpuUnetTest, SampledImageInputsMatchBuffers) {
    const auto network = synthetic_unet_small(test::output_dir() / "images.tza", 7);
    ASSERT_TRUE(network);
    const LayoutInputs c = layout_inputs(29, 21);
    auto gpu = GpuUnet::create(ctx(), network, GpuUnetKernel::kPortable);
    ASSERT_TRUE(gpu) << gpu.error().message;
    GpuUnetRequest request = c.request;
    test::expect_images_match_buffers(ctx(), **gpu, request, c.ptrs);
    request.input_scale = 0.7f;  // no autoexposure: only the input kernel reads the images
    test::expect_images_match_buffers(ctx(), **gpu, request, c.ptrs);

    const LayoutInputs wide = layout_inputs(250, 40);
    GpuUnetRequest wide_request = wide.request;
    const test::ImageLayout buffers[4] = {};
    const test::PackedRun whole = test::run_packed(ctx(), **gpu, wide_request, wide.ptrs, buffers, false);
    wide_request.max_arena_bytes = (*gpu)->plan_arena_bytes(224, 48);  // two tiles (kept 128 + 122 px)
    wide_request.min_tile = 224;
    test::ImageLayout images[4] = {};
    for (int i = 0; i < 3; ++i) images[i].image = true;
    const test::PackedRun tiled = test::run_packed(ctx(), **gpu, wide_request, wide.ptrs, images, false);
    EXPECT_EQ((*gpu)->last_tile_count(), 2u);
    EXPECT_EQ(test::rgb_mismatches(whole.output, tiled.output), 0u);
    // Tiles one above the other: the row part of each tile's texel index.
    const LayoutInputs tall = layout_inputs(40, 250);
    GpuUnetRequest tall_request = tall.request;
    const test::PackedRun tall_whole = test::run_packed(ctx(), **gpu, tall_request, tall.ptrs, buffers, false);
    tall_request.max_arena_bytes = (*gpu)->plan_arena_bytes(48, 224);
    tall_request.min_tile = 224;
    const test::PackedRun tall_tiled = test::run_packed(ctx(), **gpu, tall_request, tall.ptrs, images, false);
    EXPECT_EQ((*gpu)->last_tile_count(), 2u);
    EXPECT_EQ(test::rgb_mismatches(tall_whole.output, tall_tiled.output), 0u);
}

// Image inputs that cannot work: one line naming the problem, nothing recorded.
TEST_F(GpuUnetTest, RejectsBadImageInputs) {
    const auto network = synthetic_unet_small(test::output_dir() / "bad_images.tza", 7);
    ASSERT_TRUE(network);
    auto gpu = GpuUnet::create(ctx(), network, GpuUnetKernel::kPortable);
    ASSERT_TRUE(gpu) << gpu.error().message;
    graph::ResourceState states[4];
    base::HostImage host(16, 8, 4, 0.5f);
    auto texture = graph::upload_image(ctx(), host, VK_FORMAT_R16G16B16A16_SFLOAT, VK_IMAGE_USAGE_SAMPLED_BIT,
                                       states[0], "small input", graph::Use::kSampledCompute);
    ASSERT_TRUE(texture) << texture.error().message;
    const graph::ImportedImage imported{texture->handle(), texture->view(), VK_FORMAT_R16G16B16A16_SFLOAT, {16, 8}};
    const VkDeviceSize bytes = VkDeviceSize(16) * 9 * 16;
    auto buffer =
        rhi::Buffer::create(ctx(), {bytes, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, rhi::MemoryUsage::kGpuOnly, "x"});
    ASSERT_TRUE(buffer);
    GpuUnetRequest req;
    req.width = 16;
    req.height = 8;
    for (int i = 0; i < 3; ++i) {
        GpuUnetImage* slot = i == 0 ? &req.color : i == 1 ? &req.albedo : &req.normal;
        slot->image = imported;
        slot->state = &states[0];
    }
    req.output = {buffer->handle(), bytes, 0, 0, &states[3]};
    auto expect_refused = [&](const GpuUnetRequest& r, const char* words, bool record) {
        Status status;
        if (record) {
            const Status submitted =
                rhi::one_time_submit(ctx(), [&](VkCommandBuffer cmd) { status = (*gpu)->record(cmd, r); });
            ASSERT_TRUE(submitted) << submitted.error().message;
        } else {
            graph::RenderGraph graph(&ctx());
            status = (*gpu)->add_passes(graph, r);
        }
        ASSERT_FALSE(status) << words;
        EXPECT_EQ(status.error().code, ErrorCode::kInvalidArgument);
        EXPECT_NE(status.error().message.find(words), std::string::npos) << status.error().message;
    };
    {
        graph::RenderGraph graph(&ctx());
        EXPECT_TRUE((*gpu)->add_passes(graph, req));  // the valid request these variations break
    }
    GpuUnetRequest taller = req;
    taller.height = 9;  // the image is 16x8
    expect_refused(taller, "color image is 16x8, the request 16x9", false);
    GpuUnetRequest output_image = req;
    output_image.output = req.color;
    expect_refused(output_image, "output must be a storage buffer", false);
    GpuUnetRequest stateless = req;
    stateless.albedo.state = nullptr;
    expect_refused(stateless, "albedo has no state", false);
    // graph_image names an image of the caller's graph: record() has none.
    GpuUnetRequest in_graph = req;
    in_graph.color = {};
    in_graph.color.graph_image = graph::ImageId{0};
    expect_refused(in_graph, "graph_image is for add_passes", true);
    expect_refused(in_graph, "graph_image is not in this graph", false);  // an empty graph
    GpuUnetRequest no_view = req;
    no_view.normal.image.view = VK_NULL_HANDLE;
    expect_refused(no_view, "normal image has no image or view", false);
    GpuUnetRequest unsampled = req;
    unsampled.color.image.usage = VK_IMAGE_USAGE_STORAGE_BIT;
    expect_refused(unsampled, "color image has no SAMPLED usage", false);
    GpuUnetRequest integer = req;
    integer.albedo.image.format = VK_FORMAT_R16G16B16A16_UINT;
    expect_refused(integer, "albedo image has format", false);
    GpuUnetRequest srgb = req;
    srgb.hdr = false;
    srgb.srgb = true;
    srgb.color.image.format = VK_FORMAT_R8G8B8A8_SRGB;
    expect_refused(srgb, "read as linear values", false);
    GpuUnetRequest huge = req;
    huge.width = 70000;
    graph::RenderGraph graph(&ctx());
    const Status too_wide = (*gpu)->add_passes(graph, huge);
    ASSERT_FALSE(too_wide);
    EXPECT_EQ(too_wide.error().code, ErrorCode::kUnsupported);
    EXPECT_NE(too_wide.error().message.find("at most 65535"), std::string::npos) << too_wide.error().message;
}

// A sampled image's texel index: y * 65536 + x whatever first_pixel and row_pixels say, format
// code 4 (common/unet.glsl UNET_FMT_IMAGE).
TEST(GpuUnetImage, ImagesIndexByTexel) {
    GpuUnetImage image;
    image.first_pixel = 5;
    image.row_pixels = 40;
    EXPECT_EQ(image.pixel_index(3, 2, 30), 5u + 2 * 40 + 3);
    image.graph_image = graph::ImageId{3};
    EXPECT_TRUE(image.is_image());
    EXPECT_TRUE(image.present());
    EXPECT_EQ(image.format(), 4u);
    EXPECT_EQ(image.row_stride(30), 65536u);
    EXPECT_EQ(image.pixel_index(3, 2, 30), 2u * 65536 + 3);
}

// A packed RGB fp16 image ends inside a 4-byte word the shaders access whole: its buffer must
// hold that word.
TEST(GpuUnetImage, SizesCoverWholeWords) {
    graph::ResourceState state;
    GpuUnetImage image{VK_NULL_HANDLE, 18, 0, 0, &state, true, true};
    EXPECT_EQ(image.texel_bytes(), 6u);
    EXPECT_EQ(image.bytes_needed(3, 1), 20u);  // 9 halves
    const Status small = check_gpu_image(image, "gpu unet", "color", 3, 1, 1u << 27);
    ASSERT_FALSE(small);
    EXPECT_EQ(small.error().code, ErrorCode::kInvalidArgument);
    EXPECT_EQ(small.error().message, "gpu unet: color buffer holds 18 bytes, a 3x1 image needs 20");
    image.size = 20;
    EXPECT_TRUE(check_gpu_image(image, "gpu unet", "color", 3, 1, 1u << 27));
    EXPECT_FALSE(check_gpu_image(image, "gpu unet", "color", 3, 1, 16));  // above maxStorageBufferRange
    image.row_pixels = 2;                                                 // narrower than the image
    EXPECT_FALSE(check_gpu_image(image, "gpu unet", "color", 3, 1, 1u << 27));
    const GpuUnetImage formats[4] = {{}, {.half = true}, {.rgb = true}, {.half = true, .rgb = true}};
    const uint32_t texels[4] = {16, 8, 12, 6};
    for (uint32_t f = 0; f < 4; ++f) {
        EXPECT_EQ(formats[f].format(), f);
        EXPECT_EQ(formats[f].texel_bytes(), texels[f]);
        EXPECT_EQ(formats[f].bytes_needed(5, 3), (size_t(texels[f]) * 15 + 3) / 4 * 4);
    }
}

// The fast path's two builds (VK_NV_ and VK_KHR_cooperative_matrix): both in this build, the KHR
// one chosen with HIMALAYA_GPU_UNET_COOPMAT=khr and refused here with its own reason; the
// throughput probe names what each extension lacks and checks its arguments.
TEST_F(GpuUnetTest, CoopmatBuildsAndPeakProbeSayWhatIsMissing) {
    EXPECT_EQ(coopmat_builds(), (std::vector<std::string>{"VK_NV_cooperative_matrix", "VK_KHR_cooperative_matrix"}));
    const auto shared = synthetic_unet_small(test::output_dir() / "khr.tza", 12);
    ASSERT_TRUE(shared);
    ASSERT_EQ(setenv("HIMALAYA_GPU_UNET_COOPMAT", "khr", 1), 0);
    auto khr = GpuUnet::create_checked(ctx(), shared, GpuUnetKernel::kCoopmat, 16);
    const Status direct = GpuUnet::coopmat_supported(ctx());
    ASSERT_EQ(unsetenv("HIMALAYA_GPU_UNET_COOPMAT"), 0);
    ASSERT_TRUE(khr) << khr.error().message;
    EXPECT_STREQ((*khr)->kernel_name(), "portable");
    EXPECT_NE((*khr)->kernel_note().find("VK_KHR_cooperative_matrix is not enabled: the portable kernel runs"),
              std::string::npos)
        << (*khr)->kernel_note();
    ASSERT_FALSE(direct);
    EXPECT_EQ(direct.error().code, ErrorCode::kUnsupported);
    EXPECT_NE(direct.error().message.find("VK_KHR_cooperative_matrix is not enabled"), std::string::npos);

    auto peak = measure_coopmat_peak(ctx());
    ASSERT_FALSE(peak);
    EXPECT_EQ(peak.error().code, ErrorCode::kUnsupported);
    EXPECT_EQ(peak.error().message,
              "coopmat peak: no cooperative matrices here: VK_NV_cooperative_matrix is not enabled; "
              "VK_KHR_cooperative_matrix is not enabled");
    for (const auto& [workgroups, iterations, repeats] : {std::tuple{0u, 1u, 1u}, {1u, 0u, 1u}, {1u, 1u, 0u}}) {
        auto bad = measure_coopmat_peak(ctx(), workgroups, iterations, repeats);
        ASSERT_FALSE(bad);
        EXPECT_EQ(bad.error().code, ErrorCode::kInvalidArgument);
    }
}

// kAuto's choice at creation: a candidate kernel is kept only where its probe output agrees with
// the portable kernel's. On lavapipe the emulated fast path stands in for the real one: it agrees
// within the default bound (mean relErr 1e-3 at 16x16), and is rejected for the portable kernel
// under a bound it cannot meet.
TEST_F(GpuUnetTest, CheckedCreationKeepsOnlyAnAgreeingKernel) {
    const auto shared = synthetic_unet_small(test::output_dir() / "checked.tza", 11);
    ASSERT_TRUE(shared);

    auto kept = GpuUnet::create_checked(ctx(), shared, GpuUnetKernel::kCoopmatEmulated, 16);
    ASSERT_TRUE(kept) << kept.error().message;
    std::printf("%s\n", (*kept)->kernel_note().c_str());
    EXPECT_STREQ((*kept)->kernel_name(), "coopmat-emulated");
    EXPECT_NE((*kept)->kernel_note().find(": kept"), std::string::npos);

    auto rejected = GpuUnet::create_checked(ctx(), shared, GpuUnetKernel::kCoopmatEmulated, 16, 1e-7);
    ASSERT_TRUE(rejected) << rejected.error().message;
    std::printf("%s\n", (*rejected)->kernel_note().c_str());
    EXPECT_STREQ((*rejected)->kernel_name(), "portable");
    EXPECT_NE((*rejected)->kernel_note().find("coopmat-emulated on a 16x16 probe"), std::string::npos);
    EXPECT_NE((*rejected)->kernel_note().find("rejected"), std::string::npos);
    // The portable kernel still denoises (the same probe as the check's reference).
    auto image = (*rejected)->probe(16, 16);
    ASSERT_TRUE(image) << image.error().message;
    EXPECT_EQ((*image)[3], 1.0f);

    // A candidate this device cannot run (lavapipe has no cooperative matrices) leaves the
    // portable kernel, with the reason.
    auto unsupported = GpuUnet::create_checked(ctx(), shared, GpuUnetKernel::kCoopmat, 16);
    ASSERT_TRUE(unsupported) << unsupported.error().message;
    std::printf("%s\n", (*unsupported)->kernel_note().c_str());
    EXPECT_STREQ((*unsupported)->kernel_name(), "portable");
    EXPECT_NE((*unsupported)->kernel_note().find("VK_NV_cooperative_matrix is not enabled: the portable kernel runs"),
              std::string::npos);

    // Candidates in order (kAutoAcc16's chain: fp16 accumulators, then fp32): the first that runs
    // and agrees is kept, and the note says what happened to each before it.
    const GpuUnetKernel chain[] = {GpuUnetKernel::kCoopmatAcc16, GpuUnetKernel::kCoopmatEmulated};
    auto second = GpuUnet::create_checked(ctx(), shared, chain, 16);
    ASSERT_TRUE(second) << second.error().message;
    std::printf("%s\n", (*second)->kernel_note().c_str());
    EXPECT_STREQ((*second)->kernel_name(), "coopmat-emulated");
    EXPECT_NE((*second)->kernel_note().find("VK_NV_cooperative_matrix is not enabled; coopmat-emulated on a 16x16"),
              std::string::npos);
    EXPECT_NE((*second)->kernel_note().find(": kept"), std::string::npos);
    const GpuUnetKernel none_agree[] = {GpuUnetKernel::kCoopmatAcc16Emulated, GpuUnetKernel::kCoopmatEmulated};
    auto neither = GpuUnet::create_checked(ctx(), shared, none_agree, 16, 1e-7);
    ASSERT_TRUE(neither) << neither.error().message;
    std::printf("%s\n", (*neither)->kernel_note().c_str());
    EXPECT_STREQ((*neither)->kernel_name(), "portable");
    EXPECT_NE((*neither)->kernel_note().find("coopmat-acc16-emulated on a 16x16 probe"), std::string::npos);
    EXPECT_NE((*neither)->kernel_note().find("rejected; coopmat-emulated on a 16x16 probe"), std::string::npos);
    EXPECT_NE((*neither)->kernel_note().find("rejected: the portable kernel runs"), std::string::npos);

    // Here (no cooperative matrices) kAuto and kAutoAcc16 (quality below "high") are the portable
    // kernel, unchecked.
    for (const DenoiseQuality quality : {DenoiseQuality::kHigh, DenoiseQuality::kBalanced, DenoiseQuality::kFast}) {
        auto automatic = GpuUnet::create(ctx(), shared, unet_kernel_for(quality));
        ASSERT_TRUE(automatic) << automatic.error().message;
        EXPECT_STREQ((*automatic)->kernel_name(), "portable");
        EXPECT_TRUE((*automatic)->kernel_note().empty());
    }
    EXPECT_EQ(unet_kernel_for(DenoiseQuality::kHigh), GpuUnetKernel::kAuto);
    EXPECT_EQ(unet_kernel_for(DenoiseQuality::kBalanced), GpuUnetKernel::kAutoAcc16);
}

// Per-layer tuning on the fast path's emulated build (the same variants as the real one): every
// layer timed in each variant, the fastest kept; the variants compute the same sums (only the
// workgroup shape and when the words are read differ), so any table gives bit-identical output. Bad tables are refused,
// and the portable kernel has nothing to tune.
TEST_F(GpuUnetTest, EmulatedFastPathTuneKeepsTheFasterVariantPerLayer) {
    const auto shared = synthetic_unet_small(test::output_dir() / "tune.tza", 12);
    ASSERT_TRUE(shared);
    // Two N-blocks per workgroup in every layer (dec_conv0's one padded): 4 pipelines for lavapipe
    // to compile on first use instead of 8 (its JIT is most of this test's time).
    setenv("HIMALAYA_GPU_UNET_NF", "2", 1);
    auto made = GpuUnet::create(ctx(), shared, GpuUnetKernel::kCoopmatEmulated);
    unsetenv("HIMALAYA_GPU_UNET_NF");
    ASSERT_TRUE(made) << made.error().message;
    GpuUnet& unet = **made;
    ASSERT_EQ(unet.variants(), (std::vector<std::string>{"rows 2", "rows 4", "rows 2 prefetch", "rows 4 prefetch"}));
    const size_t layers = shared->convs().size();
    ASSERT_EQ(unet.layer_variants(), std::vector<uint32_t>(layers, 0));
    auto tuned = unet.tune(32, 16, 1);
    ASSERT_TRUE(tuned) << tuned.error().message;
    ASSERT_EQ(tuned->size(), layers);
    for (size_t k = 0; k < layers; ++k) {
        const GpuUnetLayerTuning& t = (*tuned)[k];
        EXPECT_EQ(t.layer, shared->convs()[k].name);
        ASSERT_EQ(t.ms.size(), 4u) << t.layer;
        for (const double ms : t.ms) EXPECT_GT(ms, 0.0) << t.layer;
        EXPECT_EQ(t.variant, uint32_t(std::min_element(t.ms.begin(), t.ms.end()) - t.ms.begin()) + 1) << t.layer;
        EXPECT_EQ(unet.layer_variants()[k], t.variant) << t.layer;
        std::printf("%-12s %.3f / %.3f / %.3f / %.3f ms\n", t.layer.c_str(), t.ms[0], t.ms[1], t.ms[2], t.ms[3]);
    }
    // Every variant, and a mixed table, give the same bits.
    std::vector<std::vector<float>> outputs;
    for (const uint32_t v : {1u, 2u, 3u, 4u, 0u}) {
        std::vector<uint32_t> table(layers, v);
        if (v == 0)
            for (size_t k = 0; k < layers; ++k) table[k] = uint32_t(k % 4) + 1;
        ASSERT_TRUE(unet.set_layer_variants(table));
        auto out = unet.probe(32, 16);
        ASSERT_TRUE(out) << out.error().message;
        outputs.push_back(std::move(*out));
    }
    for (size_t i = 1; i < outputs.size(); ++i)
        EXPECT_EQ(std::memcmp(outputs[0].data(), outputs[i].data(), outputs[0].size() * sizeof(float)), 0) << i;
    bool varies = false;  // a real image, not a constant
    for (size_t i = 0; i < outputs[0].size(); i += 4) varies = varies || outputs[0][i] != outputs[0][0];
    EXPECT_TRUE(varies);
    // The sub-pixel layers' build (not the fast path's default) in each variant: the same bits too.
    setenv("HIMALAYA_GPU_UNET_SUBPIXEL", "1", 1);
    setenv("HIMALAYA_GPU_UNET_NF", "2", 1);
    auto sub = GpuUnet::create(ctx(), shared, GpuUnetKernel::kCoopmatEmulated);
    unsetenv("HIMALAYA_GPU_UNET_NF");
    unsetenv("HIMALAYA_GPU_UNET_SUBPIXEL");
    ASSERT_TRUE(sub) << sub.error().message;
    ASSERT_TRUE((*sub)->subpixel());
    std::vector<std::vector<float>> sub_outputs;
    for (const uint32_t v : {1u, 2u, 3u, 4u}) {
        ASSERT_TRUE((*sub)->set_layer_variants(std::vector<uint32_t>(layers, v)));
        auto out = (*sub)->probe(32, 16);
        ASSERT_TRUE(out) << out.error().message;
        sub_outputs.push_back(std::move(*out));
    }
    for (size_t i = 1; i < sub_outputs.size(); ++i)
        EXPECT_EQ(std::memcmp(sub_outputs[0].data(), sub_outputs[i].data(), sub_outputs[0].size() * sizeof(float)), 0)
            << "sub-pixel, variant " << i + 1;
    const std::vector<uint32_t> before = unet.layer_variants();
    const Status short_table = unet.set_layer_variants(std::vector<uint32_t>(layers - 1, 1));
    ASSERT_FALSE(short_table);
    EXPECT_EQ(short_table.error().code, ErrorCode::kInvalidArgument);
    const Status unknown = unet.set_layer_variants(std::vector<uint32_t>(layers, 5));
    ASSERT_FALSE(unknown);
    EXPECT_NE(unknown.error().message.find("variant 5 of the coopmat-emulated kernel, which has 4"), std::string::npos)
        << unknown.error().message;
    EXPECT_EQ(unet.layer_variants(), before);
    auto no_repeats = unet.tune(32, 16, 0);
    ASSERT_FALSE(no_repeats);
    EXPECT_EQ(no_repeats.error().code, ErrorCode::kInvalidArgument);
    EXPECT_EQ(unet.layer_variants(), before);

    auto portable = GpuUnet::create(ctx(), shared, GpuUnetKernel::kPortable);
    ASSERT_TRUE(portable) << portable.error().message;
    EXPECT_TRUE((*portable)->variants().empty());
    auto none = (*portable)->tune(32, 16);
    ASSERT_FALSE(none);
    EXPECT_EQ(none.error().code, ErrorCode::kUnsupported);
    EXPECT_NE(none.error().message.find("no variants to tune"), std::string::npos);
}

TEST(GpuUnetCheck, CompareKernelOutputsFollowsTheRefRule) {
    const std::vector<float> e = {1.0f, 2.0f, 3.0f, 1.0f, 0.5f, 0.25f, 0.0f, 1.0f};
    EXPECT_TRUE(compare_kernel_outputs(e, e).agree());
    EXPECT_EQ(compare_kernel_outputs(e, e).mean_rel, 0.0);
    std::vector<float> a = e;
    a[1] = 2.004f;  // relErr 0.001 on one of 6 values: agrees
    EXPECT_TRUE(compare_kernel_outputs(a, e).agree());
    a[3] = 7.0f;  // alpha is not compared
    EXPECT_TRUE(compare_kernel_outputs(a, e).agree());
    a[4] = 0.6f;  // |diff| 0.1 > 0.02, relErr 0.09 > 0.05: an outlier
    EXPECT_EQ(compare_kernel_outputs(a, e).outliers, 1u);
    EXPECT_FALSE(compare_kernel_outputs(a, e).agree());
    a = e;
    a[6] = std::numeric_limits<float>::quiet_NaN();
    EXPECT_EQ(compare_kernel_outputs(a, e).outliers, 1u);
    a = e;
    a.pop_back();
    EXPECT_FALSE(compare_kernel_outputs(a, e).agree());  // a missing value
    std::vector<float> biased = e;
    for (float& v : biased) v *= 1.02f;  // a 1 % bias everywhere: mean relErr 0.0099 > 0.005
    EXPECT_EQ(compare_kernel_outputs(biased, e).outliers, 0u);
    EXPECT_FALSE(compare_kernel_outputs(biased, e).agree());
}

TEST(GpuUnetBackend, MissingWeightsAreNotFound) {
    DenoiseBackendOptions options;
    options.name = "unet";
    options.weights = (test::output_dir() / "absent.tza").string();
    auto backend = create_gpu_unet_backend(options);
    ASSERT_FALSE(backend);
    EXPECT_EQ(backend.error().code, ErrorCode::kNotFound);
    EXPECT_NE(backend.error().message.find("absent.tza"), std::string::npos) << backend.error().message;
}

TEST(GpuUnetArena, LiveTensorsNeverOverlap) {
    std::mt19937 rng(5);
    for (int round = 0; round < 200; ++round) {
        std::vector<ArenaTensor> tensors(1 + rng() % 20);
        for (ArenaTensor& t : tensors) {
            t.size = 1 + rng() % 1000;
            t.first = int(rng() % 20);
            t.last = t.first + int(rng() % 6);
        }
        const ArenaPlan plan = plan_arena(tensors, 16);
        uint64_t live_peak = 0;
        for (int step = 0; step < 26; ++step) {
            uint64_t live = 0;
            for (const ArenaTensor& t : tensors) live += (t.first <= step && step <= t.last) ? t.size : 0;
            live_peak = std::max(live_peak, live);
        }
        EXPECT_GE(plan.size, live_peak);
        for (size_t i = 0; i < tensors.size(); ++i) {
            EXPECT_EQ(plan.offsets[i] % 16, 0u);
            EXPECT_LE(plan.offsets[i] + tensors[i].size, plan.size);
            for (size_t j = i + 1; j < tensors.size(); ++j) {
                const bool live_together = tensors[i].first <= tensors[j].last && tensors[j].first <= tensors[i].last;
                const bool overlap = plan.offsets[i] < plan.offsets[j] + tensors[j].size &&
                                     plan.offsets[j] < plan.offsets[i] + tensors[i].size;
                EXPECT_FALSE(live_together && overlap) << "round " << round << " tensors " << i << ", " << j;
            }
        }
    }
}

}  // namespace
}  // namespace himalaya::denoise

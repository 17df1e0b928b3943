// The GPU atrous filter against the CPU `atrous` backend on the same inputs: odd sizes, with and
// without albedo and normal, HDR with GPU autoexposure and with input_scale, LDR and sRGB, noisy
// aux, fast quality, NaN/Inf inputs, fp16 images, in place.
//
// Pass rule: the GPU runs the CPU's arithmetic operation for operation, tap for tap in the same
// order, fp32 throughout (the same exp approximation), so the two differ only by float rounding:
// fused multiply-adds and the device's division/sqrt (a few ulp), carried through 5 passes whose
// weights are smooth functions of the inputs. Measured on lavapipe (llvmpipe), relErr =
// |e - a| / (|e| + |a| + 0.01) (OIDN's measure): 0 (bit-identical) at 67x45, mean 6e-8 and max
// 1.6e-6 at 201x123 with fp32 output. The rule leaves headroom for devices that contract or round
// differently: mean <= 1e-5 and no value above 1e-4 with fp32 output; fp16 output adds its
// rounding (half an fp16 ulp, <= 2.5e-4 relative, where one ulp of difference before rounding may
// flip it), so there mean <= 3e-4 and each value <= 1e-3. One à-trous pass fewer gives mean 1.4e-3
// and max 8e-2, far outside (CatchesAMissingPass).
#include <himalaya/base/half.h>
#include <himalaya/denoise/atrous_backend.h>
#include <himalaya/denoise/gpu/gpu_atrous.h>
#include <himalaya/graph/gpu_transfer.h>
#include <himalaya/rhi/commands.h>

#include "support/gpu_fixture.h"
#include "support/packed_run.h"
#include "support/ref_rule.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

namespace himalaya::denoise {
namespace {

struct Case {
    uint32_t width = 67;
    uint32_t height = 45;
    bool albedo = true;
    bool normal = true;
    bool hdr = true;
    bool srgb = false;
    float input_scale = std::numeric_limits<float>::quiet_NaN();
    bool clean_aux = true;
    uint32_t iterations = 5;
    uint32_t gpu_iterations = 0;  // 0: iterations (CatchesAMissingPass sets another)
    size_t special = 0;           // pixels set to NaN, +-Inf, negatives, huge values in each input
    bool half = false;            // every image RGBA fp16 (the engine's aux and denoised images)
    bool in_place = false;        // output = color buffer
};

// RGBA fp32 images: smooth colour with noise and HDR highlights, albedo in blocks, normals in
// facets (so both guides have edges the filter must keep).
struct Inputs {
    std::vector<float> color, albedo, normal;
};

Inputs make_inputs(const Case& c) {
    std::mt19937 rng(4321);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    const size_t n = size_t(c.width) * c.height * 4;
    Inputs in{std::vector<float>(n), std::vector<float>(n), std::vector<float>(n)};
    for (uint32_t y = 0; y < c.height; ++y) {
        for (uint32_t x = 0; x < c.width; ++x) {
            const size_t p = (size_t(y) * c.width + x) * 4;
            const float base = 0.5f + 0.4f * std::sin(0.21f * float(x)) * std::cos(0.17f * float(y));
            const uint32_t block = (x / 9 + 3 * (y / 7)) % 5;
            const float facet = 0.4f * float((x + 2 * y) / 13 % 4) - 0.6f;
            for (uint32_t k = 0; k < 3; ++k) {
                float v = base * (0.4f + 1.2f * u(rng)) * (0.3f + 0.15f * float(block));
                if (c.hdr) v *= (x > c.width / 2 ? 8.0f : 1.0f) * (y % 11 == 0 && x % 5 == 0 ? 40.0f : 1.0f);
                in.color[p + k] = c.hdr ? v : std::min(v, 1.0f);
                in.albedo[p + k] = 0.15f + 0.17f * float(block) + 0.1f * float(k) + 0.01f * u(rng);
            }
            in.normal[p + 0] = facet;
            in.normal[p + 1] = std::sqrt(1.0f - facet * facet) * (1.0f + 0.02f * (u(rng) - 0.5f));
            in.normal[p + 2] = 0.05f * (u(rng) - 0.5f);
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

using LayoutInputs = test::LayoutInputs<Inputs, GpuAtrousRequest>;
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

// OIDN's --ref measure; `nonfinite` counts GPU values that are not the CPU's (the CPU's are finite).
using Errors = test::RefResult;

class GpuAtrousTest : public test::GpuTest {
protected:
    // The CPU and the GPU on one case; returns the errors (and checks the result is no copy of the input).
    Errors run(const Case& c) {
        Inputs in = make_inputs(c);
        if (c.half) {  // the CPU reference sees exactly the fp16 values the GPU reads
            for (std::vector<float>* v : {&in.color, &in.albedo, &in.normal})
                for (float& f : *v) f = base::half_to_float(base::float_to_half(f));
        }
        AtrousSettings settings;
        settings.iterations = c.iterations;
        settings.threads = 2;
        AtrousBackend cpu(settings);
        std::vector<float> expected(in.color.size(), -1.0f);
        DenoiseRequest request;
        request.color = view_of(in.color, c);
        if (c.albedo) request.albedo = view_of(in.albedo, c);
        if (c.normal) request.normal = view_of(in.normal, c);
        request.output = view_of(expected, c);
        request.hdr = c.hdr;
        request.srgb = c.srgb;
        request.input_scale = c.input_scale;
        request.clean_aux = c.clean_aux;
        const Status cpu_status = cpu.denoise(request, {});
        EXPECT_TRUE(cpu_status) << cpu_status.error().message;

        settings.iterations = c.gpu_iterations ? c.gpu_iterations : c.iterations;
        auto gpu = GpuAtrous::create(ctx(), settings);
        EXPECT_TRUE(gpu) << gpu.error().message;
        if (!gpu) return {};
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
        GpuAtrousRequest req;
        req.color = {color.handle(), bytes, 0, 0, &states[0], c.half};
        if (c.albedo) req.albedo = {albedo.handle(), bytes, 0, 0, &states[1], c.half};
        if (c.normal) req.normal = {normal.handle(), bytes, 0, 0, &states[2], c.half};
        req.output = c.in_place ? req.color : GpuUnetImage{output.handle(), bytes, 0, 0, &states[3], c.half};
        req.width = c.width;
        req.height = c.height;
        req.hdr = c.hdr;
        req.srgb = c.srgb;
        req.input_scale = c.input_scale;
        req.clean_aux = c.clean_aux;
        graph::RenderGraph graph(&ctx());
        const Status added = (*gpu)->add_passes(graph, req);
        EXPECT_TRUE(added) << added.error().message;
        if (!added) return {};
        const graph::BufferId out_id = graph.import_buffer("test output", req.output.buffer, bytes, *req.output.state);
        graph.add_pass("test readback").use(out_id, graph::Use::kHostRead);
        EXPECT_TRUE(graph.compile());
        const Status submitted = rhi::one_time_submit(ctx(), [&](VkCommandBuffer cmd) { graph.execute(cmd); });
        EXPECT_TRUE(submitted) << submitted.error().message;
        const rhi::Buffer& out = c.in_place ? color : output;
        EXPECT_TRUE(out.invalidate());
        std::vector<float> actual(in.color.size());
        if (c.half) {
            const auto* src = static_cast<const uint16_t*>(out.mapped());
            for (size_t i = 0; i < actual.size(); ++i) actual[i] = base::half_to_float(src[i]);
            for (float& f : expected) f = base::half_to_float(base::float_to_half(std::clamp(f, -65504.0f, 65504.0f)));
        } else {
            std::memcpy(actual.data(), out.mapped(), bytes);
        }
        EXPECT_EQ(actual[3], 1.0f);  // alpha

        // The filter did filter: the reference is neither flat nor the (sanitized) input.
        float lo = std::numeric_limits<float>::max(), hi = -lo;
        for (size_t i = 0; i < expected.size(); i += 4) {
            lo = std::min(lo, expected[i]);
            hi = std::max(hi, expected[i]);
        }
        EXPECT_GT(hi - lo, 1e-3f * std::max(1.0f, std::abs(hi)));
        std::vector<float> input = in.color;
        for (float& f : input) f = std::isfinite(f) ? f : 0.0f;
        EXPECT_GT(test::ref_compare(input, expected).mean_rel, 0.01);

        const Errors r = test::ref_compare(expected, actual);
        std::printf("%ux%u%s%s %s%s%s: mean relErr %.3g, max %.3g, non-finite %zu, %zu dispatches\n", c.width, c.height,
                    c.albedo ? " albedo" : "", c.normal ? " normal" : "",
                    c.hdr ? (std::isnan(c.input_scale) ? "hdr auto" : "hdr scale") : (c.srgb ? "srgb" : "ldr"),
                    c.half ? " fp16" : "", c.special ? " nan/inf" : "", r.mean_rel, r.max_rel, r.nonfinite,
                    (*gpu)->dispatch_count(c.hdr && std::isnan(c.input_scale)));
        return r;
    }

    void check(const Case& c) {
        const Errors r = run(c);
        EXPECT_EQ(r.nonfinite, 0u);
        EXPECT_LE(r.mean_rel, c.half ? 3e-4 : 1e-5);
        EXPECT_LE(r.max_rel, c.half ? 1e-3 : 1e-4);
    }
};

TEST_F(GpuAtrousTest, AlbedoNormalHdrAutoexposure) {
    check({});
}

TEST_F(GpuAtrousTest, Odd201x123) {
    Case c;
    c.width = 201;
    c.height = 123;
    check(c);
}

TEST_F(GpuAtrousTest, NoGuides) {
    Case c;
    c.albedo = c.normal = false;
    check(c);
}

TEST_F(GpuAtrousTest, AlbedoOnlyInputScale) {
    Case c;
    c.normal = false;
    c.input_scale = 0.37f;
    check(c);
}

TEST_F(GpuAtrousTest, AlbedoOnlyOdd201x123NoisyAux) {
    Case c;
    c.normal = false;
    c.clean_aux = false;
    c.width = 201;
    c.height = 123;
    check(c);
}

TEST_F(GpuAtrousTest, LdrAndSrgbNoisyAuxFast) {
    Case c;
    c.hdr = false;
    c.clean_aux = false;
    c.iterations = 4;
    check(c);
    c.srgb = true;
    c.input_scale = 0.8f;
    check(c);
}

TEST_F(GpuAtrousTest, NanInfInputs) {
    Case c;
    c.special = 60;
    c.input_scale = 1.0f;
    check(c);
}

// +Inf and huge values in the colour under autoexposure: sanitized before the bins, as on the CPU.
TEST_F(GpuAtrousTest, NanInfAutoexposureOdd201x123) {
    Case c;
    c.width = 201;
    c.height = 123;
    c.special = 30;
    check(c);
}

// The engine's formats: RGBA fp16 images, special values included, in place.
TEST_F(GpuAtrousTest, HalfImagesNanInfInPlace) {
    Case c;
    c.half = true;
    c.special = 6;
    c.in_place = true;
    check(c);
}

// The rule is tight enough to see a broken filter: one à-trous pass fewer on the GPU fails it.
TEST_F(GpuAtrousTest, CatchesAMissingPass) {
    Case c;
    c.gpu_iterations = 4;
    const Errors r = run(c);
    EXPECT_GT(r.mean_rel, 1e-3);
}

// Caller images as packed RGB (OIDN's FLOAT3 / HALF3): the same pixels as RGBA images of the same
// precision, bit for bit (test::expect_packed_matches_rgba).
TEST_F(GpuAtrousTest, PackedRgbBuffersMatchRgba) {
    const LayoutInputs c = layout_inputs(29, 21);
    auto gpu = GpuAtrous::create(ctx(), {});
    ASSERT_TRUE(gpu) << gpu.error().message;
    GpuAtrousRequest request = c.request;
    test::expect_packed_matches_rgba(ctx(), **gpu, request, c.ptrs);
}

// Sampled-image inputs (the engine stage's path): the buffer runs' pixels, bit for bit
// (test::expect_images_match_buffers).
TEST_F(GpuAtrousTest, SampledImageInputsMatchBuffers) {
    const LayoutInputs c = layout_inputs(29, 21);
    auto gpu = GpuAtrous::create(ctx(), {});
    ASSERT_TRUE(gpu) << gpu.error().message;
    GpuAtrousRequest request = c.request;
    test::expect_images_match_buffers(ctx(), **gpu, request, c.ptrs);
}

TEST_F(GpuAtrousTest, RejectsBadRequests) {
    auto gpu = GpuAtrous::create(ctx(), {});
    ASSERT_TRUE(gpu) << gpu.error().message;
    auto buffer =
        rhi::Buffer::create(ctx(), {1024, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, rhi::MemoryUsage::kGpuOnly, "x"});
    ASSERT_TRUE(buffer);
    graph::ResourceState state;
    GpuAtrousRequest req;
    req.color = req.output = {buffer->handle(), 1024, 0, 0, &state};
    req.width = 9;  // 9x8 px need 1152 bytes
    req.height = 8;
    graph::RenderGraph graph(&ctx());
    const Status small = (*gpu)->add_passes(graph, req);
    ASSERT_FALSE(small);
    EXPECT_EQ(small.error().code, ErrorCode::kInvalidArgument);
    EXPECT_NE(small.error().message.find("needs"), std::string::npos) << small.error().message;
    req.width = 8;
    req.input_scale = -1.0f;
    const Status scale = (*gpu)->add_passes(graph, req);
    ASSERT_FALSE(scale);
    EXPECT_EQ(scale.error().code, ErrorCode::kInvalidArgument);
    req.input_scale = 1.0f;
    req.normal = req.color;  // a normal without albedo, refused as on the CPU
    const Status normal = (*gpu)->add_passes(graph, req);
    ASSERT_FALSE(normal);
    EXPECT_NE(normal.error().message.find("normal requires albedo"), std::string::npos) << normal.error().message;
    // Image inputs go through the same checks as the UNet's (GpuUnetTest.RejectsBadImageInputs).
    req.normal = {};
    req.color = {};
    req.color.image = {VK_NULL_HANDLE, VK_NULL_HANDLE, VK_FORMAT_R32G32B32A32_SFLOAT, {8, 8}};
    req.color.graph_image = graph::ImageId{5};
    const Status missing = (*gpu)->add_passes(graph, req);
    ASSERT_FALSE(missing);
    EXPECT_NE(missing.error().message.find("gpu atrous: graph_image is not in this graph"), std::string::npos)
        << missing.error().message;
    graph::ResourceState image_state;
    auto image = graph::upload_image(ctx(), base::HostImage(8, 8, 4), VK_FORMAT_R32G32B32A32_SFLOAT,
                                     VK_IMAGE_USAGE_SAMPLED_BIT, image_state, "no view", graph::Use::kSampledCompute);
    ASSERT_TRUE(image) << image.error().message;
    req.color.graph_image = {};
    req.color.image.image = image->handle();  // and no view
    req.color.state = &image_state;
    const Status no_view = (*gpu)->add_passes(graph, req);
    ASSERT_FALSE(no_view);
    EXPECT_NE(no_view.error().message.find("gpu atrous: color image has no image or view"), std::string::npos)
        << no_view.error().message;
}

}  // namespace
}  // namespace himalaya::denoise

#pragma once
// One GPU run of a GPU filter (GpuUnet, GpuAtrous) with its caller images in given layouts
// (support/packed_images.h), for the layout tests of tests/denoise_gpu.
#include <himalaya/graph/gpu_transfer.h>
#include <himalaya/graph/render_graph.h>
#include <himalaya/rhi/buffer.h>
#include <himalaya/rhi/commands.h>

#include "support/packed_images.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

namespace himalaya::test {

// The host inputs of a layout test (`Inputs`: colour, albedo, normal as RGBA fp32 vectors), the
// pointers run_packed takes, and a request of their size.
template <class Inputs, class Request>
struct LayoutInputs {
    Inputs in;
    const std::vector<float>* ptrs[3];
    Request request;
    LayoutInputs(Inputs inputs, uint32_t width, uint32_t height)
        : in(std::move(inputs)), ptrs{&in.color, &in.albedo, &in.normal} {
        request.width = width;
        request.height = height;
    }
    LayoutInputs(const LayoutInputs&) = delete;
    LayoutInputs& operator=(const LayoutInputs&) = delete;
};

// Makes compute-shader storage writes visible to host reads (after a record() of the test's).
inline void compute_writes_to_host(VkCommandBuffer cmd) {
    VkMemoryBarrier2 barrier{VK_STRUCTURE_TYPE_MEMORY_BARRIER_2};
    barrier.srcStageMask = VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT;
    barrier.srcAccessMask = VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT;
    barrier.dstStageMask = VK_PIPELINE_STAGE_2_HOST_BIT;
    barrier.dstAccessMask = VK_ACCESS_2_HOST_READ_BIT;
    VkDependencyInfo dependency{VK_STRUCTURE_TYPE_DEPENDENCY_INFO};
    dependency.memoryBarrierCount = 1;
    dependency.pMemoryBarriers = &barrier;
    vkCmdPipelineBarrier2(cmd, &dependency);
}

struct PackedRun {
    std::vector<float> output;   // RGBA fp32 (alpha as stored)
    size_t changed_outside = 0;  // bytes_changed_outside of the output buffer
};

// Runs `filter.add_passes(graph, request)` with colour / albedo / normal (RGBA fp32 host images;
// null: absent) in layouts[0..2] and the output in layouts[3], or written over the colour when
// `in_place` (then layouts[3] is unused). `request` carries everything but the images. With
// `record`: filter.record() into a command buffer of the test's, every state null (images left
// ready for sampling by their upload, buffers written by the host before the submission).
template <class Filter, class Request>
PackedRun run_packed(rhi::Context& ctx, Filter& filter, Request request, const std::vector<float>* const inputs[3],
                     const ImageLayout layouts[4], bool in_place, bool record = false) {
    const uint32_t w = request.width, h = request.height;
    PackedRun run;
    rhi::Buffer buffers[4];
    rhi::Image textures[3];
    graph::ResourceState states[4];
    decltype(request.color)* images[4] = {&request.color, &request.albedo, &request.normal, &request.output};
    const std::vector<float> blank(size_t(w) * h * 4, -1.0f);
    graph::RenderGraph graph(&ctx);
    for (int i = 0; i < 4; ++i) {
        if (i < 3 && !inputs[i]) continue;
        if (i == 3 && in_place) break;
        if (layouts[i].image) {
            const uint32_t pw = w + layouts[i].pad, ph = h + layouts[i].pad;
            base::HostImage host(pw, ph, 4, 1e4f);
            for (uint32_t y = 0; y < h; ++y)
                std::copy_n(inputs[i]->begin() + std::ptrdiff_t(y) * w * 4, w * 4,
                            host.pixels.begin() + size_t(y) * pw * 4);
            const VkFormat format = layouts[i].unorm8 ? VK_FORMAT_R8G8B8A8_UNORM
                                    : layouts[i].half ? VK_FORMAT_R16G16B16A16_SFLOAT
                                                      : VK_FORMAT_R32G32B32A32_SFLOAT;
            auto texture = graph::upload_image(ctx, host, format, VK_IMAGE_USAGE_SAMPLED_BIT, states[i], "test input",
                                               graph::Use::kSampledCompute);
            EXPECT_TRUE(texture) << texture.error().message;
            if (!texture) return run;
            textures[i] = std::move(*texture);
            const graph::ImportedImage imported{textures[i].handle(),      textures[i].view(), format, {pw, ph},
                                                VK_IMAGE_ASPECT_COLOR_BIT, textures[i].usage()};
            *images[i] = {};
            if (layouts[i].in_graph)
                images[i]->graph_image = graph.import_image("test input image", imported, states[i]);
            else
                images[i]->image = imported, images[i]->state = record ? nullptr : &states[i];
            continue;
        }
        const std::vector<uint8_t> bytes = pack_image(i < 3 ? *inputs[i] : blank, w, h, layouts[i]);
        auto buffer = rhi::Buffer::create(
            ctx, {bytes.size(), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, rhi::MemoryUsage::kGpuToCpu, "test image"});
        EXPECT_TRUE(buffer);
        if (!buffer) return run;
        std::memcpy(buffer->mapped(), bytes.data(), bytes.size());
        EXPECT_TRUE(buffer->flush());
        buffers[i] = std::move(*buffer);
        *images[i] = {buffers[i].handle(),           bytes.size(),    layouts[i].first, layouts[i].row,
                      record ? nullptr : &states[i], layouts[i].half, layouts[i].rgb};
    }
    if (in_place) request.output = request.color;
    const int out = in_place ? 0 : 3;
    if (record) {
        Status recorded;
        const Status submitted = rhi::one_time_submit(ctx, [&](VkCommandBuffer cmd) {
            recorded = filter.record(cmd, request);
            compute_writes_to_host(cmd);
        });
        EXPECT_TRUE(submitted) << submitted.error().message;
        EXPECT_TRUE(recorded) << recorded.error().message;
        if (!recorded) return run;
    } else {
        const Status added = filter.add_passes(graph, request);
        EXPECT_TRUE(added) << added.error().message;
        if (!added) return run;
        const graph::BufferId id =
            graph.import_buffer("test output", buffers[out].handle(), buffers[out].size(), states[out]);
        graph.add_pass("test readback").use(id, graph::Use::kHostRead);
        EXPECT_TRUE(graph.compile());
        const Status submitted = rhi::one_time_submit(ctx, [&](VkCommandBuffer cmd) { graph.execute(cmd); });
        EXPECT_TRUE(submitted) << submitted.error().message;
    }
    EXPECT_TRUE(buffers[out].invalidate());
    const auto* bytes = static_cast<const uint8_t*>(buffers[out].mapped());
    const ImageLayout& layout = layouts[out];
    run.output = unpack_image(bytes, w, h, layout);
    run.changed_outside = bytes_changed_outside(bytes, buffers[out].size(), w, h, layout);
    return run;
}

// The layout check of both GPU filters, in two precision sets so that every format is tried in
// every slot: (A) colour fp32, albedo fp16, normal fp32, then (B) colour fp16, albedo fp32, normal
// fp16; each as RGBA and as packed RGB at odd first pixels and strides (fp16 pixels straddle 4-byte
// words, rows end just before a word another pixel does not use, and one tight fp16 buffer ends
// half-way into its last word). A: output fp16 and fp32, then in place over the packed fp32
// colour; B: in place over the packed fp16 colour. The packed runs give the RGBA runs' pixels bit
// for bit and change no byte outside the output image. `output_only`: only A's packed fp16 output
// against RGBA (another kernel's output epilogue, on inputs the first check covered).
template <class Filter, class Request>
void expect_packed_matches_rgba(rhi::Context& ctx, Filter& filter, const Request& request,
                                const std::vector<float>* const inputs[3], bool output_only = false) {
    ImageLayout rgba[4] = {{}, {true, false}, {}, {true, false}};
    const PackedRun rgba16 = run_packed(ctx, filter, request, inputs, rgba, false);
    ASSERT_EQ(rgba16.output.size(), size_t(request.width) * request.height * 4);
    EXPECT_EQ(rgba16.output[3], 1.0f);
    rgba[3].half = false;
    const PackedRun rgba32 = output_only ? rgba16 : run_packed(ctx, filter, request, inputs, rgba, false);
    if (!output_only) {
        EXPECT_GT(rgb_mismatches(rgba16.output, rgba32.output), 0u);  // fp16 output is rounded
    }
    ImageLayout packed[4] = {{false, true, 1, 31}, {true, true, 3, 33}, {false, true, 0, 0}, {true, true, 1, 31}};
    const PackedRun rgb16 = run_packed(ctx, filter, request, inputs, packed, false);
    EXPECT_EQ(rgb_mismatches(rgb16.output, rgba16.output), 0u);
    EXPECT_EQ(rgb16.changed_outside, 0u);
    if (output_only) return;
    packed[3] = {false, true, 2, 0};
    const PackedRun rgb32 = run_packed(ctx, filter, request, inputs, packed, false);
    EXPECT_EQ(rgb_mismatches(rgb32.output, rgba32.output), 0u);
    EXPECT_EQ(rgb32.changed_outside, 0u);
    const PackedRun in_place = run_packed(ctx, filter, request, inputs, packed, true);
    EXPECT_EQ(rgb_mismatches(in_place.output, rgba32.output), 0u);
    EXPECT_EQ(in_place.changed_outside, 0u);

    const ImageLayout rgba_b[4] = {{true, false}, {}, {true, false}, {true, false}};
    const PackedRun b16 = run_packed(ctx, filter, request, inputs, rgba_b, false);
    // The colour ends on an even pixel index (2 + 20 x 31 + 28): half of its last word is padding.
    const ImageLayout packed_b[4] = {{true, true, 2, 31}, {false, true, 3, 30}, {true, true, 5, 0}, {}};
    ASSERT_EQ(packed_bytes(request.width, request.height, packed_b[0]) % 6, 2u);
    const PackedRun b_in_place = run_packed(ctx, filter, request, inputs, packed_b, true);
    EXPECT_EQ(rgb_mismatches(b_in_place.output, b16.output), 0u);
    EXPECT_EQ(b_in_place.changed_outside, 0u);
}

// Sampled-image inputs against buffers: colour, albedo and normal as RGBA32F / RGBA16F images in
// both precision sets of expect_packed_matches_rgba, one set with every input an image (once with
// add_passes, once with record() and null states; the colour 3 px larger than the request), then
// colour a packed buffer with albedo and normal images; the other set mixed (colour and normal
// images, albedo a packed buffer) with its colour imported into the graph by the caller
// (graph_image); an RGBA8 UNORM albedo against its 8-bit values in a buffer: each gives the buffer
// run's pixels bit for bit.
template <class Filter, class Request>
void expect_images_match_buffers(rhi::Context& ctx, Filter& filter, const Request& request,
                                 const std::vector<float>* const inputs[3]) {
    const ImageLayout a_buffers[4] = {{}, {true, false}, {}, {}};
    const PackedRun a = run_packed(ctx, filter, request, inputs, a_buffers, false);
    ASSERT_EQ(a.output.size(), size_t(request.width) * request.height * 4);
    ImageLayout a_images[4] = {{}, {true, false}, {}, {}};
    for (int i = 0; i < 3; ++i) a_images[i].image = true;
    a_images[0].pad = 3;
    EXPECT_EQ(rgb_mismatches(run_packed(ctx, filter, request, inputs, a_images, false).output, a.output), 0u);
    EXPECT_EQ(rgb_mismatches(run_packed(ctx, filter, request, inputs, a_images, false, true).output, a.output), 0u);
    ImageLayout a_aux_images[4] = {{false, true, 1, 31}, {true, false}, {}, {}};
    a_aux_images[1].image = a_aux_images[2].image = true;
    EXPECT_EQ(rgb_mismatches(run_packed(ctx, filter, request, inputs, a_aux_images, false).output, a.output), 0u);

    const ImageLayout b_buffers[4] = {{true, false}, {}, {true, false}, {true, false}};
    const PackedRun b = run_packed(ctx, filter, request, inputs, b_buffers, false);
    EXPECT_GT(rgb_mismatches(b.output, a.output), 0u);  // other inputs: another image
    ImageLayout b_mixed[4] = {{true, false}, {false, true, 3, 30}, {true, false}, {true, false}};
    b_mixed[0].image = b_mixed[0].in_graph = true;
    b_mixed[2].image = true;
    EXPECT_EQ(rgb_mismatches(run_packed(ctx, filter, request, inputs, b_mixed, false).output, b.output), 0u);

    // The 8-bit values as lavapipe converts UNORM (k x (1/255) in fp32; the spec allows other
    // roundings, so on another device this comparison may need a tolerance).
    std::vector<float> albedo8 = *inputs[1];
    for (float& v : albedo8) v = float(std::lround(std::clamp(v, 0.0f, 1.0f) * 255.0f)) * (1.0f / 255.0f);
    const std::vector<float>* const inputs8[3] = {inputs[0], &albedo8, inputs[2]};
    const ImageLayout c_buffers[4] = {};
    const PackedRun c = run_packed(ctx, filter, request, inputs8, c_buffers, false);
    ImageLayout c_image[4] = {{}, {}, {}, {}};
    c_image[1].image = c_image[1].unorm8 = true;
    EXPECT_EQ(rgb_mismatches(run_packed(ctx, filter, request, inputs8, c_image, false).output, c.output), 0u);
}

}  // namespace himalaya::test

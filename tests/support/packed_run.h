#pragma once
// One GPU run of a GPU filter (GpuUnet, GpuAtrous) with its caller images in given layouts
// (support/packed_images.h), for the layout tests of tests/denoise_gpu.
#include <himalaya/graph/render_graph.h>
#include <himalaya/rhi/buffer.h>
#include <himalaya/rhi/commands.h>

#include "support/packed_images.h"

#include <gtest/gtest.h>

namespace himalaya::test {

struct PackedRun {
    std::vector<float> output;   // RGBA fp32 (alpha as stored)
    size_t changed_outside = 0;  // bytes_changed_outside of the output buffer
};

// Runs `filter.add_passes(graph, request)` with colour / albedo / normal (RGBA fp32 host images;
// null: absent) in layouts[0..2] and the output in layouts[3], or written over the colour when
// `in_place` (then layouts[3] is unused). `request` carries everything but the images.
template <class Filter, class Request>
PackedRun run_packed(rhi::Context& ctx, Filter& filter, Request request, const std::vector<float>* const inputs[3],
                     const ImageLayout layouts[4], bool in_place) {
    const uint32_t w = request.width, h = request.height;
    PackedRun run;
    rhi::Buffer buffers[4];
    graph::ResourceState states[4];
    decltype(request.color)* images[4] = {&request.color, &request.albedo, &request.normal, &request.output};
    const std::vector<float> blank(size_t(w) * h * 4, -1.0f);
    for (int i = 0; i < 4; ++i) {
        if (i < 3 && !inputs[i]) continue;
        if (i == 3 && in_place) break;
        const std::vector<uint8_t> bytes = pack_image(i < 3 ? *inputs[i] : blank, w, h, layouts[i]);
        auto buffer = rhi::Buffer::create(
            ctx, {bytes.size(), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, rhi::MemoryUsage::kGpuToCpu, "test image"});
        EXPECT_TRUE(buffer);
        if (!buffer) return run;
        std::memcpy(buffer->mapped(), bytes.data(), bytes.size());
        EXPECT_TRUE(buffer->flush());
        buffers[i] = std::move(*buffer);
        *images[i] = {buffers[i].handle(), bytes.size(),    layouts[i].first, layouts[i].row,
                      &states[i],          layouts[i].half, layouts[i].rgb};
    }
    if (in_place) request.output = request.color;
    const int out = in_place ? 0 : 3;
    graph::RenderGraph graph(&ctx);
    const Status added = filter.add_passes(graph, request);
    EXPECT_TRUE(added) << added.error().message;
    if (!added) return run;
    const graph::BufferId id =
        graph.import_buffer("test output", buffers[out].handle(), buffers[out].size(), states[out]);
    graph.add_pass("test readback").use(id, graph::Use::kHostRead);
    EXPECT_TRUE(graph.compile());
    const Status submitted = rhi::one_time_submit(ctx, [&](VkCommandBuffer cmd) { graph.execute(cmd); });
    EXPECT_TRUE(submitted) << submitted.error().message;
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

}  // namespace himalaya::test

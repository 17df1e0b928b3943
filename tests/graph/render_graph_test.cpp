// Barrier derivation of the render graph, without a GPU (fake handles; compile() only).
#include <himalaya/base/host_image.h>
#include <himalaya/graph/render_graph.h>

#include <gtest/gtest.h>

#include <array>
#include <cstddef>

using namespace himalaya::graph;
using namespace himalaya::base;  // NOLINT: test code

namespace {

// Fake handles: distinct, never dereferenced addresses (one byte each) in this array.
std::array<std::byte, 2048> fake_handles;

template <typename Handle>
Handle fake_handle(size_t id) {
    return reinterpret_cast<Handle>(&fake_handles.at(id));
}

ImportedImage fake_image(size_t id) {
    ImportedImage img;
    img.image = fake_handle<VkImage>(id);
    img.view = fake_handle<VkImageView>(id + 1000);
    img.format = VK_FORMAT_R32G32B32A32_SFLOAT;
    img.extent = {8, 8};
    return img;
}

VkBuffer fake_buffer(size_t id) {
    return fake_handle<VkBuffer>(id);
}

}  // namespace

TEST(RenderGraph, FirstUseTransitionsWithoutWaiting) {
    RenderGraph graph;
    ResourceState state;
    const ImageId img = graph.import_image("accumulation", fake_image(1), state);
    graph.add_pass("trace").use(img, Use::kStorageWriteCompute);
    ASSERT_TRUE(graph.compile());
    ASSERT_EQ(graph.barriers_before(0).size(), 1u);
    const BarrierRecord& b = graph.barriers_before(0)[0];
    EXPECT_EQ(b.src_stage, VK_PIPELINE_STAGE_2_NONE);
    EXPECT_EQ(b.old_layout, VK_IMAGE_LAYOUT_UNDEFINED);
    EXPECT_EQ(b.new_layout, VK_IMAGE_LAYOUT_GENERAL);
    EXPECT_EQ(b.dst_stage, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT);
}

TEST(RenderGraph, ReadAfterWriteWaitsAndMakesVisible) {
    RenderGraph graph;
    ResourceState state;
    const ImageId img = graph.import_image("hdr", fake_image(1), state);
    graph.add_pass("write").use(img, Use::kStorageWriteCompute);
    graph.add_pass("read").use(img, Use::kSampledFragment);
    ASSERT_TRUE(graph.compile());
    ASSERT_EQ(graph.barriers_before(1).size(), 1u);
    const BarrierRecord& b = graph.barriers_before(1)[0];
    EXPECT_EQ(b.src_stage, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT);
    EXPECT_EQ(b.src_access, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT);
    EXPECT_EQ(b.dst_stage, VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT);
    EXPECT_EQ(b.dst_access, VK_ACCESS_2_SHADER_SAMPLED_READ_BIT);
    EXPECT_EQ(b.old_layout, VK_IMAGE_LAYOUT_GENERAL);
    EXPECT_EQ(b.new_layout, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL);
}

TEST(RenderGraph, ReadAfterReadInSameLayoutNeedsNoBarrier) {
    RenderGraph graph;
    ResourceState state;
    const ImageId img = graph.import_image("hdr", fake_image(1), state);
    graph.add_pass("write").use(img, Use::kTransferDst);
    graph.add_pass("read 1").use(img, Use::kSampledFragment);
    graph.add_pass("read 2").use(img, Use::kSampledFragment);
    ASSERT_TRUE(graph.compile());
    EXPECT_EQ(graph.barriers_before(1).size(), 1u);
    EXPECT_TRUE(graph.barriers_before(2).empty());
}

TEST(RenderGraph, ReadAtNewStageGetsVisibilityBarrier) {
    RenderGraph graph;
    ResourceState state;
    const ImageId img = graph.import_image("hdr", fake_image(1), state);
    graph.add_pass("write").use(img, Use::kTransferDst);
    graph.add_pass("fragment read").use(img, Use::kSampledFragment);
    graph.add_pass("compute read").use(img, Use::kSampledCompute);
    ASSERT_TRUE(graph.compile());
    ASSERT_EQ(graph.barriers_before(2).size(), 1u);
    const BarrierRecord& b = graph.barriers_before(2)[0];
    EXPECT_EQ(b.old_layout, b.new_layout);
    EXPECT_EQ(b.dst_stage, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT);
}

TEST(RenderGraph, WriteAfterReadWaitsForAllReaders) {
    RenderGraph graph;
    ResourceState state;
    const BufferId buf = graph.import_buffer("staging", fake_buffer(7), 64, state);
    graph.add_pass("write").use(buf, Use::kTransferDst);
    graph.add_pass("read a").use(buf, Use::kStorageReadCompute);
    graph.add_pass("read b").use(buf, Use::kUniformRead);
    graph.add_pass("overwrite").use(buf, Use::kTransferDst);
    ASSERT_TRUE(graph.compile());
    ASSERT_EQ(graph.barriers_before(3).size(), 1u);
    const BarrierRecord& b = graph.barriers_before(3)[0];
    EXPECT_FALSE(b.is_image);
    EXPECT_NE(b.src_stage & VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, 0u);
    EXPECT_NE(b.src_stage & VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT, 0u);
    EXPECT_EQ(b.src_access, VK_ACCESS_2_NONE);  // WAR: execution dependency only
    EXPECT_EQ(b.dst_access, VK_ACCESS_2_TRANSFER_WRITE_BIT);
}

TEST(RenderGraph, HostReadAfterCopyGetsHostBarrier) {
    RenderGraph graph;
    ResourceState img_state, buf_state;
    const ImageId img = graph.import_image("accumulation", fake_image(1), img_state);
    const BufferId buf = graph.import_buffer("readback", fake_buffer(2), 1024, buf_state);
    graph.add_pass("trace").use(img, Use::kStorageWriteCompute);
    graph.add_pass("readback").use(img, Use::kTransferSrc).use(buf, Use::kTransferDst);
    graph.add_pass("host").use(buf, Use::kHostRead);
    ASSERT_TRUE(graph.compile());
    ASSERT_EQ(graph.barriers_before(2).size(), 1u);
    const BarrierRecord& b = graph.barriers_before(2)[0];
    EXPECT_EQ(b.src_stage, VK_PIPELINE_STAGE_2_ALL_TRANSFER_BIT);
    EXPECT_EQ(b.src_access, VK_ACCESS_2_TRANSFER_WRITE_BIT);
    EXPECT_EQ(b.dst_stage, VK_PIPELINE_STAGE_2_HOST_BIT);
    EXPECT_EQ(b.dst_access, VK_ACCESS_2_HOST_READ_BIT);
}

TEST(RenderGraph, StateCarriesAcrossFrames) {
    ResourceState state;
    RenderGraph graph;
    const ImageId img = graph.import_image("accumulation", fake_image(1), state);
    graph.add_pass("trace").use(img, Use::kStorageReadWriteCompute);
    graph.add_pass("tonemap").use(img, Use::kSampledFragment);
    ASSERT_TRUE(graph.compile());
    graph.commit_states();
    EXPECT_EQ(state.layout, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL);

    graph.reset();
    const ImageId again = graph.import_image("accumulation", fake_image(1), state);
    graph.add_pass("trace").use(again, Use::kStorageReadWriteCompute);
    ASSERT_TRUE(graph.compile());
    ASSERT_EQ(graph.barriers_before(0).size(), 1u);
    const BarrierRecord& b = graph.barriers_before(0)[0];
    // Frame N+1's write waits for frame N's fragment read (the original graph emitted nothing).
    EXPECT_NE(b.src_stage & VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT, 0u);
    EXPECT_EQ(b.old_layout, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL);
    EXPECT_EQ(b.new_layout, VK_IMAGE_LAYOUT_GENERAL);
}

TEST(RenderGraph, SwapchainChainsToAcquireAndEndsInPresent) {
    RenderGraph graph;
    ResourceState state = swapchain_acquire_state();
    ImportOptions options;
    options.preserve = false;
    options.final_layout = VK_IMAGE_LAYOUT_PRESENT_SRC_KHR;
    const ImageId sc = graph.import_image("swapchain", fake_image(3), state, options);
    graph.add_pass("tonemap").use(sc, Use::kColorAttachmentWrite);
    ASSERT_TRUE(graph.compile());
    ASSERT_EQ(graph.barriers_before(0).size(), 1u);
    EXPECT_EQ(graph.barriers_before(0)[0].src_stage, VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT);
    EXPECT_EQ(graph.barriers_before(0)[0].old_layout, VK_IMAGE_LAYOUT_UNDEFINED);
    ASSERT_EQ(graph.final_barriers().size(), 1u);
    EXPECT_EQ(graph.final_barriers()[0].new_layout, VK_IMAGE_LAYOUT_PRESENT_SRC_KHR);
    EXPECT_EQ(graph.final_barriers()[0].src_access, VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT);
}

TEST(RenderGraph, NoBarrierForUntouchedReadOnlyUse) {
    ResourceState state;
    state.layout = VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL;  // e.g. a texture uploaded long ago, visible
    state.write_stage = VK_PIPELINE_STAGE_2_NONE;
    RenderGraph graph;
    const ImageId img = graph.import_image("texture", fake_image(4), state);
    graph.add_pass("draw").use(img, Use::kSampledFragment);
    ASSERT_TRUE(graph.compile());
    EXPECT_TRUE(graph.barriers_before(0).empty());
}

TEST(RenderGraph, RejectsUseOfWrongKind) {
    RenderGraph graph;
    ResourceState s1, s2;
    const ImageId img = graph.import_image("img", fake_image(1), s1);
    graph.add_pass("bad").use(img, Use::kHostRead);
    EXPECT_FALSE(graph.compile());
    graph.reset();
    const BufferId buf = graph.import_buffer("buf", fake_buffer(1), 4, s2);
    graph.add_pass("bad").use(buf, Use::kSampledFragment);
    const himalaya::Status st = graph.compile();
    ASSERT_FALSE(st);
    EXPECT_NE(st.error().message.find("image use"), std::string::npos);
}

TEST(RenderGraph, ImportingTheSameResourceTwiceKeepsOneBarrierChain) {
    // A pass recorded twice into one graph (bench loops) imports its own buffer twice: the second
    // write must still wait for the first.
    RenderGraph graph;
    ResourceState state, image_state;
    const BufferId a = graph.import_buffer("histogram", fake_buffer(7), 1024, state);
    graph.add_pass("first").use(a, Use::kStorageReadWriteCompute);
    const BufferId b = graph.import_buffer("histogram", fake_buffer(7), 1024, state);
    EXPECT_EQ(a, b);
    graph.add_pass("second").use(b, Use::kStorageReadWriteCompute);
    const ImageId i = graph.import_image("lut", fake_image(3), image_state);
    EXPECT_EQ(graph.import_image("lut", fake_image(3), image_state), i);
    ResourceState other;
    EXPECT_NE(graph.import_buffer("histogram", fake_buffer(8), 1024, other), a);
    ASSERT_TRUE(graph.compile());
    ASSERT_EQ(graph.barriers_before(1).size(), 1u);
    EXPECT_FALSE(graph.barriers_before(1)[0].is_image);
    EXPECT_EQ(graph.barriers_before(1)[0].src_stage, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT);
}

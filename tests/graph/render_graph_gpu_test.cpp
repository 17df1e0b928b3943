// The render graph's derived barriers on lavapipe under synchronization validation: read after
// write, write after read, host reads, and accesses carried across frames in flight. Any
// validation message fails the test (GpuTest).
#include <himalaya/base/host_image.h>
#include <himalaya/graph/render_graph.h>
#include <himalaya/rhi/buffer.h>
#include <himalaya/rhi/commands.h>
#include <himalaya/rhi/image.h>

#include "support/gpu_fixture.h"

#include <cstring>
#include <string>
#include <vector>

using namespace himalaya;
using base::HostImage;
using graph::Use;

namespace {

constexpr uint32_t kSize = 16;

VkBufferImageCopy whole_image() {
    VkBufferImageCopy region{};
    region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
    region.imageExtent = {kSize, kSize, 1};
    return region;
}

}  // namespace

class RenderGraphGpu : public test::GpuTest {
protected:
    void SetUp() override {
        test::GpuTest::SetUp();
        if (!ctx_) return;
        auto img =
            rhi::Image::create(ctx(), {kSize, kSize, VK_FORMAT_R32_UINT,
                                       VK_IMAGE_USAGE_TRANSFER_SRC_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT, "image"});
        auto src = rhi::Buffer::create(ctx(), {VkDeviceSize{kSize} * kSize * 4,
                                               VK_BUFFER_USAGE_TRANSFER_SRC_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                                               rhi::MemoryUsage::kGpuOnly, "source"});
        ASSERT_TRUE(img && src);
        image_ = std::move(*img);
        source_ = std::move(*src);
        for (auto& rb : readback_) {
            auto b = rhi::Buffer::create(ctx(), {VkDeviceSize{kSize} * kSize * 4, VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                                                 rhi::MemoryUsage::kGpuToCpu, "readback"});
            ASSERT_TRUE(b);
            rb = std::move(*b);
        }
    }
    uint32_t word(uint32_t readback, uint32_t index) {
        EXPECT_TRUE(readback_[readback].invalidate());
        uint32_t v = 0;
        std::memcpy(&v, static_cast<const char*>(readback_[readback].mapped()) + size_t(index) * 4, 4);
        return v;
    }
    void TearDown() override {
        image_.reset();  // resources go before the device
        source_.reset();
        for (auto& rb : readback_) rb.reset();
        test::GpuTest::TearDown();
    }
    graph::ImportedImage imported() const {
        return {image_.handle(), VK_NULL_HANDLE, image_.format(), image_.extent()};
    }

    rhi::Image image_;
    rhi::Buffer source_;
    std::array<rhi::Buffer, 4> readback_;
    graph::ResourceState image_state_, source_state_;
    std::array<graph::ResourceState, 4> readback_state_;
};

TEST_F(RenderGraphGpu, ReadAfterWriteChainToTheHost) {
    graph::RenderGraph graph(&ctx());
    const auto src = graph.import_buffer("source", source_.handle(), source_.size(), source_state_);
    const auto img = graph.import_image("image", imported(), image_state_, {false, std::nullopt});
    const auto rb = graph.import_buffer("readback", readback_[0].handle(), readback_[0].size(), readback_state_[0]);
    graph.add_pass("fill").use(src, Use::kTransferDst).execute([&](VkCommandBuffer cmd) {
        vkCmdFillBuffer(cmd, source_.handle(), 0, VK_WHOLE_SIZE, 7u);
    });
    graph.add_pass("to image")
        .use(src, Use::kTransferSrc)
        .use(img, Use::kTransferDst)
        .execute([&](VkCommandBuffer cmd) {
            const VkBufferImageCopy r = whole_image();
            vkCmdCopyBufferToImage(cmd, source_.handle(), image_.handle(), VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, &r);
        });
    graph.add_pass("to readback")
        .use(img, Use::kTransferSrc)
        .use(rb, Use::kTransferDst)
        .execute([&](VkCommandBuffer cmd) {
            const VkBufferImageCopy r = whole_image();
            vkCmdCopyImageToBuffer(cmd, image_.handle(), VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, readback_[0].handle(), 1,
                                   &r);
        });
    graph.add_pass("host").use(rb, Use::kHostRead);
    ASSERT_TRUE(graph.compile());
    EXPECT_EQ(graph.barriers_before(1).size(), 2u);  // source RAW + image UNDEFINED→TRANSFER_DST
    EXPECT_EQ(graph.barriers_before(3).size(), 1u);  // TRANSFER→HOST
    ASSERT_TRUE(rhi::one_time_submit(ctx(), [&](VkCommandBuffer cmd) { graph.execute(cmd); }));
    EXPECT_EQ(word(0, 0), 7u);
    EXPECT_EQ(word(0, kSize * kSize - 1), 7u);
}

// The after-pass hook (profilers' timestamps) runs once per pass, after that pass's commands and
// before the next pass's, passes without commands included; it stays set across reset().
TEST_F(RenderGraphGpu, AfterPassHookFollowsEachPass) {
    graph::RenderGraph graph(&ctx());
    std::vector<std::string> events;
    graph.set_after_pass([&](VkCommandBuffer, uint32_t pass) { events.push_back("after " + std::to_string(pass)); });
    for (int frame = 0; frame < 2; ++frame) {
        graph.reset();
        events.clear();
        const auto rb = graph.import_buffer("readback", readback_[0].handle(), readback_[0].size(), readback_state_[0]);
        graph.add_pass("fill").use(rb, Use::kTransferDst).execute([&](VkCommandBuffer cmd) {
            events.emplace_back("fill");
            vkCmdFillBuffer(cmd, readback_[0].handle(), 0, VK_WHOLE_SIZE, 3u);
        });
        graph.add_pass("host").use(rb, Use::kHostRead);
        ASSERT_TRUE(graph.compile());
        ASSERT_TRUE(rhi::one_time_submit(ctx(), [&](VkCommandBuffer cmd) { graph.execute(cmd); }));
        EXPECT_EQ(events, (std::vector<std::string>{"fill", "after 0", "after 1"})) << "frame " << frame;
        EXPECT_EQ(word(0, 0), 3u);
    }
}

TEST_F(RenderGraphGpu, WriteAfterReadWaitsForTheReader) {
    graph::RenderGraph graph(&ctx());
    const auto img = graph.import_image("image", imported(), image_state_, {false, std::nullopt});
    const auto rb0 = graph.import_buffer("readback 0", readback_[0].handle(), readback_[0].size(), readback_state_[0]);
    const auto rb1 = graph.import_buffer("readback 1", readback_[1].handle(), readback_[1].size(), readback_state_[1]);
    auto clear = [&](uint32_t value) {
        return [this, value](VkCommandBuffer cmd) {
            VkClearColorValue c{};
            c.uint32[0] = value;
            const VkImageSubresourceRange range{VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
            vkCmdClearColorImage(cmd, image_.handle(), VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, &c, 1, &range);
        };
    };
    auto copy = [&](uint32_t i) {
        return [this, i](VkCommandBuffer cmd) {
            const VkBufferImageCopy r = whole_image();
            vkCmdCopyImageToBuffer(cmd, image_.handle(), VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, readback_[i].handle(), 1,
                                   &r);
        };
    };
    graph.add_pass("clear 1").use(img, Use::kTransferDst).execute(clear(1));
    graph.add_pass("read 1").use(img, Use::kTransferSrc).use(rb0, Use::kTransferDst).execute(copy(0));
    graph.add_pass("clear 2").use(img, Use::kTransferDst).execute(clear(2));  // WAR against "read 1"
    graph.add_pass("read 2").use(img, Use::kTransferSrc).use(rb1, Use::kTransferDst).execute(copy(1));
    graph.add_pass("host").use(rb0, Use::kHostRead).use(rb1, Use::kHostRead);
    ASSERT_TRUE(graph.compile());
    ASSERT_TRUE(rhi::one_time_submit(ctx(), [&](VkCommandBuffer cmd) { graph.execute(cmd); }));
    EXPECT_EQ(word(0, 5), 1u);
    EXPECT_EQ(word(1, 5), 2u);
}

TEST_F(RenderGraphGpu, StateCarriedAcrossFramesInFlight) {
    auto ring = rhi::FrameRing::create(ctx());
    ASSERT_TRUE(ring);
    graph::RenderGraph graph(&ctx());
    for (uint32_t frame = 0; frame < 6; ++frame) {
        auto cmd = ring->begin();
        ASSERT_TRUE(cmd);
        graph.reset();
        const uint32_t slot = frame % 4;
        const auto img = graph.import_image("image", imported(), image_state_);  // contents carried
        const auto rb =
            graph.import_buffer("readback", readback_[slot].handle(), readback_[slot].size(), readback_state_[slot]);
        graph.add_pass("clear").use(img, Use::kTransferDst).execute([&, frame](VkCommandBuffer c) {
            VkClearColorValue v{};
            v.uint32[0] = 100 + frame;
            const VkImageSubresourceRange range{VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
            vkCmdClearColorImage(c, image_.handle(), VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, &v, 1, &range);
        });
        graph.add_pass("read")
            .use(img, Use::kTransferSrc)
            .use(rb, Use::kTransferDst)
            .execute([&, slot](VkCommandBuffer c) {
                const VkBufferImageCopy r = whole_image();
                vkCmdCopyImageToBuffer(c, image_.handle(), VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL,
                                       readback_[slot].handle(), 1, &r);
            });
        graph.add_pass("host").use(rb, Use::kHostRead);
        ASSERT_TRUE(graph.compile());
        if (frame > 0) {
            // The first use of a frame waits for the previous frame's read (no "top of pipe" reset).
            ASSERT_FALSE(graph.barriers_before(0).empty());
            EXPECT_NE(graph.barriers_before(0)[0].src_stage, VK_PIPELINE_STAGE_2_NONE);
        }
        graph.execute(*cmd);
        ASSERT_TRUE(ring->submit());
    }
    ASSERT_TRUE(ctx().wait_idle());
    EXPECT_EQ(word(1, 0), 105u);  // frame 5 used slot 1
    EXPECT_EQ(word(0, 0), 104u);
}

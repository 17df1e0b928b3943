#include <himalaya/rhi/buffer.h>
#include <himalaya/rhi/commands.h>
#include <himalaya/rhi/context.h>
#include <himalaya/rhi/image.h>
#include <himalaya/rhi/timestamps.h>

#include "support/gpu_fixture.h"
#include "support/test_env.h"

#include <atomic>
#include <cstring>
#include <thread>

using namespace himalaya;
using himalaya::test::GpuTest;

TEST(Devices, EnumerateFindsLavapipe) {
    himalaya::test::ensure_test_environment();
    auto devices = rhi::enumerate_devices();
    ASSERT_TRUE(devices) << devices.error().message;
    ASSERT_FALSE(devices->empty());
    bool found = false;
    for (const auto& d : *devices) {
        if (d.name.find("llvmpipe") != std::string::npos) {
            found = true;
            EXPECT_EQ(d.type, VK_PHYSICAL_DEVICE_TYPE_CPU);
            EXPECT_TRUE(d.features.timestamps);
            EXPECT_FALSE(d.features.descriptor_indexing);  // lavapipe 22.3 lacks it
        }
    }
    EXPECT_TRUE(found);
}

TEST(Devices, UnknownSelectorIsAClearError) {
    himalaya::test::ensure_test_environment();
    rhi::ContextOptions options;
    options.device = "no-such-gpu";
    auto ctx = rhi::Context::create(options);
    ASSERT_FALSE(ctx);
    EXPECT_EQ(ctx.error().code, ErrorCode::kNotFound);
    EXPECT_NE(ctx.error().message.find("no-such-gpu"), std::string::npos);
    EXPECT_NE(ctx.error().message.find("llvmpipe"), std::string::npos);  // lists what exists
}

TEST(Devices, SelectByIndexAndName) {
    himalaya::test::ensure_test_environment();
    rhi::ContextOptions by_index;
    by_index.device = "0";
    auto a = rhi::Context::create(by_index);
    ASSERT_TRUE(a) << a.error().message;
    rhi::ContextOptions by_name;
    by_name.device = "LLVMPIPE";
    auto b = rhi::Context::create(by_name);
    ASSERT_TRUE(b) << b.error().message;
    EXPECT_NE((*b)->info().name.find("llvmpipe"), std::string::npos);
}

class ContextTest : public GpuTest {};

TEST_F(ContextTest, CreatesVulkan13DeviceWithValidation) {
    // On in every run but the ThreadSanitizer one (test_validation_enabled says why).
    EXPECT_EQ(ctx().validation_enabled(), himalaya::test::test_validation_enabled());
    EXPECT_GE(ctx().info().api_version, VK_API_VERSION_1_3);
    EXPECT_NE(ctx().allocator(), VK_NULL_HANDLE);
}

TEST_F(ContextTest, MappedBuffersAndOneTimeSubmitFill) {
    auto buf =
        rhi::Buffer::create(ctx(), {256, VK_BUFFER_USAGE_TRANSFER_DST_BIT, rhi::MemoryUsage::kGpuToCpu, "readback"});
    ASSERT_TRUE(buf) << buf.error().message;
    ASSERT_NE(buf->mapped(), nullptr);
    const VkBuffer handle = buf->handle();
    ASSERT_TRUE(rhi::one_time_submit(ctx(), [&](VkCommandBuffer cmd) {
        vkCmdFillBuffer(cmd, handle, 0, 256, 0xdeadbeefu);
        VkBufferMemoryBarrier2 b{VK_STRUCTURE_TYPE_BUFFER_MEMORY_BARRIER_2};
        b.srcStageMask = VK_PIPELINE_STAGE_2_CLEAR_BIT;
        b.srcAccessMask = VK_ACCESS_2_TRANSFER_WRITE_BIT;
        b.dstStageMask = VK_PIPELINE_STAGE_2_HOST_BIT;
        b.dstAccessMask = VK_ACCESS_2_HOST_READ_BIT;
        b.srcQueueFamilyIndex = b.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
        b.buffer = handle;
        b.size = VK_WHOLE_SIZE;
        VkDependencyInfo dep{VK_STRUCTURE_TYPE_DEPENDENCY_INFO};
        dep.bufferMemoryBarrierCount = 1;
        dep.pBufferMemoryBarriers = &b;
        vkCmdPipelineBarrier2(cmd, &dep);
    }));
    ASSERT_TRUE(buf->invalidate());
    uint32_t word = 0;
    std::memcpy(&word, static_cast<const char*>(buf->mapped()) + 128, 4);
    EXPECT_EQ(word, 0xdeadbeefu);
}

TEST_F(ContextTest, DeferredDestructionWaitsForTheGpu) {
    // A submission blocked on a timeline semaphore keeps the GPU "busy" until the host signals it.
    auto gate = rhi::TimelineSemaphore::create(ctx(), 0, "gate");
    ASSERT_TRUE(gate);
    auto ring = rhi::FrameRing::create(ctx());
    ASSERT_TRUE(ring);
    ASSERT_TRUE(ring->begin());
    // Requested while the frame is being recorded: it may still use the object.
    bool destroyed = false;
    ctx().defer_destroy([&] { destroyed = true; });
    VkSemaphoreSubmitInfo wait{VK_STRUCTURE_TYPE_SEMAPHORE_SUBMIT_INFO};
    wait.semaphore = gate->handle();
    wait.value = 1;
    wait.stageMask = VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT;
    ASSERT_TRUE(ring->submit({&wait, 1}));
    ctx().collect();
    EXPECT_FALSE(destroyed) << "ran while the submission recorded with it was still pending";
    ASSERT_TRUE(gate->signal(1));
    ASSERT_TRUE(ctx().wait(ctx().last_submitted_value()));
    ctx().collect();
    EXPECT_TRUE(destroyed);
}

// Host-driven frames: destruction requested during host frame N waits until the host timeline
// reaches N, whether we read the host's semaphore or the host reports completion itself.
TEST_F(ContextTest, DeferredDestructionFollowsTheHostTimeline) {
    auto host = rhi::TimelineSemaphore::create(ctx(), 0, "host timeline");
    ASSERT_TRUE(host);
    ctx().set_host_timeline(host->handle());
    ctx().begin_host_submission(5);
    bool first = false;
    ctx().defer_destroy([&] { first = true; });
    EXPECT_EQ(ctx().recording_point().host, 5u);
    ctx().collect();
    EXPECT_FALSE(first);
    ASSERT_TRUE(host->signal(4));
    ctx().collect();
    EXPECT_FALSE(first) << "ran before the host frame that may use it completed";
    ASSERT_TRUE(host->signal(5));
    ctx().collect();
    EXPECT_TRUE(first);

    ctx().set_host_timeline(VK_NULL_HANDLE);
    ctx().begin_host_submission(7);
    bool second = false;
    ctx().defer_destroy([&] { second = true; });
    ctx().host_completed(6);
    ctx().collect();
    EXPECT_FALSE(second);
    EXPECT_FALSE(ctx().reached(ctx().submitted_point()));
    ctx().host_completed(7);
    ctx().collect();
    EXPECT_TRUE(second);
    EXPECT_TRUE(ctx().reached(ctx().submitted_point()));
}

TEST_F(ContextTest, TimelineSemaphoreWaitInSlicesFromAnotherThread) {
    auto sem = rhi::TimelineSemaphore::create(ctx(), 0, "test timeline");
    ASSERT_TRUE(sem);
    EXPECT_EQ(sem->wait(1, 1'000'000), VK_TIMEOUT);
    // The denoiser's pattern: a worker waits in short slices for a value the GPU signals.
    std::atomic<bool> reached{false};
    std::thread worker([&] {
        for (int i = 0; i < 5000 && !reached; ++i) {
            const VkResult r = sem->wait(3, 2'000'000);
            if (r == VK_SUCCESS) reached = true;
        }
    });
    VkSemaphoreSubmitInfo signal{VK_STRUCTURE_TYPE_SEMAPHORE_SUBMIT_INFO};
    signal.semaphore = sem->handle();
    signal.value = 3;
    signal.stageMask = VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT;
    ASSERT_TRUE(ctx().submit({}, {}, {&signal, 1}));
    worker.join();
    EXPECT_TRUE(reached);
    EXPECT_EQ(sem->value(), 3u);
}

TEST_F(ContextTest, FrameRingAlternatesSlots) {
    auto ring = rhi::FrameRing::create(ctx());
    ASSERT_TRUE(ring);
    for (uint32_t i = 0; i < 5; ++i) {
        EXPECT_EQ(ring->frame_index(), i % ctx().frames_in_flight());
        ASSERT_TRUE(ring->begin());
        ASSERT_TRUE(ring->submit());
    }
    EXPECT_EQ(ring->frame_number(), 5u);
}

// The device-lost seam (ContextFaults): the N-th submission and every later one fail as a lost
// device would, nothing is submitted (the timeline stays where it was), and waiting and
// destruction afterwards are clean.
TEST(ContextFaults, DeviceLostAtSubmitFailsThatSubmissionAndEveryLaterOne) {
    rhi::ContextOptions options;
    options.faults.device_lost_at_submit = 3;
    auto ctx = himalaya::test::make_test_context(options);
    ASSERT_TRUE(ctx);
    {
        auto ring = rhi::FrameRing::create(*ctx);
        ASSERT_TRUE(ring);
        for (uint64_t i = 1; i <= 4; ++i) {
            ASSERT_TRUE(ring->begin());
            auto value = ring->submit();
            if (i < 3) {
                ASSERT_TRUE(value) << value.error().message;
                EXPECT_EQ(*value, i);
                continue;
            }
            ASSERT_FALSE(value);
            EXPECT_EQ(value.error().code, ErrorCode::kDeviceLost);
            EXPECT_EQ(value.error().vk_result, int32_t(VK_ERROR_DEVICE_LOST));
            EXPECT_NE(value.error().message.find("vkQueueSubmit2 failed: VK_ERROR_DEVICE_LOST"), std::string::npos)
                << value.error().message;
        }
        EXPECT_EQ(ctx->last_submitted_value(), 2u);
        EXPECT_FALSE(rhi::one_time_submit(*ctx, [](VkCommandBuffer) {}));
        ASSERT_TRUE(ctx->wait(2));
        ASSERT_TRUE(ctx->wait_idle());
    }
    EXPECT_EQ(ctx->validation_message_count(), 0u) << ctx->last_validation_message();
}

TEST_F(ContextTest, TimestampsMeasureWork) {
    auto timer = rhi::GpuTimer::create(ctx(), 2);
    ASSERT_TRUE(timer) << timer.error().message;
    auto buf =
        rhi::Buffer::create(ctx(), {1 << 20, VK_BUFFER_USAGE_TRANSFER_DST_BIT, rhi::MemoryUsage::kGpuOnly, "fill"});
    ASSERT_TRUE(buf);
    ASSERT_TRUE(rhi::one_time_submit(ctx(), [&](VkCommandBuffer cmd) {
        timer->begin(cmd);
        timer->write(cmd, 0);
        vkCmdFillBuffer(cmd, buf->handle(), 0, VK_WHOLE_SIZE, 0);
        timer->write(cmd, 1);
    }));
    auto ticks = timer->read(2);
    ASSERT_TRUE(ticks);
    EXPECT_GE((*ticks)[1], (*ticks)[0]);
}

TEST_F(ContextTest, ImagesAndEmptySizeError) {
    auto img = rhi::Image::create(
        ctx(), {16, 8, VK_FORMAT_R32G32B32A32_SFLOAT, VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_STORAGE_BIT, "img"});
    ASSERT_TRUE(img) << img.error().message;
    EXPECT_EQ(img->byte_size(), 16u * 8u * 16u);
    auto bad = rhi::Image::create(ctx(), {0, 8, VK_FORMAT_R8G8B8A8_SRGB, VK_IMAGE_USAGE_SAMPLED_BIT, "bad"});
    ASSERT_FALSE(bad);
    EXPECT_EQ(bad.error().code, ErrorCode::kInvalidArgument);
}

// Canary: proves synchronization validation is really on, so "zero messages" in other tests means
// something. A write-after-write without a barrier must be reported.
TEST(Validation, SynchronizationHazardIsReported) {
    if (!himalaya::test::test_validation_enabled()) GTEST_SKIP() << "validation off (HIMALAYA_TEST_VALIDATION=0)";
    auto ctx = himalaya::test::make_test_context();
    ASSERT_TRUE(ctx);
    auto buf =
        rhi::Buffer::create(*ctx, {1024, VK_BUFFER_USAGE_TRANSFER_DST_BIT, rhi::MemoryUsage::kGpuOnly, "hazard"});
    ASSERT_TRUE(buf);
    ASSERT_TRUE(rhi::one_time_submit(*ctx, [&](VkCommandBuffer cmd) {
        vkCmdFillBuffer(cmd, buf->handle(), 0, VK_WHOLE_SIZE, 1);
        vkCmdFillBuffer(cmd, buf->handle(), 0, VK_WHOLE_SIZE, 2);  // WAW hazard: no barrier
    }));
    EXPECT_GE(ctx->validation_message_count(), 1u);
    EXPECT_NE(ctx->last_validation_message().find("SYNC-HAZARD"), std::string::npos) << ctx->last_validation_message();
}

// A host application's handles: Himalaya works on them and never destroys them.
TEST_F(ContextTest, WrapsHostHandlesWithoutOwningThem) {
    rhi::ExternalHandles host{ctx().instance(), ctx().physical_device(), ctx().device(),
                              ctx().queue(),    ctx().queue_family(),    VK_NULL_HANDLE};
    {
        auto wrapped = rhi::Context::wrap(host);
        ASSERT_TRUE(wrapped) << wrapped.error().message;
        EXPECT_FALSE((*wrapped)->owns_device());
        EXPECT_NE((*wrapped)->allocator(), VK_NULL_HANDLE);  // its own VMA allocator on the host device
        auto buf = rhi::Buffer::create(**wrapped,
                                       {64, VK_BUFFER_USAGE_TRANSFER_DST_BIT, rhi::MemoryUsage::kGpuOnly, "wrapped"});
        ASSERT_TRUE(buf);
        ASSERT_TRUE(rhi::one_time_submit(
            **wrapped, [&](VkCommandBuffer cmd) { vkCmdFillBuffer(cmd, buf->handle(), 0, VK_WHOLE_SIZE, 1u); }));
    }
    // The host device is still alive and usable after the wrapper is gone.
    ASSERT_TRUE(rhi::one_time_submit(ctx(), [](VkCommandBuffer) {}));
    auto missing = rhi::Context::wrap({});
    ASSERT_FALSE(missing);
    EXPECT_EQ(missing.error().code, ErrorCode::kInvalidArgument);
}

// wrap() reports what the host says it enabled, never what the device merely supports; the frame
// count is the host's choice.
TEST_F(ContextTest, WrapTakesTheEnabledFeaturesAndFrameCount) {
    rhi::ExternalHandles host{ctx().instance(), ctx().physical_device(), ctx().device(),
                              ctx().queue(),    ctx().queue_family(),    ctx().allocator()};
    host.enabled.shader_float16 = false;
    host.enabled.descriptor_indexing = false;
    host.enabled.cooperative_matrix = true;  // a host that enabled it (we trust it, we do not probe)
    host.frames_in_flight = 3;
    auto wrapped = rhi::Context::wrap(host);
    ASSERT_TRUE(wrapped) << wrapped.error().message;
    EXPECT_FALSE((*wrapped)->info().features.shader_float16);
    EXPECT_FALSE((*wrapped)->info().features.descriptor_indexing);
    EXPECT_TRUE((*wrapped)->info().features.cooperative_matrix);
    EXPECT_EQ((*wrapped)->info().features.timestamps, ctx().info().features.timestamps);  // a limit, read
    EXPECT_EQ((*wrapped)->frames_in_flight(), 3u);
    auto ring = rhi::FrameRing::create(**wrapped);
    ASSERT_TRUE(ring);
    for (uint32_t i = 0; i < 4; ++i) {
        ASSERT_TRUE(ring->begin());
        EXPECT_EQ(ring->frame_index(), i % 3);
        ASSERT_TRUE(ring->submit());
    }
    ASSERT_TRUE((*wrapped)->wait_idle());
    ring->reset();
    host.frames_in_flight = 0;
    auto bad = rhi::Context::wrap(host);
    ASSERT_FALSE(bad);
    EXPECT_EQ(bad.error().code, ErrorCode::kInvalidArgument);
    host.frames_in_flight = rhi::kMaxFramesInFlight + 1;
    EXPECT_FALSE(rhi::Context::wrap(host));
}

// A standalone host renderer embedding Himalaya (docs/integration.md quotes it).
//
// The host owns everything: its Vulkan instance (with the validation layer and synchronization
// validation), device, queue, VMA allocator, command pools, its own timeline semaphore and frame
// counter, and its own vkQueueSubmit2 calls. It uploads a synthetic noisy HDR image with its own
// staging copy, denoises it asynchronously with Himalaya's à-trous backend, tonemaps it with the
// TonemappingPass straight into its own command buffers, and, while submissions are in flight,
// switches the target format (sRGB -> UNORM) and the extent. It writes the last frame to a PNG and
// exits non-zero on any validation message or when no denoised frame was shown.
//
// Usage: himalaya_embed OUTPUT.png      (VK_DRIVER_FILES may select a driver, e.g. lavapipe)
#include <himalaya/denoise/atrous_backend.h>
#include <himalaya/denoise/denoiser.h>
#include <himalaya/graph/frame_resources.h>
#include <himalaya/io/image_io.h>
#include <himalaya/passes/tonemapping_pass.h>
#include <himalaya/rhi/context.h>

#include <vk_mem_alloc.h>
#include <vulkan/vulkan.h>

#include <array>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <random>
#include <string>
#include <thread>
#include <vector>

namespace {

std::atomic<int> g_validation_messages{0};

VKAPI_ATTR VkBool32 VKAPI_CALL on_message(VkDebugUtilsMessageSeverityFlagBitsEXT, VkDebugUtilsMessageTypeFlagsEXT,
                                          const VkDebugUtilsMessengerCallbackDataEXT* data, void*) {
    ++g_validation_messages;
    std::fprintf(stderr, "validation: %s\n", data->pMessage);
    return VK_FALSE;
}

#define CHECK_VK(call)                                                       \
    do {                                                                     \
        const VkResult r_ = (call);                                          \
        if (r_ != VK_SUCCESS) {                                              \
            std::fprintf(stderr, "embed: %s failed (%d)\n", #call, int(r_)); \
            std::exit(1);                                                    \
        }                                                                    \
    } while (false)

template <typename T>
T check(himalaya::Result<T> r, const char* what) {
    if (!r) {
        std::fprintf(stderr, "embed: %s: %s\n", what, r.error().message.c_str());
        std::exit(1);
    }
    return std::move(*r);
}
void check(const himalaya::Status& s, const char* what) {
    if (!s) {
        std::fprintf(stderr, "embed: %s: %s\n", what, s.error().message.c_str());
        std::exit(1);
    }
}

// The host's own Vulkan objects.
struct Host {
    VkInstance instance = VK_NULL_HANDLE;
    VkDebugUtilsMessengerEXT messenger = VK_NULL_HANDLE;
    VkPhysicalDevice physical = VK_NULL_HANDLE;
    VkDevice device = VK_NULL_HANDLE;
    VkQueue queue = VK_NULL_HANDLE;
    uint32_t family = 0;
    VmaAllocator allocator = VK_NULL_HANDLE;
    VkSemaphore timeline = VK_NULL_HANDLE;  // frame N signals N
};

struct HostImage {
    VkImage image = VK_NULL_HANDLE;
    VmaAllocation allocation = VK_NULL_HANDLE;
    VkImageView view = VK_NULL_HANDLE;
    VkImageLayout layout = VK_IMAGE_LAYOUT_UNDEFINED;
};

struct HostBuffer {
    VkBuffer buffer = VK_NULL_HANDLE;
    VmaAllocation allocation = VK_NULL_HANDLE;
    void* mapped = nullptr;
};

Host make_host() {
    Host h;
    VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
    app.pApplicationName = "himalaya_embed";
    app.apiVersion = VK_API_VERSION_1_3;
    const char* layers[] = {"VK_LAYER_KHRONOS_validation"};
    const char* extensions[] = {VK_EXT_DEBUG_UTILS_EXTENSION_NAME};
    const VkValidationFeatureEnableEXT enables[] = {VK_VALIDATION_FEATURE_ENABLE_SYNCHRONIZATION_VALIDATION_EXT};
    VkDebugUtilsMessengerCreateInfoEXT messenger{VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
    messenger.messageSeverity =
        VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
    messenger.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT |
                            VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                            VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
    messenger.pfnUserCallback = on_message;
    VkValidationFeaturesEXT features{VK_STRUCTURE_TYPE_VALIDATION_FEATURES_EXT, &messenger};
    features.enabledValidationFeatureCount = 1;
    features.pEnabledValidationFeatures = enables;
    VkInstanceCreateInfo info{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO, &features};
    info.pApplicationInfo = &app;
    info.enabledLayerCount = 1;
    info.ppEnabledLayerNames = layers;
    info.enabledExtensionCount = 1;
    info.ppEnabledExtensionNames = extensions;
    CHECK_VK(vkCreateInstance(&info, nullptr, &h.instance));
    auto create_messenger = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(h.instance, "vkCreateDebugUtilsMessengerEXT"));
    CHECK_VK(create_messenger(h.instance, &messenger, nullptr, &h.messenger));

    uint32_t count = 1;
    VkResult r = vkEnumeratePhysicalDevices(h.instance, &count, &h.physical);
    if ((r != VK_SUCCESS && r != VK_INCOMPLETE) || count == 0) {
        std::fprintf(stderr, "embed: no Vulkan device\n");
        std::exit(3);
    }
    uint32_t families = 0;
    vkGetPhysicalDeviceQueueFamilyProperties(h.physical, &families, nullptr);
    std::vector<VkQueueFamilyProperties> props(families);
    vkGetPhysicalDeviceQueueFamilyProperties(h.physical, &families, props.data());
    for (uint32_t i = 0; i < families; ++i) {
        if ((props[i].queueFlags & VK_QUEUE_GRAPHICS_BIT) && (props[i].queueFlags & VK_QUEUE_COMPUTE_BIT)) {
            h.family = i;
            break;
        }
    }
    // The host enables exactly what Himalaya needs, and tells it so (ExternalHandles::enabled).
    VkPhysicalDeviceVulkan12Features f12{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_2_FEATURES};
    f12.timelineSemaphore = VK_TRUE;
    VkPhysicalDeviceVulkan13Features f13{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_3_FEATURES, &f12};
    f13.dynamicRendering = VK_TRUE;
    f13.synchronization2 = VK_TRUE;
    const float priority = 1.0f;
    VkDeviceQueueCreateInfo queue{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
    queue.queueFamilyIndex = h.family;
    queue.queueCount = 1;
    queue.pQueuePriorities = &priority;
    VkDeviceCreateInfo device{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO, &f13};
    device.queueCreateInfoCount = 1;
    device.pQueueCreateInfos = &queue;
    CHECK_VK(vkCreateDevice(h.physical, &device, nullptr, &h.device));
    vkGetDeviceQueue(h.device, h.family, 0, &h.queue);

    // The host's own allocator (VMA's implementation is compiled into himalaya::rhi).
    VmaAllocatorCreateInfo alloc{};
    alloc.vulkanApiVersion = VK_API_VERSION_1_3;
    alloc.instance = h.instance;
    alloc.physicalDevice = h.physical;
    alloc.device = h.device;
    CHECK_VK(vmaCreateAllocator(&alloc, &h.allocator));

    VkSemaphoreTypeCreateInfo type{VK_STRUCTURE_TYPE_SEMAPHORE_TYPE_CREATE_INFO};
    type.semaphoreType = VK_SEMAPHORE_TYPE_TIMELINE;
    VkSemaphoreCreateInfo sem{VK_STRUCTURE_TYPE_SEMAPHORE_CREATE_INFO, &type};
    CHECK_VK(vkCreateSemaphore(h.device, &sem, nullptr, &h.timeline));
    return h;
}

HostImage make_image(const Host& h, VkFormat format, VkExtent2D extent, VkImageUsageFlags usage) {
    HostImage img;
    VkImageCreateInfo info{VK_STRUCTURE_TYPE_IMAGE_CREATE_INFO};
    info.imageType = VK_IMAGE_TYPE_2D;
    info.format = format;
    info.extent = {extent.width, extent.height, 1};
    info.mipLevels = 1;
    info.arrayLayers = 1;
    info.samples = VK_SAMPLE_COUNT_1_BIT;
    info.tiling = VK_IMAGE_TILING_OPTIMAL;
    info.usage = usage;
    VmaAllocationCreateInfo alloc{};
    alloc.usage = VMA_MEMORY_USAGE_AUTO_PREFER_DEVICE;
    CHECK_VK(vmaCreateImage(h.allocator, &info, &alloc, &img.image, &img.allocation, nullptr));
    VkImageViewCreateInfo view{VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO};
    view.image = img.image;
    view.viewType = VK_IMAGE_VIEW_TYPE_2D;
    view.format = format;
    view.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
    CHECK_VK(vkCreateImageView(h.device, &view, nullptr, &img.view));
    return img;
}

void destroy_image(const Host& h, HostImage& img) {
    if (img.view) vkDestroyImageView(h.device, img.view, nullptr);
    if (img.image) vmaDestroyImage(h.allocator, img.image, img.allocation);
    img = {};
}

HostBuffer make_buffer(const Host& h, VkDeviceSize size, VkBufferUsageFlags usage) {
    HostBuffer b;
    VkBufferCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
    info.size = size;
    info.usage = usage;
    VmaAllocationCreateInfo alloc{};
    alloc.usage = VMA_MEMORY_USAGE_AUTO;
    alloc.flags = VMA_ALLOCATION_CREATE_HOST_ACCESS_RANDOM_BIT | VMA_ALLOCATION_CREATE_MAPPED_BIT;
    VmaAllocationInfo out{};
    CHECK_VK(vmaCreateBuffer(h.allocator, &info, &alloc, &b.buffer, &b.allocation, &out));
    b.mapped = out.pMappedData;
    return b;
}

// One sync2 image barrier recorded by the host (Himalaya records none into a host's images).
void barrier(VkCommandBuffer cmd, HostImage& img, VkImageLayout layout, VkPipelineStageFlags2 src_stage,
             VkAccessFlags2 src_access, VkPipelineStageFlags2 dst_stage, VkAccessFlags2 dst_access) {
    VkImageMemoryBarrier2 b{VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER_2};
    b.srcStageMask = src_stage;
    b.srcAccessMask = src_access;
    b.dstStageMask = dst_stage;
    b.dstAccessMask = dst_access;
    b.oldLayout = img.layout;
    b.newLayout = layout;
    b.srcQueueFamilyIndex = b.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
    b.image = img.image;
    b.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
    VkDependencyInfo dep{VK_STRUCTURE_TYPE_DEPENDENCY_INFO};
    dep.imageMemoryBarrierCount = 1;
    dep.pImageMemoryBarriers = &b;
    vkCmdPipelineBarrier2(cmd, &dep);
    img.layout = layout;
}

constexpr VkPipelineStageFlags2 kTransfer = VK_PIPELINE_STAGE_2_ALL_TRANSFER_BIT;
constexpr VkPipelineStageFlags2 kFragment = VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT;
constexpr VkPipelineStageFlags2 kColor = VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT;

// The path-traced inputs a host would produce: a noisy RGBA32F beauty, RGBA16F albedo and normal.
struct Inputs {
    VkExtent2D extent{};
    HostImage beauty, albedo, normal, denoised, target;
    HostBuffer staging;  // upload of the synthetic inputs; later the PNG readback
    bool uploaded = false;
};

uint16_t to_half(float f) {
    uint32_t x;
    std::memcpy(&x, &f, 4);
    const uint32_t sign = (x >> 16) & 0x8000u;
    const int32_t exp = int32_t((x >> 23) & 0xff) - 127 + 15;
    if (exp <= 0) return uint16_t(sign);
    if (exp >= 31) return uint16_t(sign | 0x7c00u);
    return uint16_t(sign | (uint32_t(exp) << 10) | ((x >> 13) & 0x3ffu));
}

Inputs make_inputs(const Host& h, VkExtent2D e, VkFormat target_format, uint32_t seed) {
    Inputs in;
    in.extent = e;
    const VkImageUsageFlags src =
        VK_IMAGE_USAGE_TRANSFER_DST_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT | VK_IMAGE_USAGE_SAMPLED_BIT;
    in.beauty = make_image(h, VK_FORMAT_R32G32B32A32_SFLOAT, e, src);
    in.albedo = make_image(h, VK_FORMAT_R16G16B16A16_SFLOAT, e, src);
    in.normal = make_image(h, VK_FORMAT_R16G16B16A16_SFLOAT, e, src);
    in.denoised =
        make_image(h, VK_FORMAT_R16G16B16A16_SFLOAT, e, VK_IMAGE_USAGE_TRANSFER_DST_BIT | VK_IMAGE_USAGE_SAMPLED_BIT);
    in.target = make_image(h, target_format, e, VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT);
    const size_t px = size_t(e.width) * e.height;
    in.staging = make_buffer(h, px * (16 + 8 + 8), VK_BUFFER_USAGE_TRANSFER_SRC_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT);
    auto* beauty = static_cast<float*>(in.staging.mapped);
    auto* aux = reinterpret_cast<uint16_t*>(beauty + px * 4);
    std::mt19937 rng(seed);
    std::exponential_distribution<float> noise(1.0f);  // one-sample Monte Carlo look: mean 1, heavy tail
    for (uint32_t y = 0; y < e.height; ++y) {
        for (uint32_t x = 0; x < e.width; ++x) {
            const size_t i = size_t(y) * e.width + x;
            const bool right = x > e.width / 2;
            const float base[3] = {right ? 0.8f : 0.2f, 0.5f * float(y) / float(e.height), right ? 0.1f : 0.7f};
            const float n = noise(rng);
            for (int c = 0; c < 3; ++c) beauty[i * 4 + c] = base[c] * n;
            beauty[i * 4 + 3] = 1.0f;
            for (int c = 0; c < 3; ++c) aux[i * 4 + c] = to_half(base[c]);  // albedo: clean
            aux[i * 4 + 3] = to_half(1.0f);
            const float normal[4] = {0.0f, 0.0f, 1.0f, 1.0f};
            for (int c = 0; c < 4; ++c) aux[px * 4 + i * 4 + c] = to_half(normal[c]);  // normal: facing the camera
        }
    }
    return in;
}

void destroy_inputs(const Host& h, Inputs& in) {
    for (HostImage* img : {&in.beauty, &in.albedo, &in.normal, &in.denoised, &in.target}) destroy_image(h, *img);
    vmaDestroyBuffer(h.allocator, in.staging.buffer, in.staging.allocation);
}

void copy_in(VkCommandBuffer cmd, const Inputs& in, VkDeviceSize offset, const HostImage& img) {
    VkBufferImageCopy region{};
    region.bufferOffset = offset;
    region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
    region.imageExtent = {in.extent.width, in.extent.height, 1};
    vkCmdCopyBufferToImage(cmd, in.staging.buffer, img.image, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, &region);
}

}  // namespace

int main(int argc, char** argv) {
    if (argc != 2) {
        std::fprintf(stderr, "usage: himalaya_embed OUTPUT.png\n");
        return 2;
    }
    namespace hm = himalaya;
    Host h = make_host();

    // 1. Himalaya on the host's handles: what the host enabled, its frame count, its timeline.
    hm::rhi::ExternalHandles handles{h.instance, h.physical, h.device, h.queue, h.family, h.allocator};
    handles.enabled = {};  // only the core features Himalaya requires; no descriptor indexing
    handles.frames_in_flight = 2;
    auto ctx = check(hm::rhi::Context::wrap(handles), "wrap");
    ctx->set_host_timeline(h.timeline);

    auto resources = check(hm::graph::FrameResources::create(*ctx), "frame resources");
    VkFormat target_format = VK_FORMAT_R8G8B8A8_SRGB;
    auto tonemap = check(hm::passes::TonemappingPass::create(*ctx, *resources, target_format), "tonemapping pass");
    hm::denoise::DenoiserOptions options;
    options.backend.name = "atrous";
    options.backend_factory = hm::denoise::create_atrous_backend;  // the one backend this host links
    auto denoiser = check(hm::denoise::Denoiser::create(*ctx, options), "denoiser");

    // The host's per-frame command pools.
    std::array<VkCommandPool, 2> pools{};
    std::array<VkCommandBuffer, 2> cmds{};
    for (uint32_t i = 0; i < 2; ++i) {
        VkCommandPoolCreateInfo pool{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
        pool.queueFamilyIndex = h.family;
        CHECK_VK(vkCreateCommandPool(h.device, &pool, nullptr, &pools[i]));
        VkCommandBufferAllocateInfo alloc{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
        alloc.commandPool = pools[i];
        alloc.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
        alloc.commandBufferCount = 1;
        CHECK_VK(vkAllocateCommandBuffers(h.device, &alloc, &cmds[i]));
    }

    std::vector<Inputs> retired;  // inputs of an old extent, freed once the GPU is done with them
    Inputs in = make_inputs(h, {96, 64}, target_format, 1);
    uint32_t generation = 1;
    uint32_t shown_generation = 0;
    uint32_t uploads = 0;
    constexpr uint64_t kFrames = 400;
    uint64_t frame = 0;
    bool final_written = false;
    for (frame = 1; frame <= kFrames && !final_written; ++frame) {
        const uint32_t slot = uint32_t(frame % 2);
        // The slot's command buffer is free once the frame that last used it (frame - 2) finished.
        if (frame > 2) {
            const uint64_t wait_value = frame - 2;
            VkSemaphoreWaitInfo wait{VK_STRUCTURE_TYPE_SEMAPHORE_WAIT_INFO};
            wait.semaphoreCount = 1;
            wait.pSemaphores = &h.timeline;
            wait.pValues = &wait_value;
            CHECK_VK(vkWaitSemaphores(h.device, &wait, UINT64_MAX));
        }
        ctx->collect();  // runs Himalaya's deferred destructions that the host timeline has released

        // 2. Changes while earlier submissions are still in flight.
        if (frame == 12) {  // the target format: the pass rebuilds its pipeline, the old one waits
            target_format = VK_FORMAT_R8G8B8A8_UNORM;
            check(tonemap->set_target_format(target_format), "set_target_format");
            retired.push_back(in);
            Inputs next = make_inputs(h, in.extent, target_format, 1);
            in = next;
            ++generation;
            denoiser->cancel_stale(generation);
        }
        if (frame == 24) {  // the extent: a new generation at 128x80
            retired.push_back(in);
            in = make_inputs(h, {128, 80}, target_format, 2);
            ++generation;
            denoiser->on_resize(in.extent.width, in.extent.height);
        }

        CHECK_VK(vkResetCommandPool(h.device, pools[slot], 0));
        VkCommandBuffer cmd = cmds[slot];
        VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
        begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
        CHECK_VK(vkBeginCommandBuffer(cmd, &begin));
        ctx->begin_host_submission(frame);  // this frame's submission signals `frame` on h.timeline

        if (!in.uploaded) {  // the host's own upload of its "path-traced" images
            const size_t px = size_t(in.extent.width) * in.extent.height;
            for (HostImage* img : {&in.beauty, &in.albedo, &in.normal}) {
                barrier(cmd, *img, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, VK_PIPELINE_STAGE_2_NONE, 0, kTransfer,
                        VK_ACCESS_2_TRANSFER_WRITE_BIT);
            }
            copy_in(cmd, in, 0, in.beauty);
            copy_in(cmd, in, px * 16, in.albedo);
            copy_in(cmd, in, px * 24, in.normal);
            for (HostImage* img : {&in.beauty, &in.albedo, &in.normal}) {
                barrier(cmd, *img, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL, kTransfer, VK_ACCESS_2_TRANSFER_WRITE_BIT,
                        kFragment | kTransfer, VK_ACCESS_2_SHADER_SAMPLED_READ_BIT | VK_ACCESS_2_TRANSFER_READ_BIT);
            }
            in.uploaded = true;
        }

        // 3. The denoiser, recorded into the host's command buffer.
        std::vector<VkSemaphoreSubmitInfo> signals;
        bool upload_recorded = false;
        if (denoiser->poll_upload_ready(generation)) {
            barrier(cmd, in.denoised, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, kFragment, 0, kTransfer,
                    VK_ACCESS_2_TRANSFER_WRITE_BIT);
            check(denoiser->record_upload(cmd, in.denoised.image), "record_upload");
            barrier(cmd, in.denoised, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL, kTransfer,
                    VK_ACCESS_2_TRANSFER_WRITE_BIT, kFragment, VK_ACCESS_2_SHADER_SAMPLED_READ_BIT);
            upload_recorded = true;
        } else if (shown_generation != generation && denoiser->state() == hm::denoise::DenoiseState::kIdle) {
            auto accepted =
                check(denoiser->request_denoise(generation, 1, in.extent.width, in.extent.height), "request");
            if (accepted) {
                for (HostImage* img : {&in.beauty, &in.albedo, &in.normal}) {
                    barrier(cmd, *img, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, kFragment | kTransfer, 0, kTransfer,
                            VK_ACCESS_2_TRANSFER_READ_BIT);
                }
                check(denoiser->record_readback(cmd, in.beauty.image, in.albedo.image, in.normal.image), "readback");
                for (HostImage* img : {&in.beauty, &in.albedo, &in.normal}) {
                    barrier(cmd, *img, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL, kTransfer, 0, kFragment,
                            VK_ACCESS_2_SHADER_SAMPLED_READ_BIT);
                }
                signals.push_back(check(denoiser->launch_processing(), "launch").submit_info());
            }
        }

        // 4. Tonemapping into the host's target, straight into its command buffer.
        const bool show_denoised = shown_generation == generation || upload_recorded;
        barrier(cmd, in.target, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL, kColor | kTransfer, 0, kColor,
                VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT);
        hm::passes::TonemappingPass::DirectParams params;
        params.exposure = 1.0f;
        params.frame_index = slot;
        check(
            tonemap->record(cmd, show_denoised ? in.denoised.view : in.beauty.view, in.target.view, in.extent, params),
            "tonemap");
        const bool last = show_denoised && generation == 3 && frame > 24;
        if (last) {  // read the final frame back through the host's staging buffer
            barrier(cmd, in.target, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, kColor,
                    VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT, kTransfer, VK_ACCESS_2_TRANSFER_READ_BIT);
            VkBufferImageCopy region{};
            region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
            region.imageExtent = {in.extent.width, in.extent.height, 1};
            vkCmdCopyImageToBuffer(cmd, in.target.image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, in.staging.buffer, 1,
                                   &region);
            VkMemoryBarrier2 host{VK_STRUCTURE_TYPE_MEMORY_BARRIER_2};
            host.srcStageMask = kTransfer;
            host.srcAccessMask = VK_ACCESS_2_TRANSFER_WRITE_BIT;
            host.dstStageMask = VK_PIPELINE_STAGE_2_HOST_BIT;
            host.dstAccessMask = VK_ACCESS_2_HOST_READ_BIT;
            VkDependencyInfo dep{VK_STRUCTURE_TYPE_DEPENDENCY_INFO};
            dep.memoryBarrierCount = 1;
            dep.pMemoryBarriers = &host;
            vkCmdPipelineBarrier2(cmd, &dep);
        }
        CHECK_VK(vkEndCommandBuffer(cmd));

        // 5. The host's own submit: its timeline value plus the denoiser's signal.
        VkSemaphoreSubmitInfo own{VK_STRUCTURE_TYPE_SEMAPHORE_SUBMIT_INFO};
        own.semaphore = h.timeline;
        own.value = frame;
        own.stageMask = VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT;
        signals.push_back(own);
        VkCommandBufferSubmitInfo cb{VK_STRUCTURE_TYPE_COMMAND_BUFFER_SUBMIT_INFO};
        cb.commandBuffer = cmd;
        VkSubmitInfo2 submit{VK_STRUCTURE_TYPE_SUBMIT_INFO_2};
        submit.commandBufferInfoCount = 1;
        submit.pCommandBufferInfos = &cb;
        submit.signalSemaphoreInfoCount = uint32_t(signals.size());
        submit.pSignalSemaphoreInfos = signals.data();
        CHECK_VK(vkQueueSubmit2(h.queue, 1, &submit, VK_NULL_HANDLE));
        if (upload_recorded) {
            check(denoiser->complete_upload(), "complete_upload");
            shown_generation = generation;
            ++uploads;
        }
        if (last) {
            CHECK_VK(vkQueueWaitIdle(h.queue));
            vmaInvalidateAllocation(h.allocator, in.staging.allocation, 0, VK_WHOLE_SIZE);
            check(hm::io::write_png_rgba8(argv[1], in.extent.width, in.extent.height,
                                          static_cast<const uint8_t*>(in.staging.mapped), size_t(in.extent.width) * 4),
                  "write PNG");
            final_written = true;
        }
        if (!upload_recorded && denoiser->state() != hm::denoise::DenoiseState::kIdle) {
            std::this_thread::sleep_for(std::chrono::milliseconds(1));  // leave the CPU to the denoise worker
        }
    }

    CHECK_VK(vkDeviceWaitIdle(h.device));
    const std::string denoise_error = denoiser->last_error();
    denoiser.reset();
    tonemap.reset();
    resources.reset();
    ctx.reset();  // Himalaya goes first; the host's handles stay valid and are destroyed by the host
    for (Inputs& old : retired) destroy_inputs(h, old);
    destroy_inputs(h, in);
    for (VkCommandPool pool : pools) vkDestroyCommandPool(h.device, pool, nullptr);
    vkDestroySemaphore(h.device, h.timeline, nullptr);
    vmaDestroyAllocator(h.allocator);
    vkDestroyDevice(h.device, nullptr);
    auto destroy_messenger = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(h.instance, "vkDestroyDebugUtilsMessengerEXT"));
    destroy_messenger(h.instance, h.messenger, nullptr);
    vkDestroyInstance(h.instance, nullptr);

    std::printf("embed: %llu frames, %u denoised uploads shown, %d validation messages\n",
                static_cast<unsigned long long>(frame - 1), uploads, g_validation_messages.load());
    if (!denoise_error.empty()) std::fprintf(stderr, "embed: denoiser error: %s\n", denoise_error.c_str());
    if (!final_written || uploads < 2) {
        std::fprintf(stderr, "embed: the final denoised frame was not shown\n");
        return 1;
    }
    return g_validation_messages.load() == 0 ? 0 : 1;
}

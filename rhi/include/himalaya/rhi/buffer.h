#pragma once
// RAII VkBuffer + VMA allocation. Move-only; destruction is deferred through the Context until
// every submission made before it has completed.
#include <himalaya/rhi/context.h>

namespace himalaya::rhi {

enum class MemoryUsage {
    kGpuOnly,   // device-local
    kCpuToGpu,  // host-visible, sequential write, persistently mapped (uniforms, uploads)
    kGpuToCpu,  // host-visible, random access, persistently mapped (readback)
};

struct BufferDesc {
    VkDeviceSize size = 0;
    VkBufferUsageFlags usage = 0;
    MemoryUsage memory = MemoryUsage::kGpuOnly;
    const char* name = nullptr;
};

class Buffer {
public:
    Buffer() = default;
    [[nodiscard]] static Result<Buffer> create(Context& ctx, const BufferDesc& desc);
    ~Buffer() { reset(); }
    Buffer(Buffer&& other) noexcept { *this = std::move(other); }
    Buffer& operator=(Buffer&& other) noexcept;
    Buffer(const Buffer&) = delete;
    Buffer& operator=(const Buffer&) = delete;

    // Releases the buffer (deferred until the GPU is done with it).
    void reset();

    [[nodiscard]] VkBuffer handle() const { return buffer_; }
    [[nodiscard]] VmaAllocation allocation() const { return allocation_; }
    [[nodiscard]] VkDeviceSize size() const { return size_; }
    // Persistently mapped pointer for host-visible buffers, else null.
    [[nodiscard]] void* mapped() const { return mapped_; }
    [[nodiscard]] bool valid() const { return buffer_ != VK_NULL_HANDLE; }
    // Makes host writes visible to the device (needed on non-coherent memory; cheap otherwise).
    [[nodiscard]] Status flush(VkDeviceSize offset = 0, VkDeviceSize size = VK_WHOLE_SIZE) const;
    // Makes device writes visible to the host after the GPU work and its host barrier completed.
    [[nodiscard]] Status invalidate(VkDeviceSize offset = 0, VkDeviceSize size = VK_WHOLE_SIZE) const;

private:
    Context* ctx_ = nullptr;
    VkBuffer buffer_ = VK_NULL_HANDLE;
    VmaAllocation allocation_ = VK_NULL_HANDLE;
    VkDeviceSize size_ = 0;
    void* mapped_ = nullptr;
};

}  // namespace himalaya::rhi

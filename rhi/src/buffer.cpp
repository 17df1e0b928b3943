#include <himalaya/rhi/buffer.h>

#include <utility>

namespace himalaya::rhi {

Result<Buffer> Buffer::create(Context& ctx, const BufferDesc& desc) {
    if (desc.size == 0) return make_error(ErrorCode::kInvalidArgument, "buffer size is 0");
    VkBufferCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
    info.size = desc.size;
    info.usage = desc.usage;
    info.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
    VmaAllocationCreateInfo alloc{};
    alloc.usage = VMA_MEMORY_USAGE_AUTO;
    switch (desc.memory) {
        case MemoryUsage::kGpuOnly:
            break;
        case MemoryUsage::kCpuToGpu:
            alloc.flags = VMA_ALLOCATION_CREATE_HOST_ACCESS_SEQUENTIAL_WRITE_BIT | VMA_ALLOCATION_CREATE_MAPPED_BIT;
            break;
        case MemoryUsage::kGpuToCpu:
            alloc.flags = VMA_ALLOCATION_CREATE_HOST_ACCESS_RANDOM_BIT | VMA_ALLOCATION_CREATE_MAPPED_BIT;
            break;
    }
    Buffer b;
    b.ctx_ = &ctx;
    b.size_ = desc.size;
    VmaAllocationInfo result{};
    const VkResult r = vmaCreateBuffer(ctx.allocator(), &info, &alloc, &b.buffer_, &b.allocation_, &result);
    if (r != VK_SUCCESS) {
        return vk_error(std::string("creating buffer '") + (desc.name ? desc.name : "") + "' of " +
                            std::to_string(desc.size) + " bytes",
                        r);
    }
    b.mapped_ = result.pMappedData;
    if (desc.name) {
        ctx.set_name(VK_OBJECT_TYPE_BUFFER, uint64_t(b.buffer_), desc.name);
        vmaSetAllocationName(ctx.allocator(), b.allocation_, desc.name);
    }
    return b;
}

Buffer& Buffer::operator=(Buffer&& other) noexcept {
    if (this != &other) {
        reset();
        ctx_ = std::exchange(other.ctx_, nullptr);
        buffer_ = std::exchange(other.buffer_, VK_NULL_HANDLE);
        allocation_ = std::exchange(other.allocation_, VK_NULL_HANDLE);
        size_ = std::exchange(other.size_, 0);
        mapped_ = std::exchange(other.mapped_, nullptr);
    }
    return *this;
}

void Buffer::reset() {
    if (buffer_ && ctx_) {
        VmaAllocator allocator = ctx_->allocator();
        VkBuffer buffer = buffer_;
        VmaAllocation allocation = allocation_;
        ctx_->defer_destroy([allocator, buffer, allocation] { vmaDestroyBuffer(allocator, buffer, allocation); });
    }
    buffer_ = VK_NULL_HANDLE;
    allocation_ = VK_NULL_HANDLE;
    mapped_ = nullptr;
    size_ = 0;
}

Status Buffer::flush(VkDeviceSize offset, VkDeviceSize size) const {
    HIMALAYA_VK(vmaFlushAllocation(ctx_->allocator(), allocation_, offset, size));
    return {};
}

Status Buffer::invalidate(VkDeviceSize offset, VkDeviceSize size) const {
    HIMALAYA_VK(vmaInvalidateAllocation(ctx_->allocator(), allocation_, offset, size));
    return {};
}

}  // namespace himalaya::rhi

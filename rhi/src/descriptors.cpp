#include <himalaya/rhi/descriptors.h>

#include <map>
#include <utility>

namespace himalaya::rhi {

Result<DescriptorSetLayout> DescriptorSetLayout::create(Context& ctx,
                                                        std::span<const VkDescriptorSetLayoutBinding> bindings,
                                                        const char* name, const void* next) {
    VkDescriptorSetLayoutCreateInfo info{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO, next};
    info.bindingCount = uint32_t(bindings.size());
    info.pBindings = bindings.data();
    DescriptorSetLayout l;
    l.ctx_ = &ctx;
    l.bindings_.assign(bindings.begin(), bindings.end());
    HIMALAYA_VK(vkCreateDescriptorSetLayout(ctx.device(), &info, nullptr, &l.layout_));
    if (name) ctx.set_name(VK_OBJECT_TYPE_DESCRIPTOR_SET_LAYOUT, uint64_t(l.layout_), name);
    return l;
}

DescriptorSetLayout& DescriptorSetLayout::operator=(DescriptorSetLayout&& o) noexcept {
    if (this != &o) {
        reset();
        ctx_ = std::exchange(o.ctx_, nullptr);
        layout_ = std::exchange(o.layout_, VK_NULL_HANDLE);
        bindings_ = std::move(o.bindings_);
    }
    return *this;
}

void DescriptorSetLayout::reset() {
    if (layout_ && ctx_) {
        VkDevice device = ctx_->device();
        VkDescriptorSetLayout l = layout_;
        ctx_->defer_destroy([device, l] { vkDestroyDescriptorSetLayout(device, l, nullptr); });
    }
    layout_ = VK_NULL_HANDLE;
}

Result<DescriptorPool> DescriptorPool::create(Context& ctx, std::span<const DescriptorSetLayout* const> layouts,
                                              uint32_t sets_per_layout) {
    std::map<VkDescriptorType, uint32_t> counts;
    for (const DescriptorSetLayout* layout : layouts) {
        for (const auto& b : layout->bindings()) counts[b.descriptorType] += b.descriptorCount * sets_per_layout;
    }
    std::vector<VkDescriptorPoolSize> sizes;
    sizes.reserve(counts.size());
    for (const auto& [type, count] : counts) sizes.push_back({type, count});
    VkDescriptorPoolCreateInfo info{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
    info.maxSets = uint32_t(layouts.size()) * sets_per_layout;
    info.poolSizeCount = uint32_t(sizes.size());
    info.pPoolSizes = sizes.data();
    DescriptorPool p;
    p.ctx_ = &ctx;
    HIMALAYA_VK(vkCreateDescriptorPool(ctx.device(), &info, nullptr, &p.pool_));
    return p;
}

DescriptorPool& DescriptorPool::operator=(DescriptorPool&& o) noexcept {
    if (this != &o) {
        reset();
        ctx_ = std::exchange(o.ctx_, nullptr);
        pool_ = std::exchange(o.pool_, VK_NULL_HANDLE);
    }
    return *this;
}

void DescriptorPool::reset() {
    if (pool_ && ctx_) {
        VkDevice device = ctx_->device();
        VkDescriptorPool p = pool_;
        ctx_->defer_destroy([device, p] { vkDestroyDescriptorPool(device, p, nullptr); });
    }
    pool_ = VK_NULL_HANDLE;
}

Result<VkDescriptorSet> DescriptorPool::allocate(const DescriptorSetLayout& layout) {
    VkDescriptorSetLayout handle = layout.handle();
    VkDescriptorSetAllocateInfo info{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
    info.descriptorPool = pool_;
    info.descriptorSetCount = 1;
    info.pSetLayouts = &handle;
    VkDescriptorSet set = VK_NULL_HANDLE;
    HIMALAYA_VK(vkAllocateDescriptorSets(ctx_->device(), &info, &set));
    return set;
}

namespace {
void write(const Context& ctx, VkDescriptorSet set, uint32_t binding, VkDescriptorType type, uint32_t element,
           const VkDescriptorBufferInfo* buffer, const VkDescriptorImageInfo* image) {
    VkWriteDescriptorSet w{VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
    w.dstSet = set;
    w.dstBinding = binding;
    w.dstArrayElement = element;
    w.descriptorCount = 1;
    w.descriptorType = type;
    w.pBufferInfo = buffer;
    w.pImageInfo = image;
    vkUpdateDescriptorSets(ctx.device(), 1, &w, 0, nullptr);
}
}  // namespace

void write_uniform_buffer(const Context& ctx, VkDescriptorSet set, uint32_t binding, VkBuffer buffer,
                          VkDeviceSize offset, VkDeviceSize range) {
    const VkDescriptorBufferInfo info{buffer, offset, range};
    write(ctx, set, binding, VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, 0, &info, nullptr);
}

Result<StorageBufferSet> StorageBufferSet::create(Context& ctx, uint32_t buffers, const char* name) {
    std::vector<VkDescriptorSetLayoutBinding> bindings(buffers);
    for (uint32_t b = 0; b < buffers; ++b)
        bindings[b] = {b, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 1, VK_SHADER_STAGE_COMPUTE_BIT, nullptr};
    StorageBufferSet result;
    auto layout = DescriptorSetLayout::create(ctx, bindings, name);
    if (!layout) return layout.error();
    result.layout = std::move(*layout);
    const DescriptorSetLayout* layouts[] = {&result.layout};
    auto pool = DescriptorPool::create(ctx, layouts, 1);
    if (!pool) return pool.error();
    result.pool = std::move(*pool);
    auto set = result.pool.allocate(result.layout);
    if (!set) return set.error();
    result.set = *set;
    return result;
}

void write_storage_buffer(const Context& ctx, VkDescriptorSet set, uint32_t binding, VkBuffer buffer,
                          VkDeviceSize offset, VkDeviceSize range) {
    const VkDescriptorBufferInfo info{buffer, offset, range};
    write(ctx, set, binding, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 0, &info, nullptr);
}

void write_combined_image(const Context& ctx, VkDescriptorSet set, uint32_t binding, VkImageView view,
                          VkSampler sampler, VkImageLayout layout, uint32_t array_element) {
    const VkDescriptorImageInfo info{sampler, view, layout};
    write(ctx, set, binding, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, array_element, nullptr, &info);
}

void write_storage_image(const Context& ctx, VkDescriptorSet set, uint32_t binding, VkImageView view) {
    const VkDescriptorImageInfo info{VK_NULL_HANDLE, view, VK_IMAGE_LAYOUT_GENERAL};
    write(ctx, set, binding, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, 0, nullptr, &info);
}

}  // namespace himalaya::rhi

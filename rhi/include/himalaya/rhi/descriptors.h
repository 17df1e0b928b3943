#pragma once
// Descriptor set layouts, pools and writes; the seed's three set layouts (Set 0 GlobalUBO, Set 1
// texture array, Set 2 render targets) and their per-frame-in-flight sets.
//
// Rule (reference-himalaya.md §6.6): a set is written only when no pending command buffer uses it;
// callers write the set of the frame-in-flight they are recording, after FrameRing::begin().
#include <himalaya/rhi/commands.h>

#include <array>
#include <vector>

namespace himalaya::rhi {

class DescriptorSetLayout {
public:
    DescriptorSetLayout() = default;
    [[nodiscard]] static Result<DescriptorSetLayout> create(Context& ctx,
                                                            std::span<const VkDescriptorSetLayoutBinding> bindings,
                                                            const char* name = nullptr, const void* next = nullptr);
    ~DescriptorSetLayout() { reset(); }
    DescriptorSetLayout(DescriptorSetLayout&& o) noexcept { *this = std::move(o); }
    DescriptorSetLayout& operator=(DescriptorSetLayout&& o) noexcept;
    DescriptorSetLayout(const DescriptorSetLayout&) = delete;
    DescriptorSetLayout& operator=(const DescriptorSetLayout&) = delete;
    void reset();
    [[nodiscard]] VkDescriptorSetLayout handle() const { return layout_; }
    [[nodiscard]] const std::vector<VkDescriptorSetLayoutBinding>& bindings() const { return bindings_; }

private:
    Context* ctx_ = nullptr;
    VkDescriptorSetLayout layout_ = VK_NULL_HANDLE;
    std::vector<VkDescriptorSetLayoutBinding> bindings_;
};

// A pool sized for `max_sets` sets of the given layouts; sets live as long as the pool.
class DescriptorPool {
public:
    DescriptorPool() = default;
    [[nodiscard]] static Result<DescriptorPool> create(Context& ctx,
                                                       std::span<const DescriptorSetLayout* const> layouts,
                                                       uint32_t sets_per_layout);
    ~DescriptorPool() { reset(); }
    DescriptorPool(DescriptorPool&& o) noexcept { *this = std::move(o); }
    DescriptorPool& operator=(DescriptorPool&& o) noexcept;
    DescriptorPool(const DescriptorPool&) = delete;
    DescriptorPool& operator=(const DescriptorPool&) = delete;
    void reset();
    [[nodiscard]] Result<VkDescriptorSet> allocate(const DescriptorSetLayout& layout);

private:
    Context* ctx_ = nullptr;
    VkDescriptorPool pool_ = VK_NULL_HANDLE;
};

// A layout of `buffers` storage buffers for compute (bindings 0 .. buffers - 1), a pool and one set
// of it: what a small compute program needs (benchmarks, probes).
struct StorageBufferSet {
    DescriptorSetLayout layout;
    DescriptorPool pool;
    VkDescriptorSet set = VK_NULL_HANDLE;
    [[nodiscard]] static Result<StorageBufferSet> create(Context& ctx, uint32_t buffers, const char* name);
};

// Single-descriptor writes (immediately applied).
void write_uniform_buffer(const Context& ctx, VkDescriptorSet set, uint32_t binding, VkBuffer buffer,
                          VkDeviceSize offset, VkDeviceSize range);
void write_storage_buffer(const Context& ctx, VkDescriptorSet set, uint32_t binding, VkBuffer buffer,
                          VkDeviceSize offset = 0, VkDeviceSize range = VK_WHOLE_SIZE);
void write_combined_image(const Context& ctx, VkDescriptorSet set, uint32_t binding, VkImageView view,
                          VkSampler sampler, VkImageLayout layout, uint32_t array_element = 0);
void write_storage_image(const Context& ctx, VkDescriptorSet set, uint32_t binding, VkImageView view);

}  // namespace himalaya::rhi

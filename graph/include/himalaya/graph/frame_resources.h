#pragma once
// Per-frame-in-flight descriptor resources of the seed's model: a GlobalUBO buffer and Set 0 per
// slot, Set 2 per slot, one shared Set 1, and the placeholder image and nearest/clamp sampler every
// unused binding points at, so sets are always complete.
//
// Contract: update_globals(slot) and set_render_target(slot, ...) may only be called for the slot
// being recorded (after FrameRing::begin() for that slot), never for a slot a pending command
// buffer uses. set_render_target writes the descriptor only when the view changed.
// Threading: render thread only.
#include <himalaya/graph/frame_context.h>
#include <himalaya/graph/seed_layouts.h>
#include <himalaya/rhi/buffer.h>
#include <himalaya/rhi/image.h>

#include <array>
#include <map>
#include <vector>

namespace himalaya::graph {

class FrameResources {
public:
    [[nodiscard]] static Result<std::unique_ptr<FrameResources>> create(rhi::Context& ctx);

    [[nodiscard]] const graph::SeedLayouts& layouts() const { return layouts_; }
    [[nodiscard]] VkSampler nearest_sampler() const { return nearest_.handle(); }
    [[nodiscard]] VkSampler linear_sampler() const { return linear_.handle(); }

    void update_globals(uint32_t slot, const GlobalUniforms& globals);
    // Points Set 2 `binding` of `slot` at `view` (sampled in SHADER_READ_ONLY_OPTIMAL, nearest).
    void set_render_target(uint32_t slot, uint32_t binding, VkImageView view);
    // Points Set 1 element `index` at `view` with `sampler` (default: the linear/repeat one).
    // Set 1 is shared by all slots: call only while no frame is in flight (scene load).
    void set_texture(uint32_t index, VkImageView view, VkSampler sampler = VK_NULL_HANDLE);
    // How a material texture is filtered and wrapped (a glTF sampler).
    struct TextureSampling {
        VkFilter filter = VK_FILTER_LINEAR;
        VkSamplerAddressMode mode_u = VK_SAMPLER_ADDRESS_MODE_REPEAT;
        VkSamplerAddressMode mode_v = VK_SAMPLER_ADDRESS_MODE_REPEAT;
    };
    // The sampler for `sampling`, created on first use and kept for the life of this object.
    [[nodiscard]] Result<VkSampler> material_sampler(const TextureSampling& sampling);
    // Takes ownership of the material textures of Set 1 (index i = element i; the rest point at the
    // placeholder) and remembers `key`, a hash of their contents, so that passes sharing this
    // object upload a scene's textures once (see passes::bind_scene_textures). The images replaced
    // are destroyed once the GPU is done with them. kUnsupported when there are more images than
    // Set 1 holds. Call only while no frame is in flight (scene load).
    // `sampling` (empty, or one per image) selects each texture's sampler.
    [[nodiscard]] Status adopt_textures(std::vector<rhi::Image> images, uint64_t key,
                                        const std::vector<TextureSampling>& sampling = {});
    [[nodiscard]] uint64_t textures_key() const { return textures_key_; }

    // Number of descriptor writes made to Set 2 so far (tests check "only when changed").
    [[nodiscard]] uint64_t render_target_writes() const { return rt_writes_; }

    [[nodiscard]] VkDescriptorSet global_set(uint32_t slot) const { return global_sets_[slot]; }
    [[nodiscard]] VkDescriptorSet texture_set() const { return texture_set_; }
    [[nodiscard]] VkDescriptorSet render_target_set(uint32_t slot) const { return rt_sets_[slot]; }
    [[nodiscard]] std::array<VkDescriptorSet, 3> sets(uint32_t slot) const {
        return {global_sets_[slot], texture_set_, rt_sets_[slot]};
    }
    // Fills a FrameContext's descriptor fields for `slot`.
    void fill(FrameContext& frame, uint32_t slot) const;

private:
    FrameResources() = default;
    rhi::Context* ctx_ = nullptr;
    graph::SeedLayouts layouts_;
    rhi::DescriptorPool pool_;
    rhi::Sampler nearest_;
    rhi::Sampler linear_;
    std::map<uint32_t, rhi::Sampler> material_samplers_;  // by filter / mode_u / mode_v
    rhi::Image placeholder_;
    std::array<rhi::Buffer, rhi::kMaxFramesInFlight> globals_;
    std::array<VkDescriptorSet, rhi::kMaxFramesInFlight> global_sets_{};
    std::array<VkDescriptorSet, rhi::kMaxFramesInFlight> rt_sets_{};
    VkDescriptorSet texture_set_ = VK_NULL_HANDLE;
    std::array<std::array<VkImageView, graph::kRenderTargetBindingCount>, rhi::kMaxFramesInFlight> rt_views_{};
    uint64_t rt_writes_ = 0;
    std::vector<rhi::Image> textures_;
    uint64_t textures_key_ = 0;
};

}  // namespace himalaya::graph

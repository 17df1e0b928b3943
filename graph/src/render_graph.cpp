#include <himalaya/graph/render_graph.h>

#include <himalaya/rhi/image.h>

#include <cmath>

namespace himalaya::graph {

namespace {

constexpr VkAccessFlags2 kWriteAccessMask =
    VK_ACCESS_2_SHADER_WRITE_BIT | VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT | VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT |
    VK_ACCESS_2_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT | VK_ACCESS_2_TRANSFER_WRITE_BIT | VK_ACCESS_2_HOST_WRITE_BIT |
    VK_ACCESS_2_MEMORY_WRITE_BIT;

struct Transition {
    VkPipelineStageFlags2 src_stage = 0;
    VkAccessFlags2 src_access = 0;
    VkPipelineStageFlags2 dst_stage = 0;
    VkAccessFlags2 dst_access = 0;
    VkImageLayout old_layout = VK_IMAGE_LAYOUT_UNDEFINED;
    VkImageLayout new_layout = VK_IMAGE_LAYOUT_UNDEFINED;
};

// The one place that decides whether an access needs a barrier (images and buffers alike):
// writes and layout changes wait for every earlier read and write; reads wait for the last write
// unless it was already made visible to their stage and access.
std::optional<Transition> plan_access(ResourceState& s, const UseInfo& u, bool is_image, bool discard) {
    const VkImageLayout old_layout = discard ? VK_IMAGE_LAYOUT_UNDEFINED : s.layout;
    const bool layout_change = is_image && (u.layout != s.layout || (discard && u.layout != VK_IMAGE_LAYOUT_UNDEFINED));
    std::optional<Transition> t;
    if (u.write || layout_change) {
        const VkPipelineStageFlags2 src = s.write_stage | s.read_stages;
        if (layout_change || src != VK_PIPELINE_STAGE_2_NONE) {
            t = Transition{src,      s.write_access, u.stage,
                           u.access, old_layout,     is_image ? u.layout : VK_IMAGE_LAYOUT_UNDEFINED};
        }
        s.layout = is_image ? u.layout : VK_IMAGE_LAYOUT_UNDEFINED;
        s.write_stage = u.stage;
        if (u.write) {
            s.write_access = u.access & kWriteAccessMask;
            s.read_stages = VK_PIPELINE_STAGE_2_NONE;
            s.visible_stages = VK_PIPELINE_STAGE_2_NONE;
            s.visible_access = VK_ACCESS_2_NONE;
        } else {  // read with a layout transition: the transition is visible to this read
            s.write_access = VK_ACCESS_2_NONE;
            s.read_stages = u.stage;
            s.visible_stages = u.stage;
            s.visible_access = u.access;
        }
        return t;
    }
    // Read in the current layout.
    const bool covered = (u.stage & ~s.visible_stages) == 0 && (u.access & ~s.visible_access) == 0;
    if (s.write_stage != VK_PIPELINE_STAGE_2_NONE && !covered) {
        t = Transition{s.write_stage, s.write_access, u.stage, u.access, s.layout, s.layout};
        s.write_access = VK_ACCESS_2_NONE;  // made available by this barrier; later ones only chain
        s.visible_stages |= u.stage;
        s.visible_access |= u.access;
    }
    s.read_stages |= u.stage;
    return t;
}

VkImageMemoryBarrier2 image_barrier(const Transition& t, const ImportedImage& image) {
    VkImageMemoryBarrier2 b{VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER_2};
    b.srcStageMask = t.src_stage;
    b.srcAccessMask = t.src_access;
    b.dstStageMask = t.dst_stage;
    b.dstAccessMask = t.dst_access;
    b.oldLayout = t.old_layout;
    b.newLayout = t.new_layout;
    b.srcQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
    b.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
    b.image = image.image;
    b.subresourceRange = {image.aspect, 0, 1, 0, 1};
    return b;
}

BarrierRecord to_record(const std::string& name, bool is_image, const Transition& t) {
    return {name, is_image, t.src_stage, t.src_access, t.dst_stage, t.dst_access, t.old_layout, t.new_layout};
}

}  // namespace

UseInfo use_info(Use use) {
    switch (use) {
        case Use::kSampledFragment:
            return {VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT, VK_ACCESS_2_SHADER_SAMPLED_READ_BIT,
                    VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL, false};
        case Use::kSampledCompute:
            return {VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_SAMPLED_READ_BIT,
                    VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL, false};
        case Use::kSampledAllShaders:
            return {VK_PIPELINE_STAGE_2_VERTEX_SHADER_BIT | VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT |
                        VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                    VK_ACCESS_2_SHADER_SAMPLED_READ_BIT, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL, false};
        case Use::kStorageReadCompute:
            return {VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_READ_BIT,
                    VK_IMAGE_LAYOUT_GENERAL, false};
        case Use::kStorageWriteCompute:
            return {VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
                    VK_IMAGE_LAYOUT_GENERAL, true};
        case Use::kStorageReadWriteCompute:
            return {VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                    VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT, VK_IMAGE_LAYOUT_GENERAL,
                    true};
        case Use::kColorAttachmentWrite:
            return {VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT, VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT,
                    VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL, true};
        case Use::kColorAttachmentReadWrite:
            return {VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT,
                    VK_ACCESS_2_COLOR_ATTACHMENT_READ_BIT | VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT,
                    VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL, true};
        case Use::kDepthAttachment:
            return {VK_PIPELINE_STAGE_2_EARLY_FRAGMENT_TESTS_BIT | VK_PIPELINE_STAGE_2_LATE_FRAGMENT_TESTS_BIT,
                    VK_ACCESS_2_DEPTH_STENCIL_ATTACHMENT_READ_BIT | VK_ACCESS_2_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT,
                    VK_IMAGE_LAYOUT_DEPTH_ATTACHMENT_OPTIMAL, true};
        case Use::kTransferSrc:
            return {VK_PIPELINE_STAGE_2_ALL_TRANSFER_BIT, VK_ACCESS_2_TRANSFER_READ_BIT,
                    VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, false};
        case Use::kTransferDst:
            return {VK_PIPELINE_STAGE_2_ALL_TRANSFER_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT,
                    VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, true};
        case Use::kUniformRead:
            return {VK_PIPELINE_STAGE_2_VERTEX_SHADER_BIT | VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT |
                        VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                    VK_ACCESS_2_UNIFORM_READ_BIT, VK_IMAGE_LAYOUT_UNDEFINED, false};
        case Use::kVertexIndexRead:
            return {VK_PIPELINE_STAGE_2_VERTEX_INPUT_BIT,
                    VK_ACCESS_2_VERTEX_ATTRIBUTE_READ_BIT | VK_ACCESS_2_INDEX_READ_BIT, VK_IMAGE_LAYOUT_UNDEFINED,
                    false};
        case Use::kHostRead:
            return {VK_PIPELINE_STAGE_2_HOST_BIT, VK_ACCESS_2_HOST_READ_BIT, VK_IMAGE_LAYOUT_UNDEFINED, false};
        case Use::kHostWrite:
            return {VK_PIPELINE_STAGE_2_HOST_BIT, VK_ACCESS_2_HOST_WRITE_BIT, VK_IMAGE_LAYOUT_UNDEFINED, true};
    }
    return {};
}

const char* use_name(Use use) {
    switch (use) {
        case Use::kSampledFragment:
            return "sampled (fragment)";
        case Use::kSampledCompute:
            return "sampled (compute)";
        case Use::kSampledAllShaders:
            return "sampled (all shaders)";
        case Use::kStorageReadCompute:
            return "storage read (compute)";
        case Use::kStorageWriteCompute:
            return "storage write (compute)";
        case Use::kStorageReadWriteCompute:
            return "storage read/write (compute)";
        case Use::kColorAttachmentWrite:
            return "color attachment write";
        case Use::kColorAttachmentReadWrite:
            return "color attachment read/write";
        case Use::kDepthAttachment:
            return "depth attachment";
        case Use::kTransferSrc:
            return "transfer source";
        case Use::kTransferDst:
            return "transfer destination";
        case Use::kUniformRead:
            return "uniform read";
        case Use::kVertexIndexRead:
            return "vertex/index read";
        case Use::kHostRead:
            return "host read";
        case Use::kHostWrite:
            return "host write";
    }
    return "?";
}

ResourceState ready_for(Use use) {
    ResourceState state;
    state.layout = use_info(use).layout;
    return state;
}

ResourceState swapchain_acquire_state() {
    ResourceState s;
    s.read_stages = VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT;
    return s;
}

struct RenderGraph::Transient {
    rhi::Image image;
    ResourceState state;
};

PassBuilder& PassBuilder::use(ImageId image, Use how) {
    graph_->passes_[index_].image_uses.emplace_back(image, how);
    return *this;
}

PassBuilder& PassBuilder::use(BufferId buffer, Use how) {
    graph_->passes_[index_].buffer_uses.emplace_back(buffer, how);
    return *this;
}

PassBuilder& PassBuilder::execute(std::function<void(VkCommandBuffer)> record) {
    graph_->passes_[index_].record = std::move(record);
    return *this;
}

void RenderGraph::reset() {
    images_.clear();
    buffers_.clear();
    passes_.clear();
    final_image_barriers_.clear();
    final_records_.clear();
    transient_in_use_.assign(transients_.size(), false);
    compiled_ = false;
}

ImageId RenderGraph::import_image(std::string name, const ImportedImage& image, ResourceState& state,
                                  const ImportOptions& options) {
    for (size_t i = 0; i < images_.size(); ++i) {  // the same resource twice: one id, one barrier chain
        if (images_[i].image.image == image.image && images_[i].state == &state) {
            return ImageId{uint32_t(i)};
        }
    }
    images_.push_back({std::move(name), image, &state, options, {}, true});
    return ImageId{uint32_t(images_.size() - 1)};
}

BufferId RenderGraph::import_buffer(std::string name, VkBuffer buffer, VkDeviceSize size, ResourceState& state) {
    for (size_t i = 0; i < buffers_.size(); ++i) {  // the same resource twice: one id, one barrier chain
        if (buffers_[i].buffer == buffer && buffers_[i].state == &state) return BufferId{uint32_t(i)};
    }
    buffers_.push_back({std::move(name), buffer, size, &state, {}});
    return BufferId{uint32_t(buffers_.size() - 1)};
}

Result<ImageId> RenderGraph::create_image(std::string name, uint32_t width, uint32_t height, VkFormat format,
                                          VkImageUsageFlags usage) {
    if (!ctx_) return make_error(ErrorCode::kInvalidArgument, "RenderGraph::create_image needs a Context");
    for (size_t i = 0; i < transients_.size(); ++i) {
        const rhi::Image& img = transients_[i]->image;
        if (!transient_in_use_[i] && img.extent().width == width && img.extent().height == height &&
            img.format() == format && (img.usage() & usage) == usage) {
            transient_in_use_[i] = true;
            ImportOptions options;
            options.preserve = false;
            return import_image(std::move(name), {img.handle(), img.view(), format, img.extent()},
                                transients_[i]->state, options);
        }
    }
    auto img = rhi::Image::create(*ctx_, {width, height, format, usage, name.c_str()});
    if (!img) return img.error();
    auto transient = std::make_shared<Transient>();
    transient->image = std::move(*img);
    transients_.push_back(transient);
    transient_in_use_.push_back(true);
    ImportOptions options;
    options.preserve = false;
    const rhi::Image& ref = transient->image;
    return import_image(std::move(name), {ref.handle(), ref.view(), format, ref.extent()}, transient->state, options);
}

PassBuilder RenderGraph::add_pass(std::string name) {
    passes_.push_back({});
    passes_.back().name = std::move(name);
    compiled_ = false;
    return PassBuilder(this, uint32_t(passes_.size() - 1));
}

Status RenderGraph::compile() {
    for (auto& img : images_) {
        img.working = *img.state;
        img.first_use = true;
    }
    for (auto& buf : buffers_) buf.working = *buf.state;
    for (auto& pass : passes_) {
        pass.image_barriers.clear();
        pass.buffer_barriers.clear();
        pass.records.clear();
        for (const auto& [id, how] : pass.image_uses) {
            if (id.index >= images_.size()) {
                return make_error(ErrorCode::kInvalidArgument, "pass '" + pass.name + "' uses an unknown image");
            }
            const UseInfo u = use_info(how);
            if (u.layout == VK_IMAGE_LAYOUT_UNDEFINED) {
                return make_error(ErrorCode::kInvalidArgument, "pass '" + pass.name + "' uses image '" +
                                                                   images_[id.index].name + "' as " + use_name(how) +
                                                                   ", which is a buffer use");
            }
            ImageEntry& e = images_[id.index];
            const bool discard = e.first_use && !e.options.preserve;
            e.first_use = false;
            if (auto t = plan_access(e.working, u, true, discard)) {
                pass.image_barriers.push_back(image_barrier(*t, e.image));
                pass.records.push_back(to_record(e.name, true, *t));
            }
        }
        for (const auto& [id, how] : pass.buffer_uses) {
            if (id.index >= buffers_.size()) {
                return make_error(ErrorCode::kInvalidArgument, "pass '" + pass.name + "' uses an unknown buffer");
            }
            if (how == Use::kSampledFragment || how == Use::kSampledCompute || how == Use::kSampledAllShaders ||
                how == Use::kColorAttachmentWrite || how == Use::kColorAttachmentReadWrite ||
                how == Use::kDepthAttachment) {
                return make_error(ErrorCode::kInvalidArgument, "pass '" + pass.name + "' uses buffer '" +
                                                                   buffers_[id.index].name + "' as " + use_name(how) +
                                                                   ", which is an image use");
            }
            BufferEntry& e = buffers_[id.index];
            if (auto t = plan_access(e.working, use_info(how), false, false)) {
                VkBufferMemoryBarrier2 b{VK_STRUCTURE_TYPE_BUFFER_MEMORY_BARRIER_2};
                b.srcStageMask = t->src_stage;
                b.srcAccessMask = t->src_access;
                b.dstStageMask = t->dst_stage;
                b.dstAccessMask = t->dst_access;
                b.srcQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
                b.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
                b.buffer = e.buffer;
                b.offset = 0;
                b.size = VK_WHOLE_SIZE;
                pass.buffer_barriers.push_back(b);
                pass.records.push_back(to_record(e.name, false, *t));
            }
        }
    }
    final_image_barriers_.clear();
    final_records_.clear();
    for (auto& e : images_) {
        if (!e.options.final_layout || *e.options.final_layout == e.working.layout) continue;
        // Presentation is ordered by the semaphore signalled after the submission; any other final
        // layout is a transition later frames must chain on, so its second scope is ALL_COMMANDS.
        const bool present = *e.options.final_layout == VK_IMAGE_LAYOUT_PRESENT_SRC_KHR;
        Transition t{e.working.write_stage | e.working.read_stages,
                     e.working.write_access,
                     present ? VK_PIPELINE_STAGE_2_NONE : VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT,
                     VK_ACCESS_2_NONE,
                     e.working.layout,
                     *e.options.final_layout};
        final_image_barriers_.push_back(image_barrier(t, e.image));
        final_records_.push_back(to_record(e.name, true, t));
        // After the final transition (a write to the layout), later frames wait for it.
        e.working.layout = *e.options.final_layout;
        e.working.write_stage = VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT;
        e.working.write_access = VK_ACCESS_2_NONE;
        e.working.read_stages = VK_PIPELINE_STAGE_2_NONE;
        e.working.visible_stages = VK_PIPELINE_STAGE_2_NONE;
        e.working.visible_access = VK_ACCESS_2_NONE;
    }
    compiled_ = true;
    return {};
}

void RenderGraph::execute(VkCommandBuffer cmd) {
    if (!compiled_) return;
    const float golden = 0.618034f;
    for (size_t i = 0; i < passes_.size(); ++i) {
        Pass& pass = passes_[i];
        if (!pass.image_barriers.empty() || !pass.buffer_barriers.empty()) {
            VkDependencyInfo dep{VK_STRUCTURE_TYPE_DEPENDENCY_INFO};
            dep.imageMemoryBarrierCount = uint32_t(pass.image_barriers.size());
            dep.pImageMemoryBarriers = pass.image_barriers.data();
            dep.bufferMemoryBarrierCount = uint32_t(pass.buffer_barriers.size());
            dep.pBufferMemoryBarriers = pass.buffer_barriers.data();
            vkCmdPipelineBarrier2(cmd, &dep);
        }
        if (pass.record) {
            const float hue = std::fmod(float(i) * golden, 1.0f);
            const float color[4] = {0.5f + 0.5f * std::cos(6.2831853f * hue),
                                    0.5f + 0.5f * std::cos(6.2831853f * (hue - 0.333f)),
                                    0.5f + 0.5f * std::cos(6.2831853f * (hue - 0.667f)), 1.0f};
            if (ctx_) ctx_->begin_label(cmd, pass.name.c_str(), color);
            pass.record(cmd);
            if (ctx_) ctx_->end_label(cmd);
        }
        if (after_pass_) after_pass_(cmd, uint32_t(i));
    }
    if (!final_image_barriers_.empty()) {
        VkDependencyInfo dep{VK_STRUCTURE_TYPE_DEPENDENCY_INFO};
        dep.imageMemoryBarrierCount = uint32_t(final_image_barriers_.size());
        dep.pImageMemoryBarriers = final_image_barriers_.data();
        vkCmdPipelineBarrier2(cmd, &dep);
    }
    commit_states();
}

void RenderGraph::commit_states() {
    if (!compiled_) return;
    for (auto& e : images_) *e.state = e.working;
    for (auto& b : buffers_) *b.state = b.working;
    compiled_ = false;
}

}  // namespace himalaya::graph

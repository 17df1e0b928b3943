#pragma once
// The render graph: passes declare how they use images and buffers; the graph derives every layout
// transition and synchronization2 barrier (images and buffers, host visibility for readback),
// carries the last access of persistent resources across frames, and records the passes in order
// with debug labels. No pass records a barrier itself.
//
// Per frame: reset() → import_* / create_image → add_pass(...).use(...).execute(...) → compile() →
// execute(cmd). compile() needs no GPU, so barrier derivation is unit-tested without one.
//
// Threading: one graph per render thread; not thread-safe.
#include <himalaya/rhi/context.h>

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace himalaya::graph {

// How a pass uses a resource. Each maps to one (stage, access, layout, write?) tuple.
enum class Use {
    kSampledFragment,           // image: sampled in a fragment shader
    kSampledCompute,            // image: sampled in a compute shader
    kSampledAllShaders,         // image: sampled by vertex, fragment and compute shaders (textures)
    kStorageReadCompute,        // image/buffer: read as storage in compute
    kStorageWriteCompute,       // image/buffer: written as storage in compute
    kStorageReadWriteCompute,   // image/buffer: read and written in compute
    kColorAttachmentWrite,      // image: rendered to (contents discarded or overwritten)
    kColorAttachmentReadWrite,  // image: rendered to with loadOp LOAD or blending
    kDepthAttachment,           // image: depth test and write
    kTransferSrc,               // image/buffer: copy source (all transfer stages: copy, blit, clear)
    kTransferDst,               // image/buffer: copy, blit or clear destination
    kUniformRead,               // buffer: uniform buffer in vertex/fragment/compute
    kVertexIndexRead,           // buffer: vertex or index buffer
    kHostRead,                  // buffer: read by the host after the submission completes
    kHostWrite,                 // buffer: written by the host before the submission
};

struct UseInfo {
    VkPipelineStageFlags2 stage = VK_PIPELINE_STAGE_2_NONE;
    VkAccessFlags2 access = VK_ACCESS_2_NONE;
    VkImageLayout layout = VK_IMAGE_LAYOUT_UNDEFINED;  // images only
    bool write = false;
};
[[nodiscard]] UseInfo use_info(Use use);
[[nodiscard]] const char* use_name(Use use);

// Last access of a resource, carried across frames by whoever owns the resource. A fresh state
// means "never used": the first use needs no wait.
struct ResourceState {
    VkImageLayout layout = VK_IMAGE_LAYOUT_UNDEFINED;
    VkPipelineStageFlags2 write_stage = VK_PIPELINE_STAGE_2_NONE;     // last write (or transition)
    VkAccessFlags2 write_access = VK_ACCESS_2_NONE;                   // its accesses still to make visible
    VkPipelineStageFlags2 read_stages = VK_PIPELINE_STAGE_2_NONE;     // reads since that write
    VkPipelineStageFlags2 visible_stages = VK_PIPELINE_STAGE_2_NONE;  // where that write is visible
    VkAccessFlags2 visible_access = VK_ACCESS_2_NONE;
};

// State of a swapchain image just acquired with a semaphore waited at COLOR_ATTACHMENT_OUTPUT:
// the first transition is chained to that wait.
[[nodiscard]] ResourceState swapchain_acquire_state();
// State of a resource the host has made ready for `use` itself (its layout is use's layout and its
// earlier accesses are already visible to that use): the graph adds no barrier before such a use.
[[nodiscard]] ResourceState ready_for(Use use);

struct ImageId {
    uint32_t index = UINT32_MAX;
    [[nodiscard]] bool valid() const { return index != UINT32_MAX; }
    bool operator==(const ImageId&) const = default;
};
struct BufferId {
    uint32_t index = UINT32_MAX;
    [[nodiscard]] bool valid() const { return index != UINT32_MAX; }
    bool operator==(const BufferId&) const = default;
};

struct ImportedImage {
    VkImage image = VK_NULL_HANDLE;
    VkImageView view = VK_NULL_HANDLE;
    VkFormat format = VK_FORMAT_UNDEFINED;
    VkExtent2D extent{};
    VkImageAspectFlags aspect = VK_IMAGE_ASPECT_COLOR_BIT;
    VkImageUsageFlags usage = 0;  // the image's usage where the importer says it (0: not known)
    uint32_t depth = 1;           // > 1: a 3D image (upload_texels copies every slice)
};

struct ImportOptions {
    // false: contents are not needed; the first use transitions from UNDEFINED (still waits for
    // earlier accesses).
    bool preserve = true;
    // Layout to leave the image in after the frame (e.g. PRESENT_SRC_KHR); none = last use's.
    std::optional<VkImageLayout> final_layout;
};

// A barrier the graph decided on, with names for tests and debugging.
struct BarrierRecord {
    std::string resource;
    bool is_image = true;
    VkPipelineStageFlags2 src_stage = 0;
    VkAccessFlags2 src_access = 0;
    VkPipelineStageFlags2 dst_stage = 0;
    VkAccessFlags2 dst_access = 0;
    VkImageLayout old_layout = VK_IMAGE_LAYOUT_UNDEFINED;
    VkImageLayout new_layout = VK_IMAGE_LAYOUT_UNDEFINED;
};

class RenderGraph;

class PassBuilder {
public:
    PassBuilder& use(ImageId image, Use how);
    PassBuilder& use(BufferId buffer, Use how);
    // Recorded between this pass's barriers and the next pass's. May be empty (pure-sync pass,
    // e.g. a host read).
    PassBuilder& execute(std::function<void(VkCommandBuffer)> record);

private:
    friend class RenderGraph;
    PassBuilder(RenderGraph* graph, uint32_t index) : graph_(graph), index_(index) {}
    RenderGraph* graph_;
    uint32_t index_;
};

class RenderGraph {
public:
    // ctx may be null (unit tests of compile()); execute() then records no debug labels.
    explicit RenderGraph(rhi::Context* ctx = nullptr) : ctx_(ctx) {}

    // Forgets the previous frame's passes and imports (transient images are kept for reuse).
    void reset();

    // Imports an image owned elsewhere; `state` carries its last access across frames and is updated
    // by execute(). It must outlive execute(). Importing the same image (or buffer) with the same
    // state again in one frame returns the first id, so its barriers stay one chain.
    [[nodiscard]] ImageId import_image(std::string name, const ImportedImage& image, ResourceState& state,
                                       const ImportOptions& options = {});
    [[nodiscard]] BufferId import_buffer(std::string name, VkBuffer buffer, VkDeviceSize size, ResourceState& state);
    // A graph-owned image for this frame (reused across frames when the description matches).
    // Requires a Context. Contents undefined at first use.
    [[nodiscard]] Result<ImageId> create_image(std::string name, uint32_t width, uint32_t height, VkFormat format,
                                               VkImageUsageFlags usage);

    PassBuilder add_pass(std::string name);

    // Derives the barriers of every pass and the final transitions. Fails on a use that contradicts
    // the resource kind (e.g. kHostRead on an image) or an unknown id.
    [[nodiscard]] Status compile();
    // Records barriers, labels and passes into cmd, then commits resource states.
    void execute(VkCommandBuffer cmd);
    // Called by execute() after each pass is recorded (profilers write a timestamp there: the time
    // between two calls is the pass with its barriers). Kept across reset(); empty = none.
    void set_after_pass(std::function<void(VkCommandBuffer, uint32_t pass)> hook) { after_pass_ = std::move(hook); }
    // Writes the compiled end-of-frame states back to the owners' ResourceState (execute() does
    // this itself; for tests of compile() and for hosts that record the barriers themselves).
    void commit_states();

    [[nodiscard]] const ImportedImage& image(ImageId id) const { return images_.at(id.index).image; }
    // Whether `id` names an image of this frame.
    [[nodiscard]] bool has_image(ImageId id) const { return id.index < images_.size(); }
    [[nodiscard]] VkBuffer buffer(BufferId id) const { return buffers_.at(id.index).buffer; }

    // Barriers before pass i (compile() must have run); the final list holds end-of-frame transitions.
    [[nodiscard]] const std::vector<BarrierRecord>& barriers_before(uint32_t pass) const {
        return passes_.at(pass).records;
    }
    [[nodiscard]] const std::vector<BarrierRecord>& final_barriers() const { return final_records_; }
    [[nodiscard]] size_t pass_count() const { return passes_.size(); }
    [[nodiscard]] const std::string& pass_name(uint32_t pass) const { return passes_.at(pass).name; }

private:
    friend class PassBuilder;
    struct ImageEntry {
        std::string name;
        ImportedImage image;
        ResourceState* state = nullptr;
        ImportOptions options;
        ResourceState working;
        bool first_use = true;
    };
    struct BufferEntry {
        std::string name;
        VkBuffer buffer = VK_NULL_HANDLE;
        VkDeviceSize size = 0;
        ResourceState* state = nullptr;
        ResourceState working;
    };
    struct Pass {
        std::string name;
        std::vector<std::pair<ImageId, Use>> image_uses;
        std::vector<std::pair<BufferId, Use>> buffer_uses;
        std::function<void(VkCommandBuffer)> record;
        std::vector<VkImageMemoryBarrier2> image_barriers;
        std::vector<VkBufferMemoryBarrier2> buffer_barriers;
        std::vector<BarrierRecord> records;
    };
    struct Transient;

    rhi::Context* ctx_;
    std::vector<ImageEntry> images_;
    std::vector<BufferEntry> buffers_;
    std::vector<Pass> passes_;
    std::vector<VkImageMemoryBarrier2> final_image_barriers_;
    std::vector<BarrierRecord> final_records_;
    std::vector<std::shared_ptr<Transient>> transients_;
    std::vector<bool> transient_in_use_;
    bool compiled_ = false;
    std::function<void(VkCommandBuffer, uint32_t)> after_pass_;
};

}  // namespace himalaya::graph

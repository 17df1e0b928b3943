#pragma once
// TonemappingPass: one fullscreen triangle that reads Set 2 binding 0 (rt_hdr_color) 1:1, applies
// the exposure of the GlobalUBO (.w at offset 256) and a display transform (default: the seed's
// Narkowicz 2015 ACES fit; TonemapSettings picks AgX, PBR Neutral, ... and dithering), and writes a
// linear value to an sRGB target (or encodes sRGB in the shader for a UNORM target). Debug render
// modes >= 4 pass the HDR value through. NaN and negatives give black, +Inf white.
//
// Pipeline: color format = target format, no depth, 1 sample, no vertex input, cull none, depth
// test off, Sets 0/1/2/3, 32 bytes of push constants (operator parameters, dithering). The operator,
// automatic exposure, the output transform and dithering are specialization constants: one
// pipeline per combination, built the first time it is selected and kept; switching operators or
// their parameters afterwards builds nothing. Changing the source never rebuilds the pipeline; a
// new target format does (set_target_format). Set 3 (the pass's own) holds the compute path's
// storage target (binding 0), the automatic-exposure state (binding 1, a uniform buffer), the kLut
// LUT (binding 2, a 3D RGBA16F image, linear filter) and the blue-noise dither tile (binding 3).
//
// Automatic exposure (TonemapSettings::auto_exposure): record(graph) adds "Exposure histogram" and
// "Exposure adaptation" compute passes before "Tonemapping" (record(cmd, ...) records the same
// dispatches into the host's command buffer); the exposure stays on the GPU and carries over from
// frame to frame (temporal adaptation) in the pass's own buffers.
//
// Threading: render thread only.
#include <himalaya/graph/frame_resources.h>
#include <himalaya/graph/render_graph.h>
#include <himalaya/passes/tonemap_operators.h>
#include <himalaya/rhi/buffer.h>
#include <himalaya/rhi/pipeline.h>

#include <memory>

namespace himalaya::passes {

// True when the shader must encode sRGB itself (the target format does not).
[[nodiscard]] bool tonemapping_needs_shader_srgb(VkFormat target_format);
// True for the 8-bit UNORM/sRGB colour formats, the ones TonemapSettings::dither applies to.
[[nodiscard]] bool tonemapping_target_is_8bit(VkFormat target_format);

// Graphics: a fullscreen triangle into a color attachment (swapchains, any format).
// Compute: a compute dispatch into a storage image: R8G8B8A8_UNORM (sRGB-encoded in the shader),
// R16G16B16A16_UNORM (PQ stills) or R16G16B16A16_SFLOAT (scRGB); any output transform into any of
// them. For headless targets on GPUs whose fragment path is narrow (bench tonemap compares both).
enum class TonemapPath { kGraphics, kCompute };

// Headless SDR output: the compute path into R8G8B8A8_UNORM where the device can store to it, else
// the graphics path into R8G8B8A8_SRGB. Either way the bytes are sRGB-encoded.
struct OffscreenTonemapTarget {
    TonemapPath path = TonemapPath::kGraphics;
    VkFormat format = VK_FORMAT_R8G8B8A8_SRGB;
};
[[nodiscard]] OffscreenTonemapTarget preferred_offscreen_target(const rhi::Context& ctx);
// For an output transform: the above for kSrgb; R16G16B16A16_UNORM (PQ code values, PNG16 stills)
// for kPq and R16G16B16A16_SFLOAT for kScRgb, through the compute path where the device can store
// to that format, else the graphics path.
[[nodiscard]] OffscreenTonemapTarget preferred_offscreen_target(const rhi::Context& ctx, OutputTransform output);

class TonemappingPass {
public:
    // `resources` provides the set layouts (and, for record(graph), the per-frame sets); it must
    // outlive the pass.
    // kCompute requires a target_format of the compute path (above) with storage support on the device.
    [[nodiscard]] static Result<std::unique_ptr<TonemappingPass>> create(rhi::Context& ctx,
                                                                         graph::FrameResources& resources,
                                                                         VkFormat target_format,
                                                                         TonemapPath path = TonemapPath::kGraphics,
                                                                         const TonemapSettings& settings = {});
    [[nodiscard]] TonemapPath path() const { return path_; }
    // Usage flags the target image needs for this pass.
    [[nodiscard]] VkImageUsageFlags target_usage() const;

    // Selects the display transform for the frames recorded from now on (frames already recorded
    // keep theirs). Builds the operator's pipeline the first time it is selected and uploads a new
    // LUT (waits for the GPU then); on failure (or invalid settings: kInvalidArgument) the previous
    // settings stay.
    [[nodiscard]] Status set_settings(const TonemapSettings& settings);
    [[nodiscard]] const TonemapSettings& settings() const { return settings_; }
    // Pipelines built so far (tests check that switching settings builds nothing it need not).
    [[nodiscard]] uint64_t pipeline_builds() const { return pipeline_builds_; }
    // Pixels per invocation of the compute path (one column, 8 rows apart): 2, or
    // HIMALAYA_TONEMAP_ROWS (1, 2, 4 or 8; another value fails create of a compute-path pass with
    // kInvalidArgument; the graphics path ignores it).
    [[nodiscard]] uint32_t compute_rows() const { return compute_rows_; }

    // Rebuilds the pipeline only if the format differs (e.g. a recreated swapchain); the old one is
    // kept when the rebuild fails.
    [[nodiscard]] Status set_target_format(VkFormat format);
    [[nodiscard]] VkFormat target_format() const { return format_; }

    // Through the render graph: points this frame's Set 2 binding 0 at frame.hdr_color (only if it
    // changed), and adds the pass "Tonemapping" (graphics: hdr_color sampled in the fragment shader,
    // target written as the color attachment; compute: sampled and storage-written in compute),
    // preceded by the automatic-exposure passes when enabled.
    void record(graph::RenderGraph& graph, const graph::FrameContext& frame) const;

    // The next automatic-exposure frame adapts at once (e.g. after a scene change).
    void reset_auto_exposure() const { exposure_initialized_ = false; }
    // The adapted exposure as the GPU last wrote it. Waits for the GPU (tests and tools; a frame
    // loop never needs it).
    struct AutoExposureReading {
        float exposure = 1.0f;
        float key_luminance = 0.0f;
        uint32_t counted = 0;  // non-black pixels in the last histogram
        bool valid = false;    // false until a frame with automatic exposure ran
    };
    [[nodiscard]] Result<AutoExposureReading> read_auto_exposure() const;

    // Parameters of the plain path.
    struct DirectParams {
        float exposure = 1.0f;  // linear multiplier (2^EV)
        uint32_t debug_render_mode = 0;
        uint32_t frame_index = 0;  // host's frame-in-flight slot (< Context::frames_in_flight())
    };
    // For hosts with their own graph (graphics path only): source must be in SHADER_READ_ONLY_OPTIMAL
    // and target in COLOR_ATTACHMENT_OPTIMAL; the host records the barriers for both (with automatic
    // exposure the source is also read by compute shaders: the host's barrier must cover them).
    // Uses the pass's own UBO and sets of `params.frame_index`, which must not be in use by a
    // pending command buffer. With automatic exposure the histogram and adaptation dispatches (and
    // the barriers of the pass's own buffers) are recorded into `cmd` before the draw, outside any
    // render pass instance; the exposure carries over between calls as in record(graph, frame).
    [[nodiscard]] Status record(VkCommandBuffer cmd, VkImageView source, VkImageView target, VkExtent2D extent,
                                const DirectParams& params);

private:
    TonemappingPass() = default;
    // What the shader's TonemapParams block receives (tonemap_pass.glsl).
    struct PushConstants {
        float reinhard_white = 4.0f;
        uint32_t agx_look = 0;
        float dither_amplitude = 0.0f;
        uint32_t dither_seed = 0;
        float lut_min_ev = -12.5f;
        float lut_range_ev = 25.0f;
        float paper_white_nits = 203.0f;
        float pad = 0.0f;
    };
    [[nodiscard]] Status create_auto_exposure();
    // Uploads `lut` (or, null, a 2^3 placeholder) into lut_image_; frames bind it as they are recorded.
    [[nodiscard]] Status upload_lut(std::shared_ptr<const DisplayLut> lut);
    // Points this slot's Set 3 binding 2 at lut_image_ if it changed.
    void bind_lut(uint32_t slot) const;
    [[nodiscard]] Result<rhi::Pipeline> build(VkFormat format, const TonemapSettings& settings);
    // The push constants of the next recorded frame (advances the temporal-dither frame count).
    [[nodiscard]] PushConstants push_constants() const;
    [[nodiscard]] static size_t pipeline_index(const TonemapSettings& s) {
        return ((size_t(s.op) * 2 + (s.auto_exposure.enabled ? 1 : 0)) * 3 + size_t(s.output)) * 2 + (s.dither ? 1 : 0);
    }
    // Whether `settings` dithers into this pass's target (8-bit SDR targets only).
    [[nodiscard]] bool dithers(const TonemapSettings& settings, VkFormat format) const;
    [[nodiscard]] const rhi::Pipeline& current() const { return pipelines_[pipeline_index(settings_)]; }
    // Adds the histogram and adaptation passes; returns the exposure buffer for the tonemapping pass.
    [[nodiscard]] graph::BufferId record_auto_exposure(graph::RenderGraph& graph,
                                                       const graph::FrameContext& frame) const;
    static void draw(VkCommandBuffer cmd, VkPipeline pipeline, VkPipelineLayout layout, const PushConstants& push,
                     VkImageView target, VkExtent2D extent, const std::array<VkDescriptorSet, 4>& sets);

    rhi::Context* ctx_ = nullptr;
    graph::FrameResources* resources_ = nullptr;
    std::unique_ptr<graph::FrameResources> direct_;  // own sets for the plain path, made on first use
    VkFormat format_ = VK_FORMAT_UNDEFINED;
    TonemapPath path_ = TonemapPath::kGraphics;
    TonemapSettings settings_;
    std::array<rhi::Pipeline, (kTonemapOperators.size() + 1) * 2 * 3 * 2> pipelines_;  // by pipeline_index, for format_
    uint64_t pipeline_builds_ = 0;
    uint32_t compute_rows_ = 2;
    mutable uint32_t dither_frame_ = 0;  // frames recorded with temporal dithering
    // Set 3, one per frame in flight: binding 0 the compute path's storage target (rewritten on
    // change), binding 1 the exposure state.
    rhi::DescriptorSetLayout target_layout_;
    rhi::DescriptorPool target_pool_;
    std::array<VkDescriptorSet, rhi::kMaxFramesInFlight> target_sets_{};
    mutable std::array<VkImageView, rhi::kMaxFramesInFlight> target_views_{};
    // Automatic exposure: histogram (256 bins) and ExposureState buffers, their graph states, the
    // set binding both (Set 3 of the histogram pipeline, Set 0 of the adaptation pipeline).
    rhi::Buffer histogram_;
    rhi::Buffer exposure_;
    mutable graph::ResourceState histogram_state_;
    mutable graph::ResourceState exposure_state_;
    mutable bool exposure_initialized_ = false;
    rhi::DescriptorSetLayout exposure_layout_;
    rhi::DescriptorPool exposure_pool_;
    VkDescriptorSet exposure_set_ = VK_NULL_HANDLE;
    rhi::Pipeline histogram_pipeline_;
    rhi::Pipeline adapt_pipeline_;
    // kLut: the 3D LUT (N^3, RGBA16F, sampled with lut_sampler_) of lut_ (a placeholder until one
    // is set).
    std::shared_ptr<const DisplayLut> lut_;
    rhi::Image lut_image_;
    rhi::Sampler lut_sampler_;
    // Dithering: the blue-noise tile (dither_noise.h), Set 3 binding 3.
    rhi::Image noise_image_;
    mutable graph::ResourceState noise_state_;
    mutable graph::ResourceState lut_state_;
    mutable std::array<VkImageView, rhi::kMaxFramesInFlight> lut_views_{};
};

}  // namespace himalaya::passes

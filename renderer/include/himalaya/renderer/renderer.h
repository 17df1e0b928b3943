#pragma once
// The renderer of the `himalaya` tool and viewer: the rasterized forward path and the path-traced
// accumulation path, the asynchronous denoiser between the accumulation and the tonemapping pass,
// and the seed's runtime parameters. It records one frame into a render graph; the caller owns the
// frame loop (headless FrameRing or swapchain) and submits.
//
// Threading: render thread only (the Denoiser's worker is internal to denoise::Denoiser).
#include <himalaya/base/host_image.h>
#include <himalaya/denoise/denoiser.h>
#include <himalaya/graph/frame_resources.h>
#include <himalaya/passes/forward_pass.h>
#include <himalaya/passes/path_tracer_pass.h>
#include <himalaya/passes/tonemapping_pass.h>
#include <himalaya/scene/scene.h>

#include <memory>
#include <optional>

namespace himalaya::renderer {

enum class RenderMode { kPathTracing, kRaster };

// The seed's parameters ("Configuration and Control") and the path tracer's.
struct RenderSettings {
    RenderMode mode = RenderMode::kPathTracing;
    float ev = 0.0f;                  // exposure = 2^ev, applied after accumulation and denoising
    uint32_t debug_render_mode = 0;   // >= 4: passthrough (no exposure, no ACES)
    passes::TonemapSettings tonemap;  // display transform (operator, dithering); never resets accumulation
    uint32_t target_samples = 2048;   // accumulation stops here; 0 = unlimited
    passes::PathTraceSettings path_tracing;
    bool denoise_enabled = true;
    bool show_denoised = true;
    bool auto_denoise = true;
    uint32_t auto_denoise_interval = 64;  // clamped to >= 1
    denoise::DenoiseBackendOptions denoiser;
    // DenoiserOptions::readback_timeout_s: how long the denoiser's worker waits for the frame that
    // records its readback (never submitted, hung or lost GPU). Read when the denoiser is created
    // (the first path-traced frame with denoising on).
    double denoise_readback_timeout_s = 10.0;
    denoise::DenoiserFaults denoiser_faults;  // test seam (DenoiserFaults); applied from the next request
};

// What the frame needs from the caller's submit.
struct FrameSubmitInfo {
    std::vector<VkSemaphoreSubmitInfo> signals;  // add to this frame's vkQueueSubmit2
};

// Which image the tonemapping pass reads this frame.
enum class DisplaySource { kRaster, kAccumulation, kDenoised };

struct RendererStats {
    uint32_t sample_count = 0;
    uint32_t generation = 0;
    bool converged = false;
    DisplaySource source = DisplaySource::kAccumulation;
    denoise::DenoiseState denoise_state = denoise::DenoiseState::kIdle;
    uint32_t denoised_sample_count = 0;      // samples in the image shown as denoised (0 = none)
    uint32_t last_trigger_sample_count = 0;  // samples captured by the last denoise request
    denoise::DenoiseTimings denoise_timings;
    std::string denoise_error;
    uint64_t denoise_memory_bytes = 0;
    std::string denoise_device;  // where the denoiser runs: "cpu", "gpu", "" (not decided yet)
    uint64_t uploads_shown = 0;  // denoised results uploaded so far (all generations)
};

class Renderer {
public:
    [[nodiscard]] static Result<std::unique_ptr<Renderer>> create(
        rhi::Context& ctx, scene::Scene scene, VkFormat target_format, VkExtent2D extent,
        const RenderSettings& settings, passes::TonemapPath tonemap_path = passes::TonemapPath::kGraphics);
    ~Renderer();

    // Records this frame into `graph` (reset by the caller) for frame-in-flight `slot`. With a
    // target, the tonemapping pass writes it; without, only accumulation/denoising run.
    [[nodiscard]] Result<FrameSubmitInfo> record(graph::RenderGraph& graph, uint32_t slot,
                                                 std::optional<graph::ImageId> target);
    // After the frame's submission (Context::submit, or the host's submit of a frame announced
    // with Context::begin_host_submission).
    void after_submit();

    // Controls. Each change that alters the traced image bumps the accumulation generation.
    void set_settings(const RenderSettings& settings);
    [[nodiscard]] const RenderSettings& settings() const { return settings_; }
    void set_camera(const scene::Camera& camera);
    [[nodiscard]] const scene::Camera& camera() const { return camera_; }
    [[nodiscard]] Status resize(VkExtent2D extent);
    [[nodiscard]] Status set_scene(scene::Scene scene);  // waits for the GPU
    [[nodiscard]] Status set_target_format(VkFormat format) { return tonemap_->set_target_format(format); }
    void reset_accumulation();
    // Asks for one denoise as soon as the denoiser is idle (works with auto on too); cleared by a reset.
    void request_manual_denoise() { manual_denoise_ = true; }

    [[nodiscard]] RendererStats stats() const;
    [[nodiscard]] VkExtent2D extent() const { return extent_; }
    [[nodiscard]] const scene::Scene& scene() const { return scene_; }
    [[nodiscard]] bool converged() const;
    // True once the image shown is final: converged and, if denoising is on, the denoised result of
    // the final sample count is displayed (or the denoiser has failed).
    [[nodiscard]] bool finished() const;

    // Reads back the HDR image the tonemapping pass reads (denoised, accumulation or raster HDR), RGBA.
    [[nodiscard]] Result<base::HostImage> read_display_hdr();
    // Reads back the path tracer's accumulated color, albedo or normal (RGBA).
    enum class Aov { kColor, kAlbedo, kNormal };
    [[nodiscard]] Result<base::HostImage> read_aov(Aov aov);

private:
    Renderer() = default;
    [[nodiscard]] Status ensure_pt_images();
    [[nodiscard]] Status ensure_raster_images();
    [[nodiscard]] graph::GlobalUniforms make_globals() const;
    [[nodiscard]] Result<base::HostImage> read(const rhi::Image& image, graph::ResourceState& state);

    rhi::Context* ctx_ = nullptr;
    scene::Scene scene_;
    scene::Camera camera_;
    RenderSettings settings_;
    VkExtent2D extent_{};
    std::unique_ptr<graph::FrameResources> resources_;
    std::unique_ptr<passes::TonemappingPass> tonemap_;
    std::unique_ptr<passes::PathTracerPass> reference_;
    std::unique_ptr<passes::ForwardPass> forward_;
    std::unique_ptr<denoise::Denoiser> denoiser_;

    // Path-tracing images (allocated on first PT use) and their tracked states.
    rhi::Image accumulation_, albedo_, normal_, denoised_;
    graph::ResourceState accumulation_state_, albedo_state_, normal_state_, denoised_state_;
    // Raster images.
    rhi::Image hdr_color_, depth_;
    graph::ResourceState hdr_state_, depth_state_;

    uint32_t sample_count_ = 0;
    uint32_t generation_ = 0;
    bool reset_pending_ = true;
    bool manual_denoise_ = false;
    uint32_t last_trigger_samples_ = 0;
    uint32_t denoised_generation_ = UINT32_MAX;
    uint32_t denoised_samples_ = 0;
    bool upload_recorded_ = false;
    uint32_t upload_samples_ = 0;
    uint64_t uploads_shown_ = 0;
    DisplaySource last_source_ = DisplaySource::kAccumulation;
};

[[nodiscard]] const char* display_source_name(DisplaySource source);

}  // namespace himalaya::renderer

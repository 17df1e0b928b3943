#pragma once
// PathTracerPass: the compute-shader path tracer (shaders/pathtrace.comp). One sample per pixel
// per record(), accumulated as a running mean into `accumulation` (R32G32B32A32_SFLOAT), with the
// first-hit albedo and shading normal accumulated the same way into R16G16B16A16_SFLOAT images.
//
// Owns the scene's GPU buffers (BVH, triangles, materials, emitters, spheres) and textures; binds
// the textures into Set 1 of the FrameResources. Threading: render thread only. set_scene() and
// destruction require that no frame using the old scene is in flight (the owner waits idle).
#include <himalaya/graph/frame_resources.h>
#include <himalaya/graph/render_graph.h>
#include <himalaya/rhi/pipeline.h>
#include <himalaya/scene/gpu_scene.h>
#include <himalaya/scene/scene.h>

#include <array>
#include <memory>
#include <vector>

namespace himalaya::passes {

struct PathTraceSettings {
    uint32_t max_bounces = 8;
    bool next_event_estimation = true;
    float firefly_clamp = 0.0f;  // max luminance of one sample; 0 = off (unbiased)
    // Tests of the estimators: emitters and the environment map reach the image only through
    // next-event estimation (BSDF-sampled hits on them count 0), instead of MIS of both. Needs
    // next_event_estimation; off = MIS (the default, what renders use).
    bool light_sampling_only = false;
    uint32_t seed = 0;
};

class PathTracerPass {
public:
    [[nodiscard]] static Result<std::unique_ptr<PathTracerPass>> create(rhi::Context& ctx,
                                                                        graph::FrameResources& resources,
                                                                        const scene::Scene& scene);
    // Replaces the scene (GPU must be idle for the old one).
    [[nodiscard]] Status set_scene(const scene::Scene& scene);

    struct Targets {
        graph::ImageId accumulation;  // storage, R32G32B32A32_SFLOAT
        graph::ImageId albedo;        // storage, R16G16B16A16_SFLOAT
        graph::ImageId normal;        // storage, R16G16B16A16_SFLOAT
    };
    // Adds the pass "Reference View": traces sample number `sample_index` (0 overwrites) of
    // `camera` at the targets' size. Points the slot's output set at the targets if they changed.
    void record(graph::RenderGraph& graph, const graph::FrameContext& frame, const Targets& targets,
                const scene::Camera& camera, uint32_t sample_index, const PathTraceSettings& settings);

    [[nodiscard]] const scene::GpuSceneHeader& scene_header() const { return header_; }

private:
    PathTracerPass() = default;
    rhi::Context* ctx_ = nullptr;
    graph::FrameResources* resources_ = nullptr;
    rhi::DescriptorSetLayout scene_layout_;
    rhi::DescriptorSetLayout output_layout_;
    rhi::DescriptorPool pool_;
    VkDescriptorSet scene_set_ = VK_NULL_HANDLE;
    std::array<VkDescriptorSet, rhi::kMaxFramesInFlight> output_sets_{};
    std::array<std::array<VkImageView, 3>, rhi::kMaxFramesInFlight> output_views_{};
    // [0]: shadow rays take the any-hit walk; [1]: they see through shadow-transparent shells
    // (specialization constant 101; chosen by the scene's header flag).
    rhi::Pipeline pipelines_[2];
    std::vector<rhi::Buffer> buffers_;
    scene::GpuSceneHeader header_;
};

}  // namespace himalaya::passes

#pragma once
// ForwardPass: the rasterized path. Draws every mesh of a Scene into an HDR colour attachment
// (R16G16B16A16_SFLOAT) with a D32_SFLOAT depth buffer, 1 sample, shading each pixel with the
// metallic-roughness model of shaders/forward.frag:
//   - the scene's directional light: Lambert diffuse × (1 - F) + GGX specular (Schlick Fresnel,
//     height-uncorrelated Smith G), the same BSDF as the path tracer;
//   - every emissive triangle (the kForwardMaxEmitters most powerful ones) as an unshadowed area
//     light: exact polygon irradiance (Lambert's formula, clipped to the horizon) for the diffuse
//     lobe, GGX evaluated towards the mean of its clipped corners, the lobe widened by its solid angle
//     for the specular one. This is what lights the Cornell box's walls;
//   - the uniform environment as ambient: environment × (diffuse × (1 - S) + S), S = the split-sum
//     specular albedo approximation of Karis 2014;
//   - emission, on the geometric-normal side only.
// No shadows. Output is unclamped linear radiance (capped at the largest finite half, 65504), the
// background is the environment radiance (in every debug mode). Surfaces are two-sided. Debug
// render modes (bindings.glsl): 1 diffuse lobes of every light and the environment, 2 their
// specular lobes, 3 the environment term only (no emission in 1-3), 4 the shading normal as
// 0.5 n + 0.5, 5 metallic, 6 roughness, 7 AO (= 1: none computed); others render as 0.
//
// GlobalUBO fields read (Set 0, filled by the caller, e.g. with make_scene_uniforms): view_projection,
// camera_position_and_exposure.xyz (not the exposure: tonemapping applies it), light_direction
// (xyz towards the light, w intensity), light_color.rgb, environment_color.rgb, debug_render_mode.
//
// Depth: standard Z as Camera::projection_matrix gives it (0 at the near plane, 1 at the far
// plane), cleared to 1, compare LESS.
//
// Owns the scene's vertex, index and emitter buffers and its textures, and binds the textures into
// Set 1 of the FrameResources at their Scene::textures index (uploaded as R8G8B8A8_UNORM and
// sRGB-decoded in the shader, exactly as PathTracerPass binds them).
// Threading: render thread only. set_scene() and destruction require that no frame using the old
// scene is in flight (the owner waits idle).
#include <himalaya/graph/frame_resources.h>
#include <himalaya/graph/render_graph.h>
#include <himalaya/rhi/pipeline.h>
#include <himalaya/scene/scene.h>

#include <memory>
#include <vector>

namespace himalaya::passes {

// Emissive triangles lit as area lights; the rest of a scene's emitters (by power) are ignored.
// Equals FORWARD_MAX_EMITTERS of forward.frag.
inline constexpr uint32_t kForwardMaxEmitters = 64;

// The GlobalUBO fields ForwardPass reads, from the scene's camera (aspect of `extent`), light and
// environment: view, projection, view_projection, inverse_view_projection, camera position with
// `exposure` (linear, 2^EV) in .w, screen_size, light_direction (normalized, w = intensity),
// light_color, environment_color. debug_render_mode, feature_flags, frame_index and sample_index
// stay 0 for the caller to set.
[[nodiscard]] graph::GlobalUniforms make_scene_uniforms(const scene::Scene& scene, VkExtent2D extent, float exposure);

class ForwardPass {
public:
    // `resources` provides the set layouts and Set 1; it must outlive the pass. Fails if the scene
    // is invalid or has more textures than Set 1 holds.
    [[nodiscard]] static Result<std::unique_ptr<ForwardPass>> create(rhi::Context& ctx,
                                                                     graph::FrameResources& resources,
                                                                     const scene::Scene& scene);
    // Replaces the scene (GPU must be idle for the old one); on failure the old scene stays.
    [[nodiscard]] Status set_scene(const scene::Scene& scene);

    // Adds the pass "Forward": clears `hdr_color` (R16G16B16A16_SFLOAT colour attachment) to the
    // scene's environment radiance and `depth` (D32_SFLOAT, depth aspect) to 1, then draws every
    // mesh. Both images must have the same extent; the viewport covers it. Binds Sets 0-2 of
    // `frame`. The pass must outlive the graph's execute().
    void record(graph::RenderGraph& graph, const graph::FrameContext& frame, graph::ImageId hdr_color,
                graph::ImageId depth) const;

    // Emissive triangles the pass lights with (at most kForwardMaxEmitters).
    [[nodiscard]] uint32_t emitter_count() const { return emitter_count_; }

private:
    struct Draw {
        uint32_t first_index = 0;
        uint32_t index_count = 0;
        int32_t vertex_offset = 0;
        uint32_t material = 0;
        bool has_tangents = false;
    };

    ForwardPass() = default;

    rhi::Context* ctx_ = nullptr;
    graph::FrameResources* resources_ = nullptr;
    rhi::DescriptorSetLayout emitter_layout_;
    rhi::DescriptorPool pool_;
    VkDescriptorSet emitter_set_ = VK_NULL_HANDLE;
    rhi::Pipeline pipeline_;
    rhi::Buffer vertices_;
    rhi::Buffer indices_;
    rhi::Buffer emitters_;
    std::vector<Draw> draws_;
    std::vector<scene::Material> materials_;
    glm::vec3 environment_{0.0f};
    uint32_t emitter_count_ = 0;
};

}  // namespace himalaya::passes

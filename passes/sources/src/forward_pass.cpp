#include <himalaya/passes/forward_pass.h>
#include <himalaya/passes/scene_textures.h>

#include <himalaya/graph/gpu_transfer.h>
#include <himalaya/shaders_sources.h>

#include <algorithm>
#include <array>
#include <cassert>
#include <cstddef>
#include <numeric>
#include <span>
#include <string>

namespace himalaya::passes {

namespace {

// Mirrors `ForwardMaterial` of forward.frag.
struct MaterialConstants {
    glm::vec4 base_color_metallic;
    glm::vec4 emission_roughness;
    glm::ivec4 texture_indices;
    float normal_scale;
    uint32_t flags;
    float specular;
    uint32_t reserved;
};
static_assert(sizeof(MaterialConstants) == 64);
constexpr uint32_t kFlagTangents = 1u;

// Mirrors `ForwardEmitters` of forward.frag (std140).
struct EmitterData {
    glm::vec4 v0;  // w: plane offset below which a point counts as on the emitter
    glm::vec4 v1;
    glm::vec4 v2;
    glm::vec4 radiance;
};
struct EmitterBlock {
    glm::uvec4 count{0u};
    std::array<EmitterData, kForwardMaxEmitters> emitters{};
};
static_assert(sizeof(EmitterData) == 64);
static_assert(sizeof(EmitterBlock) == 16 + 64 * kForwardMaxEmitters);

// scene::Vertex as the vertex input reads it.
static_assert(sizeof(scene::Vertex) == 48);
static_assert(offsetof(scene::Vertex, normal) == 12);
static_assert(offsetof(scene::Vertex, uv) == 24);
static_assert(offsetof(scene::Vertex, tangent) == 32);

constexpr uint32_t kEmitterSet = 3;

template <typename T>
std::span<const std::byte> bytes_of(const std::vector<T>& v) {
    return {reinterpret_cast<const std::byte*>(v.data()), v.size() * sizeof(T)};
}

// The most powerful emissive triangles of `scene` (Scene::emissive_triangles), at most
// kForwardMaxEmitters.
EmitterBlock gather_emitters(const scene::Scene& scene) {
    std::vector<uint32_t> order(scene.emissive_triangles.size());
    std::iota(order.begin(), order.end(), 0u);
    std::stable_sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) {
        return scene.emissive_triangles[a].power > scene.emissive_triangles[b].power;
    });
    const std::vector<scene::TriangleRef> traced = scene.traced_triangles();
    EmitterBlock block;
    uint32_t count = 0;
    for (uint32_t i : order) {
        if (count == kForwardMaxEmitters) break;
        const scene::EmissiveTriangle& e = scene.emissive_triangles[i];
        if (e.triangle >= traced.size()) continue;
        const scene::Triangle t = scene.triangle(traced[e.triangle]);
        const float longest = std::max({glm::length(t.v1 - t.v0), glm::length(t.v2 - t.v1), glm::length(t.v0 - t.v2)});
        block.emitters[count++] = {glm::vec4(t.v0, 1e-4f * longest), glm::vec4(t.v1, 0.0f), glm::vec4(t.v2, 0.0f),
                                   glm::vec4(e.radiance, 0.0f)};
    }
    block.count.x = count;
    return block;
}

}  // namespace

graph::GlobalUniforms make_scene_uniforms(const scene::Scene& scene, VkExtent2D extent, float exposure) {
    const float width = float(std::max(extent.width, 1u));
    const float height = float(std::max(extent.height, 1u));
    graph::GlobalUniforms g;
    g.view = scene.camera.view_matrix();
    g.projection = scene.camera.projection_matrix(width / height);
    g.view_projection = g.projection * g.view;
    g.inverse_view_projection = glm::inverse(g.view_projection);
    g.camera_position_and_exposure = glm::vec4(scene.camera.position, exposure);
    g.screen_size = glm::vec4(width, height, 1.0f / width, 1.0f / height);
    const float length = glm::length(scene.light.direction);
    const glm::vec3 direction = length > 0.0f ? scene.light.direction / length : glm::vec3(0.0f, 1.0f, 0.0f);
    g.light_direction = glm::vec4(direction, scene.light.intensity);
    g.light_color = glm::vec4(scene.light.color, 0.0f);
    g.environment_color = glm::vec4(scene.environment.mean_radiance(), 0.0f);
    return g;
}

Result<std::unique_ptr<ForwardPass>> ForwardPass::create(rhi::Context& ctx, graph::FrameResources& resources,
                                                         const scene::Scene& scene) {
    std::unique_ptr<ForwardPass> pass(new ForwardPass());
    pass->ctx_ = &ctx;
    pass->resources_ = &resources;

    const VkDescriptorSetLayoutBinding binding{0, VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, 1, VK_SHADER_STAGE_FRAGMENT_BIT,
                                               nullptr};
    auto layout = rhi::DescriptorSetLayout::create(ctx, std::span(&binding, 1), "Forward emitters");
    if (!layout) return layout.error();
    pass->emitter_layout_ = std::move(*layout);
    const rhi::DescriptorSetLayout* layouts[] = {&pass->emitter_layout_};
    auto pool = rhi::DescriptorPool::create(ctx, layouts, 1);
    if (!pool) return pool.error();
    pass->pool_ = std::move(*pool);
    auto set = pass->pool_.allocate(pass->emitter_layout_);
    if (!set) return set.error();
    pass->emitter_set_ = *set;

    rhi::GraphicsPipelineDesc desc;
    desc.vertex.spirv = shaders_sources::find("forward.vert");
    desc.fragment.spirv = shaders_sources::find("forward.frag");
    const uint32_t texture_array_size = resources.layouts().texture_array_size;
    desc.vertex.constants = {{100, texture_array_size}};
    desc.fragment.constants = {{100, texture_array_size}};
    const auto seed = resources.layouts().handles();
    desc.set_layouts = {seed[0], seed[1], seed[2], pass->emitter_layout_.handle()};
    static_assert(kEmitterSet == 3);
    desc.push_constants = {{VK_SHADER_STAGE_FRAGMENT_BIT, 0, sizeof(MaterialConstants)}};
    desc.color_formats = {VK_FORMAT_R16G16B16A16_SFLOAT};
    desc.depth_format = VK_FORMAT_D32_SFLOAT;
    desc.vertex_bindings = {{0, sizeof(scene::Vertex), VK_VERTEX_INPUT_RATE_VERTEX}};
    desc.vertex_attributes = {
        {0, 0, VK_FORMAT_R32G32B32_SFLOAT, uint32_t(offsetof(scene::Vertex, position))},
        {1, 0, VK_FORMAT_R32G32B32_SFLOAT, uint32_t(offsetof(scene::Vertex, normal))},
        {2, 0, VK_FORMAT_R32G32_SFLOAT, uint32_t(offsetof(scene::Vertex, uv))},
        {3, 0, VK_FORMAT_R32G32B32A32_SFLOAT, uint32_t(offsetof(scene::Vertex, tangent))},
    };
    desc.cull_mode = VK_CULL_MODE_NONE;  // surfaces are two-sided
    desc.depth_test = true;
    desc.depth_write = true;
    desc.depth_compare = VK_COMPARE_OP_LESS;
    desc.name = "Forward";
    auto pipeline = rhi::Pipeline::create_graphics(ctx, desc);
    if (!pipeline) return pipeline.error();
    pass->pipeline_ = std::move(*pipeline);
    HIMALAYA_TRY(pass->set_scene(scene));
    return pass;
}

Status ForwardPass::set_scene(const scene::Scene& scene) {
    HIMALAYA_TRY(scene.validate());
    std::vector<scene::Vertex> vertices;
    std::vector<uint32_t> indices;
    std::vector<Draw> draws;
    for (const scene::Mesh& mesh : scene.meshes) {
        if (mesh.indices.empty()) continue;
        if (vertices.size() + mesh.vertices.size() > size_t(INT32_MAX)) {
            return make_error(ErrorCode::kInvalidArgument, "scene '" + scene.name + "' has more than 2^31 vertices");
        }
        draws.push_back({uint32_t(indices.size()), uint32_t(mesh.indices.size()), int32_t(vertices.size()),
                         mesh.material, mesh.has_tangents});
        vertices.insert(vertices.end(), mesh.vertices.begin(), mesh.vertices.end());
        indices.insert(indices.end(), mesh.indices.begin(), mesh.indices.end());
    }

    rhi::Buffer vertex_buffer;
    rhi::Buffer index_buffer;
    if (!draws.empty()) {
        graph::ResourceState state;
        auto vb = graph::upload_buffer(*ctx_, bytes_of(vertices), VK_BUFFER_USAGE_VERTEX_BUFFER_BIT,
                                       graph::Use::kVertexIndexRead, state, "Forward vertices");
        if (!vb) return vb.error();
        vertex_buffer = std::move(*vb);
        auto ib = graph::upload_buffer(*ctx_, bytes_of(indices), VK_BUFFER_USAGE_INDEX_BUFFER_BIT,
                                       graph::Use::kVertexIndexRead, state, "Forward indices");
        if (!ib) return ib.error();
        index_buffer = std::move(*ib);
    }
    const std::vector<EmitterBlock> emitters{gather_emitters(scene)};
    graph::ResourceState emitter_state;
    auto emitter_buffer = graph::upload_buffer(*ctx_, bytes_of(emitters), VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT,
                                               graph::Use::kUniformRead, emitter_state, "Forward emitters");
    if (!emitter_buffer) return emitter_buffer.error();

    HIMALAYA_TRY(bind_scene_textures(*ctx_, *resources_, scene));

    // Old buffers and images are destroyed once the GPU is done with them.
    vertices_ = std::move(vertex_buffer);
    indices_ = std::move(index_buffer);
    emitters_ = std::move(*emitter_buffer);
    draws_ = std::move(draws);
    materials_ = scene.materials;
    environment_ = scene.environment.radiance;
    emitter_count_ = emitters[0].count.x;
    rhi::write_uniform_buffer(*ctx_, emitter_set_, 0, emitters_.handle(), 0, sizeof(EmitterBlock));
    return {};
}

void ForwardPass::record(graph::RenderGraph& graph, const graph::FrameContext& frame, graph::ImageId hdr_color,
                         graph::ImageId depth) const {
    const graph::ImportedImage color_image = graph.image(hdr_color);
    const graph::ImportedImage depth_image = graph.image(depth);
    assert(color_image.extent.width == depth_image.extent.width &&
           color_image.extent.height == depth_image.extent.height);
    const std::array<VkDescriptorSet, 4> sets = {frame.global_set, frame.texture_set, frame.render_target_set,
                                                 emitter_set_};
    graph.add_pass("Forward")
        .use(hdr_color, graph::Use::kColorAttachmentWrite)
        .use(depth, graph::Use::kDepthAttachment)
        .execute([this, color_image, depth_image, sets](VkCommandBuffer cmd) {
            const VkExtent2D extent = color_image.extent;
            VkRenderingAttachmentInfo color{VK_STRUCTURE_TYPE_RENDERING_ATTACHMENT_INFO};
            color.imageView = color_image.view;
            color.imageLayout = VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL;
            color.loadOp = VK_ATTACHMENT_LOAD_OP_CLEAR;
            color.storeOp = VK_ATTACHMENT_STORE_OP_STORE;
            color.clearValue.color = {{environment_.r, environment_.g, environment_.b, 1.0f}};
            VkRenderingAttachmentInfo depth_attachment{VK_STRUCTURE_TYPE_RENDERING_ATTACHMENT_INFO};
            depth_attachment.imageView = depth_image.view;
            depth_attachment.imageLayout = VK_IMAGE_LAYOUT_DEPTH_ATTACHMENT_OPTIMAL;
            depth_attachment.loadOp = VK_ATTACHMENT_LOAD_OP_CLEAR;
            depth_attachment.storeOp = VK_ATTACHMENT_STORE_OP_STORE;
            depth_attachment.clearValue.depthStencil = {1.0f, 0};
            VkRenderingInfo rendering{VK_STRUCTURE_TYPE_RENDERING_INFO};
            rendering.renderArea = {{0, 0}, extent};
            rendering.layerCount = 1;
            rendering.colorAttachmentCount = 1;
            rendering.pColorAttachments = &color;
            rendering.pDepthAttachment = &depth_attachment;
            vkCmdBeginRendering(cmd, &rendering);
            if (!draws_.empty()) {
                const VkPipelineLayout layout = pipeline_.layout();
                vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, pipeline_.handle());
                vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, layout, 0, uint32_t(sets.size()),
                                        sets.data(), 0, nullptr);
                const VkViewport viewport{0.0f, 0.0f, float(extent.width), float(extent.height), 0.0f, 1.0f};
                const VkRect2D scissor{{0, 0}, extent};
                vkCmdSetViewport(cmd, 0, 1, &viewport);
                vkCmdSetScissor(cmd, 0, 1, &scissor);
                const VkBuffer vertex_buffer = vertices_.handle();
                const VkDeviceSize offset = 0;
                vkCmdBindVertexBuffers(cmd, 0, 1, &vertex_buffer, &offset);
                vkCmdBindIndexBuffer(cmd, indices_.handle(), 0, VK_INDEX_TYPE_UINT32);
                for (const Draw& draw : draws_) {
                    const scene::Material& m = materials_[draw.material];
                    MaterialConstants pc{};
                    pc.base_color_metallic = glm::vec4(m.base_color, m.metallic);
                    pc.emission_roughness = glm::vec4(m.emission, m.roughness);
                    pc.texture_indices = glm::ivec4(m.base_color_texture, m.metallic_roughness_texture,
                                                    m.normal_texture, m.emissive_texture);
                    pc.normal_scale = m.normal_scale;
                    pc.specular = m.specular;
                    pc.flags = draw.has_tangents ? kFlagTangents : 0u;
                    vkCmdPushConstants(cmd, layout, VK_SHADER_STAGE_FRAGMENT_BIT, 0, sizeof(pc), &pc);
                    vkCmdDrawIndexed(cmd, draw.index_count, 1, draw.first_index, draw.vertex_offset, 0);
                }
            }
            vkCmdEndRendering(cmd);
        });
}

}  // namespace himalaya::passes

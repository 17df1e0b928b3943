#include <himalaya/passes/path_tracer_pass.h>
#include <himalaya/passes/scene_textures.h>

#include <himalaya/graph/gpu_transfer.h>
#include <himalaya/shaders_sources.h>

#include <glm/gtc/type_ptr.hpp>

#include <cmath>
#include <cstring>

namespace himalaya::passes {

namespace {

struct PushConstants {
    glm::vec4 camera_position;
    glm::vec4 camera_forward;
    glm::vec4 camera_right;
    glm::vec4 camera_up;
    uint32_t sample_index;
    uint32_t seed;
    uint32_t max_bounces;
    uint32_t flags;
    float firefly_clamp;
    uint32_t width;
    uint32_t height;
    uint32_t pad;
};
static_assert(sizeof(PushConstants) == 96);

constexpr uint32_t kSceneBindingCount = scene::kGpuSceneBindingCount;

template <typename T>
std::span<const std::byte> bytes_of(const std::vector<T>& v) {
    return {reinterpret_cast<const std::byte*>(v.data()), v.size() * sizeof(T)};
}

}  // namespace

Result<std::unique_ptr<PathTracerPass>> PathTracerPass::create(rhi::Context& ctx, graph::FrameResources& resources,
                                                               const scene::Scene& scene) {
    std::unique_ptr<PathTracerPass> pass(new PathTracerPass());
    pass->ctx_ = &ctx;
    pass->resources_ = &resources;

    std::array<VkDescriptorSetLayoutBinding, kSceneBindingCount> scene_bindings{};
    for (uint32_t i = 0; i < kSceneBindingCount; ++i) {
        scene_bindings[i] = {i, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 1, VK_SHADER_STAGE_COMPUTE_BIT, nullptr};
    }
    auto scene_layout = rhi::DescriptorSetLayout::create(ctx, scene_bindings, "PT scene");
    if (!scene_layout) return scene_layout.error();
    pass->scene_layout_ = std::move(*scene_layout);
    std::array<VkDescriptorSetLayoutBinding, 3> output_bindings{};
    for (uint32_t i = 0; i < 3; ++i) {
        output_bindings[i] = {i, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, 1, VK_SHADER_STAGE_COMPUTE_BIT, nullptr};
    }
    auto output_layout = rhi::DescriptorSetLayout::create(ctx, output_bindings, "PT outputs");
    if (!output_layout) return output_layout.error();
    pass->output_layout_ = std::move(*output_layout);
    const rhi::DescriptorSetLayout* layouts[] = {&pass->scene_layout_, &pass->output_layout_};
    auto pool = rhi::DescriptorPool::create(ctx, layouts, ctx.frames_in_flight());
    if (!pool) return pool.error();
    pass->pool_ = std::move(*pool);
    auto scene_set = pass->pool_.allocate(pass->scene_layout_);
    if (!scene_set) return scene_set.error();
    pass->scene_set_ = *scene_set;
    for (uint32_t slot = 0; slot < ctx.frames_in_flight(); ++slot) {
        auto s = pass->pool_.allocate(pass->output_layout_);
        if (!s) return s.error();
        pass->output_sets_[slot] = *s;
    }

    for (uint32_t see_through = 0; see_through < 2; ++see_through) {
        rhi::ComputePipelineDesc desc;
        desc.shader.spirv = shaders_sources::find("pathtrace.comp");
        desc.shader.constants = {{100, resources.layouts().texture_array_size}, {101, see_through}};
        const auto seed = resources.layouts().handles();
        desc.set_layouts = {seed[0], seed[1], seed[2], pass->scene_layout_.handle(), pass->output_layout_.handle()};
        desc.push_constants = {{VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof(PushConstants)}};
        desc.name = see_through != 0 ? "Reference View (shadow-transparent)" : "Reference View";
        auto pipeline = rhi::Pipeline::create_compute(ctx, desc);
        if (!pipeline) return pipeline.error();
        pass->pipelines_[see_through] = std::move(*pipeline);
    }
    HIMALAYA_TRY(pass->set_scene(scene));
    return pass;
}

Status PathTracerPass::set_scene(const scene::Scene& scene) {
    auto flat = scene::flatten_scene(scene);
    if (!flat) return flat.error();
    header_ = flat->header;
    std::vector<rhi::Buffer> buffers;
    const std::vector<scene::GpuSceneHeader> header{flat->header};
    const std::array<std::span<const std::byte>, kSceneBindingCount> data = {
        bytes_of(flat->nodes),       bytes_of(flat->triangles),  bytes_of(flat->materials),
        bytes_of(flat->emissive),    bytes_of(flat->spheres),    bytes_of(header),
        bytes_of(flat->attributes),  bytes_of(flat->env_texels), bytes_of(flat->env_conditional),
        bytes_of(flat->env_marginal)};
    static constexpr std::array<const char*, kSceneBindingCount> kNames = {"PT nodes",
                                                                           "PT triangles",
                                                                           "PT materials",
                                                                           "PT emitters",
                                                                           "PT spheres",
                                                                           "PT header",
                                                                           "PT attributes",
                                                                           "PT environment texels",
                                                                           "PT environment conditional alias",
                                                                           "PT environment marginal alias"};
    for (uint32_t i = 0; i < kSceneBindingCount; ++i) {
        graph::ResourceState state;
        auto buffer = graph::upload_buffer(*ctx_, data[i], VK_BUFFER_USAGE_STORAGE_BUFFER_BIT,
                                           graph::Use::kStorageReadCompute, state, kNames[i]);
        if (!buffer) return buffer.error();
        buffers.push_back(std::move(*buffer));
    }
    HIMALAYA_TRY(bind_scene_textures(*ctx_, *resources_, scene));
    buffers_ = std::move(buffers);  // old buffers are destroyed once the GPU is done with them
    for (uint32_t i = 0; i < kSceneBindingCount; ++i)
        rhi::write_storage_buffer(*ctx_, scene_set_, i, buffers_[i].handle());
    return {};
}

void PathTracerPass::record(graph::RenderGraph& graph, const graph::FrameContext& frame, const Targets& targets,
                            const scene::Camera& camera, uint32_t sample_index, const PathTraceSettings& settings) {
    const graph::ImportedImage acc = graph.image(targets.accumulation);
    const std::array<VkImageView, 3> views = {acc.view, graph.image(targets.albedo).view,
                                              graph.image(targets.normal).view};
    const VkDescriptorSet output_set = output_sets_[frame.frame_index];
    if (output_views_[frame.frame_index] != views) {
        for (uint32_t i = 0; i < 3; ++i) rhi::write_storage_image(*ctx_, output_set, i, views[i]);
        output_views_[frame.frame_index] = views;
    }
    const VkExtent2D extent = acc.extent;
    const float aspect = float(extent.width) / float(extent.height);
    const float tan_half = std::tan(glm::radians(camera.vertical_fov_degrees) * 0.5f);
    PushConstants pc{};
    pc.camera_position = glm::vec4(camera.position, 0.0f);
    pc.camera_forward = glm::vec4(camera.forward(), 0.0f);
    pc.camera_right = glm::vec4(camera.right() * tan_half * aspect, 0.0f);
    pc.camera_up = glm::vec4(camera.image_up() * tan_half, 0.0f);
    pc.sample_index = sample_index;
    pc.seed = settings.seed;
    pc.max_bounces = settings.max_bounces;
    pc.flags = (settings.next_event_estimation ? 1u : 0u) |
               (settings.next_event_estimation && settings.light_sampling_only ? 2u : 0u);
    pc.firefly_clamp = settings.firefly_clamp;
    pc.width = extent.width;
    pc.height = extent.height;
    const std::array<VkDescriptorSet, 5> sets = {frame.global_set, frame.texture_set, frame.render_target_set,
                                                 scene_set_, output_set};
    const rhi::Pipeline& chosen = pipelines_[(header_.flags & scene::kGpuSceneHasShadowTransparent) != 0u ? 1 : 0];
    const VkPipeline pipeline = chosen.handle();
    const VkPipelineLayout layout = chosen.layout();
    const graph::Use acc_use =
        sample_index == 0 ? graph::Use::kStorageWriteCompute : graph::Use::kStorageReadWriteCompute;
    graph.add_pass("Reference View")
        .use(targets.accumulation, acc_use)
        .use(targets.albedo, acc_use)
        .use(targets.normal, acc_use)
        .execute([=](VkCommandBuffer cmd) {
            vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline);
            vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, layout, 0, uint32_t(sets.size()), sets.data(),
                                    0, nullptr);
            vkCmdPushConstants(cmd, layout, VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof(pc), &pc);
            vkCmdDispatch(cmd, (extent.width + 7) / 8, (extent.height + 7) / 8, 1);
        });
}

}  // namespace himalaya::passes

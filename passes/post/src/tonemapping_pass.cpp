#include <himalaya/passes/tonemapping_pass.h>

#include <himalaya/passes/dither_noise.h>

#include <himalaya/graph/gpu_transfer.h>
#include <himalaya/rhi/commands.h>
#include <himalaya/rhi/image.h>
#include <himalaya/shaders_post.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <optional>

namespace himalaya::passes {

namespace {

constexpr VkDeviceSize kHistogramBytes = 256 * sizeof(uint32_t);
constexpr VkDeviceSize kExposureStateBytes = 16;  // ExposureState of shaders/common/exposure.glsl

// Push constants of exposure_histogram.comp and exposure_adapt.comp.
struct HistogramPush {
    float min_log2;
    float log2_range;
};
struct AdaptPush {
    float min_log2;
    float log2_range;
    float percentile;
    float compensation_ev;
    float adapt;
    float min_exposure_log2;
    float max_exposure_log2;
};

}  // namespace

bool tonemapping_needs_shader_srgb(VkFormat target_format) {
    return !rhi::format_is_srgb(target_format);
}

bool tonemapping_target_is_8bit(VkFormat target_format) {
    switch (target_format) {
        case VK_FORMAT_R8G8B8A8_UNORM:
        case VK_FORMAT_R8G8B8A8_SRGB:
        case VK_FORMAT_B8G8R8A8_UNORM:
        case VK_FORMAT_B8G8R8A8_SRGB:
        case VK_FORMAT_A8B8G8R8_UNORM_PACK32:
        case VK_FORMAT_A8B8G8R8_SRGB_PACK32:
            return true;
        default:
            return false;
    }
}

namespace {

// Pixels per invocation of the compute path: kDefaultComputeRows, or HIMALAYA_TONEMAP_ROWS (1, 2, 4
// or 8) for benchmarks.
constexpr uint32_t kDefaultComputeRows = 2;

Result<uint32_t> compute_rows_from_env() {
    const char* env = std::getenv("HIMALAYA_TONEMAP_ROWS");
    if (env == nullptr || *env == '\0') return kDefaultComputeRows;
    const std::string value = env;
    for (const char* allowed : {"1", "2", "4", "8"}) {
        if (value == allowed) return uint32_t(std::stoul(value));
    }
    return make_error(ErrorCode::kInvalidArgument, "HIMALAYA_TONEMAP_ROWS must be 1, 2, 4 or 8, not '" + value + "'");
}

bool storage_capable(const rhi::Context& ctx, VkFormat format) {
    VkFormatProperties props;
    vkGetPhysicalDeviceFormatProperties(ctx.physical_device(), format, &props);
    return (props.optimalTilingFeatures & VK_FORMAT_FEATURE_STORAGE_IMAGE_BIT) != 0;
}

// The compute shader writing `format`, or null for formats the compute path does not write.
const char* compute_shader_for(VkFormat format) {
    switch (format) {
        case VK_FORMAT_R8G8B8A8_UNORM:
            return "tonemapping.comp";
        case VK_FORMAT_R16G16B16A16_UNORM:
            return "tonemapping_rgba16.comp";
        case VK_FORMAT_R16G16B16A16_SFLOAT:
            return "tonemapping_rgba16f.comp";
        default:
            return nullptr;
    }
}

}  // namespace

OffscreenTonemapTarget preferred_offscreen_target(const rhi::Context& ctx) {
    return preferred_offscreen_target(ctx, OutputTransform::kSrgb);
}

OffscreenTonemapTarget preferred_offscreen_target(const rhi::Context& ctx, OutputTransform output) {
    const VkFormat compute = output == OutputTransform::kPq      ? VK_FORMAT_R16G16B16A16_UNORM
                             : output == OutputTransform::kScRgb ? VK_FORMAT_R16G16B16A16_SFLOAT
                                                                 : VK_FORMAT_R8G8B8A8_UNORM;
    if (storage_capable(ctx, compute)) return {TonemapPath::kCompute, compute};
    return {TonemapPath::kGraphics, output == OutputTransform::kSrgb ? VK_FORMAT_R8G8B8A8_SRGB : compute};
}

Result<std::unique_ptr<TonemappingPass>> TonemappingPass::create(rhi::Context& ctx, graph::FrameResources& resources,
                                                                 VkFormat target_format, TonemapPath path,
                                                                 const TonemapSettings& settings) {
    HIMALAYA_TRY(validate(settings));
    std::unique_ptr<TonemappingPass> pass(new TonemappingPass());
    pass->settings_ = settings;
    pass->ctx_ = &ctx;
    pass->resources_ = &resources;
    pass->path_ = path;
    if (path == TonemapPath::kCompute) {
        auto rows = compute_rows_from_env();
        if (!rows) return rows.error();
        pass->compute_rows_ = *rows;
        if (!compute_shader_for(target_format) || !storage_capable(ctx, target_format)) {
            return make_error(ErrorCode::kUnsupported,
                              "the compute tonemapping path needs an R8G8B8A8_UNORM, R16G16B16A16_UNORM or "
                              "R16G16B16A16_SFLOAT storage target");
        }
    } else {
        // Own sets for the plain path (record(cmd, ...)), made here so that record() never submits.
        auto direct = graph::FrameResources::create(ctx);
        if (!direct) return direct.error();
        pass->direct_ = std::move(*direct);
    }
    HIMALAYA_TRY(pass->create_auto_exposure());
    // Set 3: the storage target (compute) and the exposure state (both paths).
    const VkShaderStageFlags stage =
        path == TonemapPath::kCompute ? VK_SHADER_STAGE_COMPUTE_BIT : VK_SHADER_STAGE_FRAGMENT_BIT;
    std::vector<VkDescriptorSetLayoutBinding> bindings;
    if (path == TonemapPath::kCompute) bindings.push_back({0, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, 1, stage, nullptr});
    bindings.push_back({1, VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, 1, stage, nullptr});
    bindings.push_back({2, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, 1, stage, nullptr});
    bindings.push_back({3, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, 1, stage, nullptr});
    auto layout = rhi::DescriptorSetLayout::create(ctx, bindings, "Tonemapping Set 3");
    if (!layout) return layout.error();
    pass->target_layout_ = std::move(*layout);
    const rhi::DescriptorSetLayout* layouts[] = {&pass->target_layout_};
    auto pool = rhi::DescriptorPool::create(ctx, layouts, ctx.frames_in_flight());
    if (!pool) return pool.error();
    pass->target_pool_ = std::move(*pool);
    auto sampler = rhi::Sampler::create(ctx, VK_FILTER_LINEAR, VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE);
    if (!sampler) return sampler.error();
    pass->lut_sampler_ = std::move(*sampler);
    base::HostImage noise(kDitherNoiseSize, kDitherNoiseSize, 4);
    const std::span<const uint8_t> noise_bytes = dither_noise_rgba8();
    for (size_t i = 0; i < noise_bytes.size(); ++i) noise.pixels[i] = float(noise_bytes[i]) / 255.0f;
    auto noise_image = graph::upload_image(ctx, noise, VK_FORMAT_R8G8B8A8_UNORM, VK_IMAGE_USAGE_SAMPLED_BIT,
                                           pass->noise_state_, "dither noise", graph::Use::kSampledAllShaders);
    if (!noise_image) return noise_image.error();
    pass->noise_image_ = std::move(*noise_image);
    for (uint32_t slot = 0; slot < ctx.frames_in_flight(); ++slot) {
        auto set = pass->target_pool_.allocate(pass->target_layout_);
        if (!set) return set.error();
        pass->target_sets_[slot] = *set;
        rhi::write_uniform_buffer(ctx, *set, 1, pass->exposure_.handle(), 0, kExposureStateBytes);
        rhi::write_combined_image(ctx, *set, 3, pass->noise_image_.view(), resources.nearest_sampler(),
                                  VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL);
    }
    HIMALAYA_TRY(pass->upload_lut(settings.lut));
    auto pipeline = pass->build(target_format, settings);
    if (!pipeline) return pipeline.error();
    pass->pipelines_[pipeline_index(settings)] = std::move(*pipeline);
    pass->format_ = target_format;
    return pass;
}

Status TonemappingPass::upload_lut(std::shared_ptr<const DisplayLut> lut) {
    const DisplayLut placeholder = lut ? DisplayLut{} : make_shaper_display_lut(2);
    const DisplayLut& source = lut ? *lut : placeholder;
    const uint32_t n = source.size;
    base::HostImage slices(n, n * n, 4, 1.0f);  // n slices (blue) of n rows (green) of n texels (red)
    for (size_t i = 0; i < size_t(n) * n * n; ++i) {
        for (int c = 0; c < 3; ++c) slices.pixels[i * 4 + c] = source.rgb[i * 3 + c];
    }
    graph::ResourceState state;
    auto image = graph::upload_image(*ctx_, slices, VK_FORMAT_R16G16B16A16_SFLOAT, VK_IMAGE_USAGE_SAMPLED_BIT, state,
                                     "display LUT", graph::Use::kSampledAllShaders, n);
    if (!image) return image.error();
    lut_image_ = std::move(*image);  // the old one is destroyed once the GPU is done with it
    lut_state_ = state;
    lut_ = std::move(lut);
    return {};
}

void TonemappingPass::bind_lut(uint32_t slot) const {
    if (lut_views_[slot] == lut_image_.view()) return;
    rhi::write_combined_image(*ctx_, target_sets_[slot], 2, lut_image_.view(), lut_sampler_.handle(),
                              VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL);
    lut_views_[slot] = lut_image_.view();
}

Status TonemappingPass::create_auto_exposure() {
    const VkBufferUsageFlags usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT;
    auto histogram =
        rhi::Buffer::create(*ctx_, {kHistogramBytes, usage, rhi::MemoryUsage::kGpuOnly, "exposure histogram"});
    if (!histogram) return histogram.error();
    histogram_ = std::move(*histogram);
    auto exposure = rhi::Buffer::create(
        *ctx_, {kExposureStateBytes, usage | VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT,
                rhi::MemoryUsage::kGpuOnly, "exposure state"});
    if (!exposure) return exposure.error();
    exposure_ = std::move(*exposure);
    const VkDescriptorSetLayoutBinding bindings[] = {
        {0, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 1, VK_SHADER_STAGE_COMPUTE_BIT, nullptr},
        {1, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 1, VK_SHADER_STAGE_COMPUTE_BIT, nullptr}};
    auto layout = rhi::DescriptorSetLayout::create(*ctx_, bindings, "Exposure buffers");
    if (!layout) return layout.error();
    exposure_layout_ = std::move(*layout);
    const rhi::DescriptorSetLayout* layouts[] = {&exposure_layout_};
    auto pool = rhi::DescriptorPool::create(*ctx_, layouts, 1);
    if (!pool) return pool.error();
    exposure_pool_ = std::move(*pool);
    auto set = exposure_pool_.allocate(exposure_layout_);
    if (!set) return set.error();
    exposure_set_ = *set;
    rhi::write_storage_buffer(*ctx_, exposure_set_, 0, histogram_.handle());
    rhi::write_storage_buffer(*ctx_, exposure_set_, 1, exposure_.handle());

    rhi::ComputePipelineDesc histogram_desc;
    histogram_desc.shader.spirv = shaders_post::find("exposure_histogram.comp");
    histogram_desc.shader.constants = {{100, resources_->layouts().texture_array_size}};
    const auto frame_layouts = resources_->layouts().handles();
    histogram_desc.set_layouts = {frame_layouts[0], frame_layouts[1], frame_layouts[2], exposure_layout_.handle()};
    histogram_desc.push_constants = {{VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof(HistogramPush)}};
    histogram_desc.name = "Exposure histogram";
    auto histogram_pipeline = rhi::Pipeline::create_compute(*ctx_, histogram_desc);
    if (!histogram_pipeline) return histogram_pipeline.error();
    histogram_pipeline_ = std::move(*histogram_pipeline);

    rhi::ComputePipelineDesc adapt_desc;
    adapt_desc.shader.spirv = shaders_post::find("exposure_adapt.comp");
    adapt_desc.set_layouts = {exposure_layout_.handle()};
    adapt_desc.push_constants = {{VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof(AdaptPush)}};
    adapt_desc.name = "Exposure adaptation";
    auto adapt_pipeline = rhi::Pipeline::create_compute(*ctx_, adapt_desc);
    if (!adapt_pipeline) return adapt_pipeline.error();
    adapt_pipeline_ = std::move(*adapt_pipeline);
    return {};
}

VkImageUsageFlags TonemappingPass::target_usage() const {
    return path_ == TonemapPath::kCompute ? VK_IMAGE_USAGE_STORAGE_BIT : VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT;
}

Result<rhi::Pipeline> TonemappingPass::build(VkFormat format, const TonemapSettings& settings) {
    ++pipeline_builds_;
    const uint32_t op_value = uint32_t(settings.op);
    const uint32_t ae_value = settings.auto_exposure.enabled ? 1u : 0u;
    const uint32_t output_value = uint32_t(settings.output);
    const uint32_t dither_value = dithers(settings, format) ? 1u : 0u;
    if (path_ == TonemapPath::kCompute) {
        rhi::ComputePipelineDesc desc;
        desc.shader.spirv = shaders_post::find(compute_shader_for(format));
        desc.shader.constants = {{1, op_value},      {2, ae_value},
                                 {3, output_value},  {4, dither_value},
                                 {5, compute_rows_}, {100, resources_->layouts().texture_array_size}};
        const auto layouts = resources_->layouts().handles();
        desc.set_layouts = {layouts[0], layouts[1], layouts[2], target_layout_.handle()};
        desc.push_constants = {{VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof(PushConstants)}};
        desc.name = "Tonemapping (compute)";
        return rhi::Pipeline::create_compute(*ctx_, desc);
    }
    rhi::GraphicsPipelineDesc desc;
    desc.vertex.spirv = shaders_post::find("fullscreen.vert");
    desc.fragment.spirv = shaders_post::find("tonemapping.frag");
    desc.fragment.constants = {{0, tonemapping_needs_shader_srgb(format) ? 1u : 0u},
                               {1, op_value},
                               {2, ae_value},
                               {3, output_value},
                               {4, dither_value},
                               {100, resources_->layouts().texture_array_size}};
    const auto layouts = resources_->layouts().handles();
    desc.set_layouts = {layouts[0], layouts[1], layouts[2], target_layout_.handle()};
    desc.push_constants = {{VK_SHADER_STAGE_FRAGMENT_BIT, 0, sizeof(PushConstants)}};
    desc.color_formats = {format};
    desc.name = "Tonemapping";
    return rhi::Pipeline::create_graphics(*ctx_, desc);
}

Status TonemappingPass::set_settings(const TonemapSettings& settings) {
    HIMALAYA_TRY(validate(settings));
    rhi::Pipeline& slot = pipelines_[pipeline_index(settings)];
    if (!slot.valid()) {
        auto pipeline = build(format_, settings);
        if (!pipeline) return pipeline.error();
        slot = std::move(*pipeline);
    }
    if (settings.lut != lut_ && settings.lut) HIMALAYA_TRY(upload_lut(settings.lut));
    if (settings.auto_exposure.enabled && !settings_.auto_exposure.enabled) exposure_initialized_ = false;
    settings_ = settings;
    return {};
}

bool TonemappingPass::dithers(const TonemapSettings& settings, VkFormat format) const {
    return settings.dither && tonemapping_target_is_8bit(format) && settings.output == OutputTransform::kSrgb;
}

TonemappingPass::PushConstants TonemappingPass::push_constants() const {
    PushConstants push;
    push.reinhard_white = settings_.reinhard_white;
    push.agx_look = uint32_t(settings_.agx_look);
    push.dither_amplitude = 1.0f / 255.0f;
    // The noise tile's offset: none for seed 0, else a hash of the seed (x | y << 8, 0..63 each).
    const uint32_t seed = settings_.dither_seed + (settings_.temporal_dither ? dither_frame_++ : 0u);
    uint32_t h = seed * 0x9e3779b9u;
    h ^= h >> 15;
    h *= 0x846ca68bu;
    h ^= h >> 16;
    push.dither_seed = seed == 0 ? 0u : (h & 63u) | (((h >> 8) & 63u) << 8);
    push.paper_white_nits = settings_.paper_white_nits;
    if (lut_) {
        push.lut_min_ev = lut_->shaper_min_ev;
        push.lut_range_ev = lut_->shaper_max_ev - lut_->shaper_min_ev;
    }
    return push;
}

Status TonemappingPass::set_target_format(VkFormat format) {
    if (format == format_) return {};
    if (path_ == TonemapPath::kCompute) {
        return make_error(ErrorCode::kUnsupported, "the compute tonemapping path keeps the format it was created with");
    }
    auto pipeline = build(format, settings_);
    if (!pipeline) return pipeline.error();
    // The old pipelines are destroyed once the GPU is done with them; the other operators' are
    // rebuilt for the new format when next selected.
    for (rhi::Pipeline& p : pipelines_) p.reset();
    pipelines_[pipeline_index(settings_)] = std::move(*pipeline);
    format_ = format;
    return {};
}

void TonemappingPass::draw(VkCommandBuffer cmd, VkPipeline pipeline, VkPipelineLayout layout, const PushConstants& push,
                           VkImageView target, VkExtent2D extent, const std::array<VkDescriptorSet, 4>& sets) {
    VkRenderingAttachmentInfo color{VK_STRUCTURE_TYPE_RENDERING_ATTACHMENT_INFO};
    color.imageView = target;
    color.imageLayout = VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL;
    color.loadOp = VK_ATTACHMENT_LOAD_OP_DONT_CARE;
    color.storeOp = VK_ATTACHMENT_STORE_OP_STORE;
    VkRenderingInfo rendering{VK_STRUCTURE_TYPE_RENDERING_INFO};
    rendering.renderArea = {{0, 0}, extent};
    rendering.layerCount = 1;
    rendering.colorAttachmentCount = 1;
    rendering.pColorAttachments = &color;
    vkCmdBeginRendering(cmd, &rendering);
    vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, pipeline);
    vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, layout, 0, 4, sets.data(), 0, nullptr);
    vkCmdPushConstants(cmd, layout, VK_SHADER_STAGE_FRAGMENT_BIT, 0, sizeof(PushConstants), &push);
    const VkViewport viewport{0.0f, 0.0f, float(extent.width), float(extent.height), 0.0f, 1.0f};
    const VkRect2D scissor{{0, 0}, extent};
    vkCmdSetViewport(cmd, 0, 1, &viewport);
    vkCmdSetScissor(cmd, 0, 1, &scissor);
    vkCmdDraw(cmd, 3, 1, 0, 0);
    vkCmdEndRendering(cmd);
}

graph::BufferId TonemappingPass::record_auto_exposure(graph::RenderGraph& graph,
                                                      const graph::FrameContext& frame) const {
    const AutoExposureSettings& ae = settings_.auto_exposure;
    const graph::BufferId histogram =
        graph.import_buffer("exposure histogram", histogram_.handle(), kHistogramBytes, histogram_state_);
    const graph::BufferId exposure =
        graph.import_buffer("exposure state", exposure_.handle(), kExposureStateBytes, exposure_state_);
    if (!exposure_initialized_) {
        // Empty histogram, state not valid: the first adaptation is instant.
        const VkBuffer h = histogram_.handle();
        const VkBuffer e = exposure_.handle();
        graph.add_pass("Exposure reset")
            .use(histogram, graph::Use::kTransferDst)
            .use(exposure, graph::Use::kTransferDst)
            .execute([h, e](VkCommandBuffer cmd) {
                vkCmdFillBuffer(cmd, h, 0, VK_WHOLE_SIZE, 0);
                vkCmdFillBuffer(cmd, e, 0, VK_WHOLE_SIZE, 0);
            });
        exposure_initialized_ = true;
    }
    const float range = ae.max_log2 - ae.min_log2;
    const HistogramPush hpush{ae.min_log2, range};
    const std::array<VkDescriptorSet, 4> hsets = {frame.global_set, frame.texture_set, frame.render_target_set,
                                                  exposure_set_};
    const VkPipeline hpipe = histogram_pipeline_.handle();
    const VkPipelineLayout hlayout = histogram_pipeline_.layout();
    const VkExtent2D extent = graph.image(frame.hdr_color).extent;
    graph.add_pass("Exposure histogram")
        .use(frame.hdr_color, graph::Use::kSampledCompute)
        .use(histogram, graph::Use::kStorageReadWriteCompute)
        .execute([=](VkCommandBuffer cmd) {
            vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, hpipe);
            vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, hlayout, 0, 4, hsets.data(), 0, nullptr);
            vkCmdPushConstants(cmd, hlayout, VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof(hpush), &hpush);
            vkCmdDispatch(cmd, (extent.width + 15) / 16, (extent.height + 15) / 16, 1);
        });
    const float seconds = ae.frame_seconds > 0.0f ? ae.frame_seconds : 1.0f / 60.0f;
    const float adapt = ae.adaptation_rate > 0.0f ? 1.0f - std::exp(-ae.adaptation_rate * seconds) : 1.0f;
    const AdaptPush apush{ae.min_log2,        range, ae.percentile_key ? ae.percentile : -1.0f,
                          ae.compensation_ev, adapt, ae.min_exposure_ev,
                          ae.max_exposure_ev};
    const VkPipeline apipe = adapt_pipeline_.handle();
    const VkPipelineLayout alayout = adapt_pipeline_.layout();
    const VkDescriptorSet aset = exposure_set_;
    graph.add_pass("Exposure adaptation")
        .use(histogram, graph::Use::kStorageReadWriteCompute)
        .use(exposure, graph::Use::kStorageReadWriteCompute)
        .execute([=](VkCommandBuffer cmd) {
            vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, apipe);
            vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, alayout, 0, 1, &aset, 0, nullptr);
            vkCmdPushConstants(cmd, alayout, VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof(apush), &apush);
            vkCmdDispatch(cmd, 1, 1, 1);
        });
    return exposure;
}

void TonemappingPass::record(graph::RenderGraph& graph, const graph::FrameContext& frame) const {
    resources_->set_render_target(frame.frame_index, graph::kRtHdrColor, graph.image(frame.hdr_color).view);
    std::optional<graph::BufferId> exposure;
    if (settings_.auto_exposure.enabled) exposure = record_auto_exposure(graph, frame);
    const graph::ImportedImage target = graph.image(frame.target);
    const VkDescriptorSet set3 = target_sets_[frame.frame_index];
    bind_lut(frame.frame_index);
    std::optional<graph::ImageId> lut;
    if (settings_.op == TonemapOperator::kLut) {
        lut = graph.import_image("display LUT",
                                 {lut_image_.handle(), lut_image_.view(), lut_image_.format(), lut_image_.extent()},
                                 lut_state_);
    }
    std::optional<graph::ImageId> noise;
    if (dithers(settings_, format_)) {
        noise = graph.import_image(
            "dither noise", {noise_image_.handle(), noise_image_.view(), noise_image_.format(), noise_image_.extent()},
            noise_state_);
    }
    const std::array<VkDescriptorSet, 4> sets = {frame.global_set, frame.texture_set, frame.render_target_set, set3};
    const VkPipeline pipeline = current().handle();
    const VkPipelineLayout layout = current().layout();
    const PushConstants push = push_constants();
    if (path_ == TonemapPath::kCompute) {
        if (target_views_[frame.frame_index] != target.view) {
            rhi::write_storage_image(*ctx_, set3, 0, target.view);
            target_views_[frame.frame_index] = target.view;
        }
        const VkExtent2D extent = target.extent;
        const uint32_t rows = 8 * compute_rows_;  // pixel rows per workgroup (tonemap_compute.glsl)
        graph::PassBuilder pass = graph.add_pass("Tonemapping");
        pass.use(frame.hdr_color, graph::Use::kSampledCompute).use(frame.target, graph::Use::kStorageWriteCompute);
        if (exposure) pass.use(*exposure, graph::Use::kUniformRead);
        if (lut) pass.use(*lut, graph::Use::kSampledCompute);
        if (noise) pass.use(*noise, graph::Use::kSampledCompute);
        pass.execute([=](VkCommandBuffer cmd) {
            vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline);
            vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, layout, 0, 4, sets.data(), 0, nullptr);
            vkCmdPushConstants(cmd, layout, VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof(PushConstants), &push);
            vkCmdDispatch(cmd, (extent.width + 15) / 16, (extent.height + rows - 1) / rows, 1);
        });
        return;
    }
    graph::PassBuilder pass = graph.add_pass("Tonemapping");
    pass.use(frame.hdr_color, graph::Use::kSampledFragment).use(frame.target, graph::Use::kColorAttachmentWrite);
    if (exposure) pass.use(*exposure, graph::Use::kUniformRead);
    if (lut) pass.use(*lut, graph::Use::kSampledFragment);
    if (noise) pass.use(*noise, graph::Use::kSampledFragment);
    pass.execute([=](VkCommandBuffer cmd) { draw(cmd, pipeline, layout, push, target.view, target.extent, sets); });
}

Result<TonemappingPass::AutoExposureReading> TonemappingPass::read_auto_exposure() const {
    auto staging = rhi::Buffer::create(*ctx_, {kExposureStateBytes, VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                                               rhi::MemoryUsage::kGpuToCpu, "exposure readback"});
    if (!staging) return staging.error();
    graph::ResourceState staging_state;
    graph::RenderGraph graph(ctx_);
    const graph::BufferId src =
        graph.import_buffer("exposure state", exposure_.handle(), kExposureStateBytes, exposure_state_);
    const graph::BufferId dst = graph.import_buffer("readback", staging->handle(), kExposureStateBytes, staging_state);
    const VkBuffer from = exposure_.handle();
    const VkBuffer to = staging->handle();
    const bool initialized = exposure_initialized_;
    graph.add_pass("Exposure readback")
        .use(src, graph::Use::kTransferSrc)
        .use(dst, graph::Use::kTransferDst)
        .execute([=](VkCommandBuffer cmd) {
            if (!initialized) {
                vkCmdFillBuffer(cmd, to, 0, VK_WHOLE_SIZE, 0);
                return;
            }
            const VkBufferCopy region{0, 0, kExposureStateBytes};
            vkCmdCopyBuffer(cmd, from, to, 1, &region);
        });
    graph.add_pass("host").use(dst, graph::Use::kHostRead).execute([](VkCommandBuffer) {});
    HIMALAYA_TRY(graph.compile());
    HIMALAYA_TRY(rhi::one_time_submit(*ctx_, [&](VkCommandBuffer cmd) { graph.execute(cmd); }));
    HIMALAYA_TRY(staging->invalidate());
    struct {
        float exposure;
        float key;
        uint32_t counted;
        uint32_t valid;
    } raw;
    std::memcpy(&raw, staging->mapped(), sizeof(raw));
    return AutoExposureReading{raw.exposure, raw.key, raw.counted, raw.valid != 0};
}

Status TonemappingPass::record(VkCommandBuffer cmd, VkImageView source, VkImageView target, VkExtent2D extent,
                               const DirectParams& params) {
    if (path_ == TonemapPath::kCompute) {
        return make_error(ErrorCode::kUnsupported,
                          "direct recording uses the graphics path; create the pass with kGraphics");
    }
    if (params.frame_index >= ctx_->frames_in_flight()) {
        return make_error(ErrorCode::kInvalidArgument,
                          "frame_index " + std::to_string(params.frame_index) + " is not a frame-in-flight slot");
    }
    if (!direct_) {
        return make_error(ErrorCode::kInvalidOperation, "the pass was created without its plain-path resources");
    }
    graph::GlobalUniforms globals;
    globals.camera_position_and_exposure.w = params.exposure;
    globals.debug_render_mode = params.debug_render_mode;
    globals.screen_size = {float(extent.width), float(extent.height), 1.0f / float(extent.width),
                           1.0f / float(extent.height)};
    direct_->update_globals(params.frame_index, globals);
    direct_->set_render_target(params.frame_index, graph::kRtHdrColor, source);
    bind_lut(params.frame_index);  // uploaded in SHADER_READ_ONLY_OPTIMAL; the host adds no barrier for it
    const auto frame_sets = direct_->sets(params.frame_index);
    const std::array<VkDescriptorSet, 4> sets = {frame_sets[0], frame_sets[1], frame_sets[2],
                                                 target_sets_[params.frame_index]};
    const VkPipeline pipeline = current().handle();
    const VkPipelineLayout layout = current().layout();
    const PushConstants push = push_constants();
    if (!settings_.auto_exposure.enabled) {
        draw(cmd, pipeline, layout, push, target, extent, sets);
        return {};
    }
    // Automatic exposure: the histogram and adaptation passes and the draw through a graph of the
    // pass's own buffers (their barriers come from it); the host's images need none (the source is
    // ready for fragment and compute reads, the target for the draw).
    graph::RenderGraph graph(ctx_);
    graph::ResourceState source_state = graph::ready_for(graph::Use::kSampledAllShaders);
    graph::FrameContext frame;
    direct_->fill(frame, params.frame_index);
    frame.hdr_color =
        graph.import_image("host source", {VK_NULL_HANDLE, source, VK_FORMAT_UNDEFINED, extent}, source_state);
    const graph::BufferId exposure = record_auto_exposure(graph, frame);
    graph.add_pass("Tonemapping")
        .use(frame.hdr_color, graph::Use::kSampledFragment)
        .use(exposure, graph::Use::kUniformRead)
        .execute([=](VkCommandBuffer c) { draw(c, pipeline, layout, push, target, extent, sets); });
    HIMALAYA_TRY(graph.compile());
    graph.execute(cmd);
    return {};
}

}  // namespace himalaya::passes

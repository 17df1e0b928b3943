#include <himalaya/denoise/gpu/gpu_atrous.h>

#include <himalaya/shaders_denoise_gpu.h>

#include "caller_images.h"
#include "unet_conv_kernel.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace himalaya::denoise {

namespace {

constexpr uint32_t kTileW = 16;  // workgroup of the atrous_*.comp shaders
constexpr uint32_t kTileH = 8;
constexpr uint32_t kBin = 16;  // OIDN autoexposure bin size (unet_exposure_bins.comp)
constexpr uint32_t kStateHeader = 4;
constexpr uint32_t kMaxIterations = 12;      // as the CPU backend
constexpr uint32_t kMaxNormalPowerLog2 = 8;  // as the CPU backend
constexpr VkDeviceSize kRadianceTexel = 16;  // vec4(r, g, b, variance)
constexpr VkDeviceSize kGuidesTexel = 32;    // (albedo, 0), (normal, valid)
constexpr VkDeviceSize kWeightsTexel = 32;   // 8 guide weights of the 3x3 neighbours

// shaders/common/atrous.glsl's bindings and push-constant bits.
enum Binding : uint32_t { kOutput, kDst, kState, kSrc, kAlbedo, kNormal, kColor, kGuides, kWeights, kBufferBindings };
constexpr InputImageBindings kImageBindings{9, 10, 11};  // ATROUS_BINDING_*_IMAGE
constexpr uint32_t kFlagAlbedo = 1, kFlagNormal = 2, kFlagHdr = 4, kFlagSrgb = 8;

// Push constants (std430: 4-byte members in order).
struct AtrousPush {
    uint32_t width, height, color_pixel, color_row, albedo_pixel, albedo_row, normal_pixel, normal_row;
    uint32_t out_pixel, out_row, formats, flags, step;
    float inv_sigma_albedo2, sigma_luminance, firefly_factor;
};
// unet_exposure_bins.comp / unet_exposure.comp.
struct BinsPush {
    uint32_t color_pixel, color_row, width, height, bins_x, bins_y, formats;
};
struct ExposurePush {
    uint32_t bins, use_given;
    float given_scale;
};

uint32_t div_up(uint32_t a, uint32_t b) {
    return (a + b - 1) / b;
}

// The normal weight's power (log2) with clean or noisy guides, as the CPU backend's job.
uint32_t normal_power_log2(const AtrousSettings& settings, bool clean_aux) {
    const uint32_t power = std::min(settings.normal_power_log2, kMaxNormalPowerLog2);
    if (clean_aux) return power;
    return power >= 2 ? power - 2 : 0;
}

}  // namespace

GpuAtrous::~GpuAtrous() = default;

Result<std::unique_ptr<GpuAtrous>> GpuAtrous::create(rhi::Context& ctx, const AtrousSettings& settings) {
    std::unique_ptr<GpuAtrous> atrous(new GpuAtrous());
    atrous->ctx_ = &ctx;
    atrous->settings_ = settings;
    atrous->settings_.iterations = std::min(settings.iterations, kMaxIterations);
    auto set_layout = make_caller_set_layout(ctx, kBufferBindings, kImageBindings, "gpu atrous");
    if (!set_layout) return set_layout.error();
    atrous->set_layout_ = std::move(*set_layout);
    atrous->spares_ = std::make_unique<InputImageSpares>();
    HIMALAYA_TRY(atrous->spares_->create(ctx, "gpu atrous spare input"));
    const std::pair<rhi::Pipeline*, const char*> atrous_shaders[] = {{&atrous->load_, "atrous_load.comp"},
                                                                     {&atrous->load_img_, "atrous_load_img.comp"},
                                                                     {&atrous->demodulate_, "atrous_demodulate.comp"},
                                                                     {&atrous->fireflies_, "atrous_fireflies.comp"},
                                                                     {&atrous->output_, "atrous_output.comp"}};
    for (const auto& [pipeline, shader] : atrous_shaders) {
        auto made = make_unet_pipeline(ctx, shader, atrous->set_layout_, sizeof(AtrousPush));
        if (!made) return made.error();
        *pipeline = std::move(*made);
    }
    for (uint32_t noisy = 0; noisy < 2; ++noisy) {
        const uint32_t power = normal_power_log2(atrous->settings_, noisy == 0);
        const std::pair<rhi::Pipeline*, const char*> variants[] = {
            {&atrous->variance_[noisy], "atrous_variance.comp"},
            {&atrous->pass_[noisy], "atrous_pass.comp"},
            {&atrous->final_pass_[noisy], "atrous_pass_final.comp"}};
        for (const auto& [pipeline, shader] : variants) {
            auto made = make_unet_pipeline(ctx, shader, atrous->set_layout_, sizeof(AtrousPush), {{0, power}});
            if (!made) return made.error();
            *pipeline = std::move(*made);
        }
    }
    auto bins = make_unet_pipeline(ctx, "unet_exposure_bins.comp", atrous->set_layout_, sizeof(BinsPush));
    if (!bins) return bins.error();
    atrous->exposure_bins_ = std::move(*bins);
    auto exposure = make_unet_pipeline(ctx, "unet_exposure.comp", atrous->set_layout_, sizeof(ExposurePush));
    if (!exposure) return exposure.error();
    atrous->exposure_ = std::move(*exposure);
    return atrous;
}

uint64_t GpuAtrous::scratch_bytes() const {
    uint64_t bytes = 0;
    for (const rhi::Buffer* b : {&radiance_[0], &radiance_[1], &guides_, &weights_, &state_})
        bytes += b->valid() ? b->size() : 0;
    return bytes;
}

size_t GpuAtrous::dispatch_count(bool autoexposure) const {
    // The output step is folded into the last à-trous pass (a dispatch of its own without passes).
    return 4 + (autoexposure ? 1 : 0) + (settings_.suppress_fireflies ? 1 : 0) + std::max(settings_.iterations, 1u);
}

Status GpuAtrous::ensure_size(uint32_t width, uint32_t height, uint32_t bins) {
    if (width == width_ && height == height_ && bins <= bins_ && guides_.valid()) return {};
    const VkDeviceSize pixels = VkDeviceSize(width) * height;
    VkPhysicalDeviceProperties props;
    vkGetPhysicalDeviceProperties(ctx_->physical_device(), &props);
    if (pixels * kGuidesTexel > props.limits.maxStorageBufferRange) {
        return make_error(ErrorCode::kUnsupported,
                          "gpu atrous: the guides of a " + std::to_string(width) + "x" + std::to_string(height) +
                              " image need " + std::to_string((pixels * kGuidesTexel) >> 20) +
                              " MiB, above the device's maxStorageBufferRange (" +
                              std::to_string(props.limits.maxStorageBufferRange >> 20) + " MiB)");
    }
    for (uint32_t i = 0; i < 2; ++i) {
        auto buffer = rhi::Buffer::create(*ctx_, {pixels * kRadianceTexel, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT,
                                                  rhi::MemoryUsage::kGpuOnly, "gpu atrous radiance"});
        if (!buffer) return buffer.error();
        radiance_[i] = std::move(*buffer);  // the old one through deferred destruction
        radiance_states_[i] = {};
    }
    auto guides = rhi::Buffer::create(*ctx_, {pixels * kGuidesTexel, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT,
                                              rhi::MemoryUsage::kGpuOnly, "gpu atrous guides"});
    if (!guides) return guides.error();
    auto weights = rhi::Buffer::create(*ctx_, {pixels * kWeightsTexel, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT,
                                               rhi::MemoryUsage::kGpuOnly, "gpu atrous weights"});
    if (!weights) return weights.error();
    auto state = rhi::Buffer::create(
        *ctx_, {(kStateHeader + std::max(bins, 1u)) * sizeof(float), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT,
                rhi::MemoryUsage::kGpuOnly, "gpu atrous state"});
    if (!state) return state.error();
    guides_ = std::move(*guides);
    guides_state_ = {};
    weights_ = std::move(*weights);
    weights_state_ = {};
    state_ = std::move(*state);
    state_state_ = {};
    width_ = width;
    height_ = height;
    bins_ = std::max(bins, 1u);
    return {};
}

Status GpuAtrous::add_passes(graph::RenderGraph& graph, const GpuAtrousRequest& caller_request) {
    auto resolved = resolve_graph_images(graph, caller_request, "gpu atrous");
    if (!resolved) return resolved.error();
    const GpuAtrousRequest& request = *resolved;
    HIMALAYA_TRY(check_caller_images(*ctx_, request, "gpu atrous"));
    if (request.hdr && request.srgb)
        return make_error(ErrorCode::kInvalidArgument, "gpu atrous: hdr and srgb cannot both be set");
    if (!std::isnan(request.input_scale) && !(std::isfinite(request.input_scale) && request.input_scale > 0.0f))
        return make_error(ErrorCode::kInvalidArgument, "gpu atrous: input_scale must be NaN (automatic) or > 0");
    const bool has_albedo = request.albedo.present();
    const bool has_normal = request.normal.present();
    if (has_normal && !has_albedo)
        return make_error(ErrorCode::kInvalidArgument, "gpu atrous: normal requires albedo (as on the CPU)");
    const bool images = has_image_inputs(request);

    const bool autoexposure = request.hdr && std::isnan(request.input_scale);
    const uint32_t bins_x = div_up(request.width, kBin);
    const uint32_t bins_y = div_up(request.height, kBin);
    HIMALAYA_TRY(ensure_size(request.width, request.height, bins_x * bins_y));

    // Two sets, so a pass reads radiance buffer `cur` (binding kSrc) and writes the other (kDst)
    // with sets[cur]. Absent guides are bound to the colour buffer (never read then).
    const rhi::DescriptorSetLayout* layouts[] = {&set_layout_};
    auto pool = rhi::DescriptorPool::create(*ctx_, layouts, 2);
    if (!pool) return pool.error();
    pool_ = std::move(*pool);  // the previous sets may still be in use: deferred destruction
    VkDescriptorSet sets[2];
    for (uint32_t k = 0; k < 2; ++k) {
        auto set = pool_.allocate(set_layout_);
        if (!set) return set.error();
        sets[k] = *set;
        rhi::write_storage_buffer(*ctx_, sets[k], kOutput, request.output.buffer);
        rhi::write_storage_buffer(*ctx_, sets[k], kDst, radiance_[1 - k].handle());
        rhi::write_storage_buffer(*ctx_, sets[k], kState, state_.handle());
        rhi::write_storage_buffer(*ctx_, sets[k], kSrc, radiance_[k].handle());
        write_caller_inputs(*ctx_, sets[k], request, {kColor, kAlbedo, kNormal}, kImageBindings, *spares_);
        rhi::write_storage_buffer(*ctx_, sets[k], kGuides, guides_.handle());
        rhi::write_storage_buffer(*ctx_, sets[k], kWeights, weights_.handle());
    }

    const graph::BufferId radiance[2] = {
        graph.import_buffer("gpu atrous radiance 0", radiance_[0].handle(), radiance_[0].size(), radiance_states_[0]),
        graph.import_buffer("gpu atrous radiance 1", radiance_[1].handle(), radiance_[1].size(), radiance_states_[1])};
    const graph::BufferId guides =
        graph.import_buffer("gpu atrous guides", guides_.handle(), guides_.size(), guides_state_);
    const graph::BufferId weights =
        graph.import_buffer("gpu atrous weights", weights_.handle(), weights_.size(), weights_state_);
    const graph::BufferId state = graph.import_buffer("gpu atrous state", state_.handle(), state_.size(), state_state_);
    const ImportedImages ids = import_images(graph, request, "gpu atrous");
    const uint32_t w = request.width;

    // The CPU backend's job parameters (the normal power: the pipelines' specialization).
    float sigma_albedo = std::max(settings_.sigma_albedo, 1e-4f);
    if (!request.clean_aux) sigma_albedo *= 2.5f;
    const uint32_t noisy = request.clean_aux ? 0 : 1;
    AtrousPush push{};
    push.width = request.width;
    push.height = request.height;
    push.color_pixel = request.color.pixel_index(0, 0, w);
    push.color_row = request.color.row_stride(w);
    push.albedo_pixel = has_albedo ? request.albedo.pixel_index(0, 0, w) : 0u;
    push.albedo_row = has_albedo ? request.albedo.row_stride(w) : 0u;
    push.normal_pixel = has_normal ? request.normal.pixel_index(0, 0, w) : 0u;
    push.normal_row = has_normal ? request.normal.row_stride(w) : 0u;
    push.out_pixel = request.output.pixel_index(0, 0, w);
    push.out_row = request.output.row_stride(w);
    push.formats = caller_formats(request);
    push.flags = (has_albedo ? kFlagAlbedo : 0u) | (has_normal ? kFlagNormal : 0u) | (request.hdr ? kFlagHdr : 0u) |
                 (request.srgb ? kFlagSrgb : 0u);
    push.inv_sigma_albedo2 = 1.0f / (sigma_albedo * sigma_albedo);
    push.sigma_luminance = settings_.sigma_luminance;
    push.firefly_factor = settings_.firefly_factor;

    auto bind = [](VkCommandBuffer cmd, const rhi::Pipeline& pipeline, VkDescriptorSet set, const void* data,
                   uint32_t bytes) {
        vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline.handle());
        vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline.layout(), 0, 1, &set, 0, nullptr);
        vkCmdPushConstants(cmd, pipeline.layout(), VK_SHADER_STAGE_COMPUTE_BIT, 0, bytes, data);
    };
    // A per-pixel pass of an atrous shader with sets[set_index]; `row_step` > 0: atrous_pass.comp's
    // rows strided by the step (bands of 8 step rows, `step` workgroup rows each).
    auto image_pass = [&](graph::PassBuilder pass, const rhi::Pipeline& pipeline, uint32_t set_index,
                          const AtrousPush& p, uint32_t row_step = 0) {
        // Strided: full bands of row_step workgroup rows, then one per phase that has a row left.
        const uint32_t band = kTileH * row_step;
        const uint32_t rows =
            row_step > 0 ? p.height / band * row_step + std::min(row_step, p.height % band) : div_up(p.height, kTileH);
        pass.execute([bind, &pipeline, set = sets[set_index], p, rows](VkCommandBuffer cmd) {
            bind(cmd, pipeline, set, &p, sizeof(p));
            vkCmdDispatch(cmd, div_up(p.width, kTileW), rows, 1);
        });
    };

    // 1. Load and sanitize into radiance 0 and the guides.
    uint32_t cur = 0;  // the radiance buffer holding the current image
    {
        graph::PassBuilder pass = graph.add_pass("gpu atrous load");
        ids.use_inputs(pass);
        pass.use(radiance[cur], graph::Use::kStorageWriteCompute).use(guides, graph::Use::kStorageWriteCompute);
        image_pass(pass, images ? load_img_ : load_, 1 - cur, push);
    }
    // 2. The input scale: OIDN's autoexposure of the sanitized radiance, or the given scale.
    if (autoexposure) {
        const BinsPush bins{0, request.width, request.width, request.height, bins_x, bins_y, 0};
        graph.add_pass("gpu atrous exposure bins")
            .use(radiance[cur], graph::Use::kStorageReadCompute)
            .use(state, graph::Use::kStorageWriteCompute)
            .execute([this, bind, set = sets[cur], bins](VkCommandBuffer cmd) {
                bind(cmd, exposure_bins_, set, &bins, sizeof(bins));
                vkCmdDispatch(cmd, bins.bins_x, bins.bins_y, 1);
            });
    }
    const ExposurePush exposure{bins_x * bins_y, autoexposure ? 0u : 1u,
                                std::isnan(request.input_scale) ? 1.0f : request.input_scale};
    graph.add_pass("gpu atrous exposure")
        .use(state, autoexposure ? graph::Use::kStorageReadWriteCompute : graph::Use::kStorageWriteCompute)
        .execute([this, bind, set = sets[cur], exposure](VkCommandBuffer cmd) {
            bind(cmd, exposure_, set, &exposure, sizeof(exposure));
            vkCmdDispatch(cmd, 1, 1, 1);
        });
    // 3. Scale and demodulation, firefly suppression, variance, the à-trous passes: cur -> 1 - cur.
    auto filter_pass = [&](const char* name, const rhi::Pipeline& pipeline, bool reads_guides, bool reads_state,
                           std::optional<graph::Use> weights_use, uint32_t step) {
        graph::PassBuilder pass = graph.add_pass(name);
        pass.use(radiance[cur], graph::Use::kStorageReadCompute)
            .use(radiance[1 - cur], graph::Use::kStorageWriteCompute);
        if (reads_guides) pass.use(guides, graph::Use::kStorageReadCompute);
        if (reads_state) pass.use(state, graph::Use::kStorageReadCompute);
        if (weights_use) pass.use(weights, *weights_use);
        AtrousPush p = push;
        p.step = step;
        image_pass(pass, pipeline, cur, p, step);  // step 0: the dense passes
        cur = 1 - cur;
    };
    filter_pass("gpu atrous demodulate", demodulate_, true, true, std::nullopt, 0);
    if (settings_.suppress_fireflies) filter_pass("gpu atrous fireflies", fireflies_, false, false, std::nullopt, 0);
    filter_pass("gpu atrous variance", variance_[noisy], true, false, graph::Use::kStorageWriteCompute, 0);
    const uint32_t passes = settings_.iterations;
    for (uint32_t i = 0; i + 1 < passes; ++i) {
        filter_pass("gpu atrous pass", pass_[noisy], true, false, graph::Use::kStorageReadCompute, 1u << i);
    }
    // 4. Remodulate, unscale, write the caller's image: in the last à-trous pass, or on its own.
    graph::PassBuilder pass = graph.add_pass(passes > 0 ? "gpu atrous pass + output" : "gpu atrous output");
    pass.use(radiance[cur], graph::Use::kStorageReadCompute)
        .use(guides, graph::Use::kStorageReadCompute)
        .use(state, graph::Use::kStorageReadCompute)
        .use(ids.output.buffer, graph::Use::kStorageReadWriteCompute);  // atomics: UNET_STORE_RGB
    if (passes > 0) {
        pass.use(weights, graph::Use::kStorageReadCompute);
        AtrousPush p = push;
        p.step = 1u << (passes - 1);
        image_pass(pass, final_pass_[noisy], cur, p, p.step);
    } else {
        image_pass(pass, output_, cur, push);
    }
    return {};
}

Status GpuAtrous::record(VkCommandBuffer cmd, const GpuAtrousRequest& request) {
    return record_in_own_graph(ctx_, cmd, request, [this](graph::RenderGraph& graph, const GpuAtrousRequest& req) {
        return add_passes(graph, req);
    });
}

}  // namespace himalaya::denoise

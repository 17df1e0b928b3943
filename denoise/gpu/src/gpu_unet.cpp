#include <himalaya/denoise/gpu/gpu_unet.h>

#include <himalaya/denoise/gpu/arena_plan.h>
#include <himalaya/denoise/unet/unet_tiling.h>
#include <himalaya/denoise/unet/unet_transforms.h>
#include <himalaya/graph/gpu_transfer.h>
#include <himalaya/shaders_denoise_gpu.h>

#include "caller_images.h"
#include "unet_conv_kernel.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <span>
#include <string>
#include <tuple>

namespace himalaya::denoise {

// One fused convolution of the program.
struct GpuUnet::Layer {
    std::string name;
    uint32_t conv = 0;
    int src0 = 0;
    bool up0 = false;       // source 0 is read through a nearest 2x upsample
    bool subpixel = false;  // ... sub-pixel decomposed (unet_conv_kernel.h)
    int src1 = -1;          // the skip of a concatenation, or none
    int dst = -1;           // none for the last layer (it writes the caller's image)
    bool pool = false;
    bool final = false;
    uint32_t scale = 1;  // resolution of the convolution, 1/scale of the padded input
    uint32_t chunks0 = 0;
    uint32_t chunks1 = 0;
    uint32_t out_blocks = 0;
    uint32_t weights = 0;  // float offsets in the weight buffer
    uint32_t bias = 0;
};

struct GpuUnet::Tensor {
    uint32_t chunks = 0;  // 16-channel blocks
    uint32_t scale = 1;
    int first = 0;  // step that writes it (0 = input transform, k + 1 = layer k)
    int last = 0;   // last step that reads it
};

namespace {

constexpr uint32_t kChunk = 16;
constexpr uint64_t kActivationBytes = 2;  // fp16 activations
constexpr uint32_t kTileW = 16;           // unet_input.comp workgroup
constexpr uint32_t kTileH = 8;
constexpr uint32_t kBin = 16;  // OIDN autoexposure bin size
constexpr uint32_t kStateHeader = 4;

enum Binding : uint32_t { kArena, kWeights, kState, kColor, kAlbedo, kNormal, kOutput, kBufferBindings };
constexpr InputImageBindings kImageBindings{7, 8, 9};  // unet_input.comp, unet_exposure_bins.comp

// Push constants of the shaders (std430: 4-byte members in order).
struct InputPush {
    uint32_t color_pixel, color_row, albedo_pixel, albedo_row, normal_pixel, normal_row;
    uint32_t width, height, padded_width, padded_height, dst, channels, transfer, hdr;
    float norm_scale;
    uint32_t formats;  // caller_formats: GpuUnetImage::format() of each image, 3 bits each
    uint32_t tensor_x, tensor_y;
};
struct BinsPush {
    uint32_t color_pixel, color_row, width, height, bins_x, bins_y, formats;
};
struct ExposurePush {
    uint32_t bins, use_given;
    float given_scale;
};

uint32_t chunks_of(uint32_t channels) {
    return (channels + kChunk - 1) / kChunk;
}

uint32_t div_up(uint32_t a, uint32_t b) {
    return (a + b - 1) / b;
}

}  // namespace

Result<rhi::Pipeline> make_unet_pipeline(rhi::Context& ctx, const char* shader, const rhi::DescriptorSetLayout& layout,
                                         uint32_t push_bytes, std::vector<rhi::SpecConstant> constants) {
    const std::span<const uint32_t> words = shaders_denoise_gpu::find(shader);
    if (words.empty()) return make_error(ErrorCode::kInternal, std::string("gpu unet: shader ") + shader + " missing");
    rhi::ComputePipelineDesc desc;
    desc.shader.spirv = words;
    desc.shader.constants = std::move(constants);
    desc.set_layouts = {layout.handle()};
    desc.push_constants = {{VK_SHADER_STAGE_COMPUTE_BIT, 0, push_bytes}};
    desc.name = shader;
    return rhi::Pipeline::create_compute(ctx, desc);
}

GpuUnet::~GpuUnet() = default;

double GpuUnet::executed_flops(uint32_t padded_width, uint32_t padded_height) const {
    double flops = 0.0;
    for (const Layer& layer : layers_) {
        // A sub-pixel chunk stores 16 taps, of which each pixel uses the 4 of its phase.
        const double taps = double(layer.chunks0) * (layer.subpixel ? 4.0 : 9.0) + layer.chunks1 * 9.0;
        const uint32_t width = padded_width / layer.scale;
        const uint32_t height = padded_height / layer.scale;
        const double pixels = double(width) * height;
        flops += 2.0 * pixels * taps * kChunk * kChunk * layer.out_blocks;
    }
    return flops;
}

std::vector<std::string> GpuUnet::layer_names() const {
    std::vector<std::string> names;
    for (const Layer& layer : layers_) names.push_back(layer.name);
    return names;
}

std::vector<std::string> GpuUnet::variants() const {
    return conv_->variants();
}

uint64_t GpuUnetImage::bytes_needed(uint32_t width, uint32_t height) const {
    if (width == 0 || height == 0) return 0;
    const uint64_t row = row_pixels ? row_pixels : width;
    const uint64_t end = (uint64_t(first_pixel) + uint64_t(height - 1) * row + width) * texel_bytes();
    return (end + 3) / 4 * 4;
}

Status check_gpu_image(const GpuUnetImage& image, const char* who, const char* name, uint32_t width, uint32_t height,
                       uint64_t max_storage_range) {
    const std::string what = std::string(who) + ": " + name;
    if (!image.state && !image.graph_image.valid())
        return make_error(ErrorCode::kInvalidArgument, what + " has no state");
    if (image.is_image()) {
        const graph::ImportedImage& im = image.image;
        if (!im.image || !im.view) return make_error(ErrorCode::kInvalidArgument, what + " image has no image or view");
        if (im.usage && !(im.usage & VK_IMAGE_USAGE_SAMPLED_BIT))
            return make_error(ErrorCode::kInvalidArgument, what + " image has no SAMPLED usage");
        const std::span<const VkFormat> formats = sampled_input_formats();
        if (std::find(formats.begin(), formats.end(), im.format) == formats.end()) {
            return make_error(ErrorCode::kInvalidArgument,
                              what + " image has format " + std::to_string(int(im.format)) +
                                  "; sampled inputs are float or normalized colour formats (RGBA32F, RGBA16F, "
                                  "B10G11R11, RGBA8...)");
        }
        if (width > 65535 || height > 65535)
            return make_error(ErrorCode::kUnsupported, what + " image: at most 65535 pixels on a side");
        if (im.extent.width < width || im.extent.height < height) {
            return make_error(ErrorCode::kInvalidArgument, what + " image is " + std::to_string(im.extent.width) + "x" +
                                                               std::to_string(im.extent.height) + ", the request " +
                                                               std::to_string(width) + "x" + std::to_string(height));
        }
        return {};
    }
    const uint64_t need = image.bytes_needed(width, height);
    if ((image.row_pixels && image.row_pixels < width) || need > image.size) {
        return make_error(ErrorCode::kInvalidArgument,
                          what + " buffer holds " + std::to_string(image.size) + " bytes, a " + std::to_string(width) +
                              "x" + std::to_string(height) + " image needs " + std::to_string(need));
    }
    if (image.size > max_storage_range)
        return make_error(ErrorCode::kUnsupported, what + " buffer is above maxStorageBufferRange");
    return {};
}

std::span<const VkFormat> sampled_input_formats() {
    static constexpr VkFormat kFormats[] = {VK_FORMAT_R32G32B32A32_SFLOAT,
                                            VK_FORMAT_R32G32B32_SFLOAT,
                                            VK_FORMAT_R16G16B16A16_SFLOAT,
                                            VK_FORMAT_R16G16B16_SFLOAT,
                                            VK_FORMAT_R16G16B16A16_UNORM,
                                            VK_FORMAT_R16G16B16A16_SNORM,
                                            VK_FORMAT_B10G11R11_UFLOAT_PACK32,
                                            VK_FORMAT_E5B9G9R9_UFLOAT_PACK32,
                                            VK_FORMAT_A2B10G10R10_UNORM_PACK32,
                                            VK_FORMAT_A2R10G10B10_UNORM_PACK32,
                                            VK_FORMAT_R8G8B8A8_UNORM,
                                            VK_FORMAT_R8G8B8A8_SNORM,
                                            VK_FORMAT_R8G8B8A8_SRGB,
                                            VK_FORMAT_B8G8R8A8_UNORM,
                                            VK_FORMAT_B8G8R8A8_SRGB,
                                            VK_FORMAT_A8B8G8R8_UNORM_PACK32,
                                            VK_FORMAT_A8B8G8R8_SRGB_PACK32};
    return kFormats;
}

Status GpuUnet::prepare_variants(const std::vector<uint32_t>& table) {
    return conv_->prepare(table);
}

Status GpuUnet::set_layer_variants(std::vector<uint32_t> variants) {
    if (variants.size() != layers_.size()) {
        return make_error(ErrorCode::kInvalidArgument, "gpu unet: " + std::to_string(variants.size()) +
                                                           " layer variants for " + std::to_string(layers_.size()) +
                                                           " layers");
    }
    const size_t count = conv_->variants().size();
    for (const uint32_t v : variants) {
        if (v > count) {
            return make_error(ErrorCode::kInvalidArgument, "gpu unet: variant " + std::to_string(v) + " of the " +
                                                               kernel_name() + " kernel, which has " +
                                                               std::to_string(count));
        }
    }
    HIMALAYA_TRY(conv_->prepare(variants));
    layer_variants_ = std::move(variants);
    return {};
}

bool GpuUnet::subpixel() const {
    return std::any_of(layers_.begin(), layers_.end(), [](const Layer& l) { return l.subpixel; });
}

size_t GpuUnet::dispatch_count(bool autoexposure) const {
    return layers_.size() + (autoexposure ? 3 : 2);
}

Status GpuUnet::coopmat_supported(rhi::Context& ctx, bool acc16) {
    return coopmat_support(ctx, acc16);
}

const char* GpuUnet::kernel_name() const {
    return conv_->name();
}

Result<std::unique_ptr<GpuUnet>> GpuUnet::create(rhi::Context& ctx, const std::shared_ptr<const UnetNetwork>& network,
                                                 GpuUnetKernel kernel) {
    if (!network) return make_error(ErrorCode::kInvalidArgument, "gpu unet: no network");
    std::unique_ptr<GpuUnet> unet(new GpuUnet());
    unet->ctx_ = &ctx;
    unet->network_ = network;
    const UnetNetwork& net = *network;
    auto unsupported = [&](const std::string& what) {
        return make_error(ErrorCode::kUnsupported, "gpu unet: " + net.model_name() + ": " + what);
    };

    // Program: convolutions with their fused pools, upsamples and concatenations. A program
    // tensor refers to an arena tensor, possibly read through an upsample, plus a concatenated skip.
    struct Ref {
        int tensor = -1;
        bool up = false;
        int skip = -1;
    };
    std::vector<Ref> refs(net.shapes().size());
    refs[0] = {0, false, -1};
    unet->tensors_.push_back({chunks_of(net.input_channels()), 1, 0, 0});
    std::vector<uint32_t> tensor_channels = {net.input_channels()};
    const std::vector<UnetOp>& ops = net.ops();
    for (size_t i = 0; i < ops.size(); ++i) {
        const UnetOp& op = ops[i];
        const size_t out = i + 1;
        const Ref src = refs[size_t(op.src0)];
        switch (op.kind) {
            case UnetOp::Kind::kConv: {
                if (src.tensor < 0) return unsupported("a convolution reads an unpooled tensor that is also pooled");
                const UnetConv& conv = net.convs()[size_t(op.conv)];
                Layer layer;
                layer.name = conv.name;
                layer.conv = uint32_t(op.conv);
                layer.src0 = src.tensor;
                layer.up0 = src.up;
                layer.src1 = src.skip;
                layer.scale = net.shapes()[out].scale;
                layer.chunks0 = unet->tensors_[size_t(src.tensor)].chunks;
                layer.chunks1 = src.skip >= 0 ? unet->tensors_[size_t(src.skip)].chunks : 0;
                layer.out_blocks = chunks_of(conv.out_channels);
                const int step = int(unet->layers_.size()) + 1;
                unet->tensors_[size_t(src.tensor)].last = step;
                if (src.skip >= 0) unet->tensors_[size_t(src.skip)].last = step;
                const uint32_t in0 = tensor_channels[size_t(src.tensor)];
                const uint32_t in1 = src.skip >= 0 ? tensor_channels[size_t(src.skip)] : 0;
                if (conv.in_channels != in0 + in1) return unsupported(conv.name + ": input channels do not add up");
                if (i + 1 == ops.size()) {
                    if (conv.out_channels != 3) return unsupported("the last layer has no 3 outputs");
                    layer.final = true;
                } else {
                    layer.dst = int(unet->tensors_.size());
                    unet->tensors_.push_back({layer.out_blocks, layer.scale, step, step});
                    tensor_channels.push_back(conv.out_channels);
                }
                refs[out] = {layer.dst, false, -1};
                unet->layers_.push_back(std::move(layer));
                break;
            }
            case UnetOp::Kind::kPool: {
                if (unet->layers_.empty() || src.up || src.skip >= 0 || src.tensor != unet->layers_.back().dst ||
                    unet->layers_.back().pool) {
                    return unsupported("a pool that does not follow its convolution");
                }
                unet->layers_.back().pool = true;
                unet->tensors_[size_t(src.tensor)].scale = net.shapes()[out].scale;
                refs[out] = src;
                refs[size_t(op.src0)] = {};  // the unpooled values exist only inside the kernel
                break;
            }
            case UnetOp::Kind::kUpsample:
                if (src.tensor < 0 || src.up || src.skip >= 0) return unsupported("an upsample of a derived tensor");
                refs[out] = {src.tensor, true, -1};
                break;
            case UnetOp::Kind::kConcat: {
                const Ref skip = refs[size_t(op.src1)];
                if (src.tensor < 0 || src.skip >= 0 || skip.tensor < 0 || skip.up || skip.skip >= 0)
                    return unsupported("a concatenation of derived tensors");
                refs[out] = {src.tensor, src.up, skip.tensor};
                break;
            }
        }
    }
    if (unet->layers_.empty() || !unet->layers_.back().final) return unsupported("the program ends without a layer");
    auto set_layout = make_caller_set_layout(ctx, kBufferBindings, kImageBindings, "gpu unet");
    if (!set_layout) return set_layout.error();
    unet->set_layout_ = std::move(*set_layout);
    unet->spares_ = std::make_unique<InputImageSpares>();
    HIMALAYA_TRY(unet->spares_->create(ctx, "gpu unet spare input"));
    if (kernel == GpuUnetKernel::kAuto || kernel == GpuUnetKernel::kAutoAcc16) {
        const bool try_acc16 = kernel == GpuUnetKernel::kAutoAcc16;
        const char* forced = std::getenv("HIMALAYA_GPU_UNET_KERNEL");
        const std::string name = forced ? forced : "";
        kernel = GpuUnetKernel::kPortable;
        if (name == "coopmat") kernel = GpuUnetKernel::kCoopmat;
        if (name == "coopmat-acc16") kernel = GpuUnetKernel::kCoopmatAcc16;
        if (name == "emulated") kernel = GpuUnetKernel::kCoopmatEmulated;
        // The fast path where the device runs it, kept only if its output agrees with the
        // portable kernel's on this device (the check has not run on a GPU in this project's
        // tests: lavapipe has no cooperative matrices).
        if (name.empty() && coopmat_support(ctx)) {
            if (try_acc16 && coopmat_support(ctx, true)) {
                const GpuUnetKernel candidates[] = {GpuUnetKernel::kCoopmatAcc16, GpuUnetKernel::kCoopmat};
                return create_checked(ctx, network, candidates);
            }
            return create_checked(ctx, network, GpuUnetKernel::kCoopmat);
        }
    }
    const bool acc16 = kernel == GpuUnetKernel::kCoopmatAcc16 || kernel == GpuUnetKernel::kCoopmatAcc16Emulated;
    const bool emulated = kernel == GpuUnetKernel::kCoopmatEmulated || kernel == GpuUnetKernel::kCoopmatAcc16Emulated;
    if (kernel == GpuUnetKernel::kCoopmat || kernel == GpuUnetKernel::kCoopmatAcc16)
        HIMALAYA_TRY(coopmat_support(ctx, acc16));
    // Sub-pixel decomposition of every upsampled layer that stores plainly (OIDN's dec_conv*a): on
    // for the portable kernel (1.15x on the H100), off for the cooperative-matrix one, whose plain
    // path is the faster one there (6.75 vs 10.59 ms at 1080p; docs/gpu-unet.md, "Speed").
    // HIMALAYA_GPU_UNET_SUBPIXEL=0|1 decides for either (A/B benchmarks, tests; other values: the
    // default). The sub-pixel layers' pipelines are made only where a layer is decomposed.
    const char* subpixel_env = std::getenv("HIMALAYA_GPU_UNET_SUBPIXEL");
    const std::string forced_subpixel = subpixel_env ? subpixel_env : "";
    const bool subpixel = forced_subpixel == "1"   ? true
                          : forced_subpixel == "0" ? false
                                                   : kernel == GpuUnetKernel::kPortable;
    const auto decomposed = [subpixel](const Layer& l) { return subpixel && l.up0 && !l.pool && !l.final; };
    const bool any_subpixel = std::any_of(unet->layers_.begin(), unet->layers_.end(), decomposed);
    auto conv = kernel == GpuUnetKernel::kPortable
                    ? create_portable_conv_kernel(ctx, unet->set_layout_)
                    : create_coopmat_conv_kernel(ctx, unet->set_layout_, emulated, acc16, any_subpixel);
    if (!conv) return conv.error();
    unet->conv_ = std::move(*conv);
    for (Layer& layer : unet->layers_) layer.subpixel = decomposed(layer);
    unet->layer_variants_.assign(unet->layers_.size(), 0);

    // Weights, repacked once into the kernel's layout, one buffer for the whole network.
    std::vector<float> packed;
    for (Layer& layer : unet->layers_) {
        const ConvShape shape{tensor_channels[size_t(layer.src0)], layer.chunks0, layer.chunks1, layer.out_blocks,
                              layer.subpixel};
        std::tie(layer.weights, layer.bias) = unet->conv_->pack(net.convs()[layer.conv], shape, packed);
    }
    const std::tuple<rhi::Pipeline*, const char*, uint32_t> pipelines[] = {
        {&unet->input_, "unet_input.comp", uint32_t(sizeof(InputPush))},
        {&unet->input_img_, "unet_input_img.comp", uint32_t(sizeof(InputPush))},
        {&unet->exposure_bins_, "unet_exposure_bins.comp", uint32_t(sizeof(BinsPush))},
        {&unet->exposure_bins_img_, "unet_exposure_bins_img.comp", uint32_t(sizeof(BinsPush))},
        {&unet->exposure_, "unet_exposure.comp", uint32_t(sizeof(ExposurePush))}};
    for (const auto& [pipeline, shader, push_bytes] : pipelines) {
        auto made = make_unet_pipeline(ctx, shader, unet->set_layout_, push_bytes);
        if (!made) return made.error();
        *pipeline = std::move(*made);
    }

    const auto bytes = std::as_bytes(std::span<const float>(packed));
    auto weights = graph::upload_buffer(ctx, bytes, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, graph::Use::kStorageReadCompute,
                                        unet->weights_state_, "gpu unet weights");
    if (!weights) return weights.error();
    unet->weights_ = std::move(*weights);
    return unet;
}

uint64_t GpuUnet::plan_arena_bytes(uint32_t padded_width, uint32_t padded_height) const {
    std::vector<ArenaTensor> tensors;
    for (const Tensor& t : tensors_) {
        const uint64_t px = uint64_t(padded_width / t.scale) * (padded_height / t.scale);
        tensors.push_back({px * t.chunks * kChunk * kActivationBytes, t.first, t.last});
    }
    return plan_arena(tensors, 256).size;
}

Status GpuUnet::ensure_size(uint32_t padded_width, uint32_t padded_height, uint32_t bins) {
    if (padded_width == padded_width_ && padded_height == padded_height_ && bins <= bins_ && arena_.valid()) return {};
    std::vector<ArenaTensor> tensors;
    for (const Tensor& t : tensors_) {
        const uint64_t px = uint64_t(padded_width / t.scale) * (padded_height / t.scale);
        tensors.push_back({px * t.chunks * kChunk * kActivationBytes, t.first, t.last});
    }
    const ArenaPlan plan = plan_arena(tensors, 256);
    VkPhysicalDeviceProperties props;
    vkGetPhysicalDeviceProperties(ctx_->physical_device(), &props);
    if (plan.size > props.limits.maxStorageBufferRange) {
        return make_error(ErrorCode::kUnsupported,
                          "gpu unet: the activation arena of a " + std::to_string(padded_width) + "x" +
                              std::to_string(padded_height) + " run needs " + std::to_string(plan.size >> 20) +
                              " MiB, above the device's maxStorageBufferRange (" +
                              std::to_string(props.limits.maxStorageBufferRange >> 20) + " MiB)");
    }
    auto arena = rhi::Buffer::create(
        *ctx_, {plan.size, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, rhi::MemoryUsage::kGpuOnly, "gpu unet arena"});
    if (!arena) return arena.error();
    auto state =
        rhi::Buffer::create(*ctx_, {(kStateHeader + std::max(bins, 1u)) * sizeof(float),
                                    VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, rhi::MemoryUsage::kGpuOnly, "gpu unet state"});
    if (!state) return state.error();
    arena_ = std::move(*arena);
    arena_state_ = {};
    state_ = std::move(*state);
    state_state_ = {};
    tensor_offsets_.clear();
    for (const uint64_t offset : plan.offsets) tensor_offsets_.push_back(offset / sizeof(uint32_t));
    padded_width_ = padded_width;
    padded_height_ = padded_height;
    bins_ = std::max(bins, 1u);
    return {};
}

Status GpuUnet::add_passes(graph::RenderGraph& graph, const GpuUnetRequest& caller_request) {
    auto resolved = resolve_graph_images(graph, caller_request, "gpu unet");
    if (!resolved) return resolved.error();
    const GpuUnetRequest& request = *resolved;
    const uint32_t ic = network_->input_channels();
    HIMALAYA_TRY(check_caller_images(*ctx_, request, "gpu unet"));
    if (request.hdr && request.srgb)
        return make_error(ErrorCode::kInvalidArgument, "gpu unet: hdr and srgb cannot both be set");
    const bool has_albedo = request.albedo.present();
    const bool has_normal = request.normal.present();
    const uint32_t given = 3 + (has_albedo ? 3 : 0) + (has_normal ? 3 : 0);
    if (given != ic || (has_normal && !has_albedo)) {
        return make_error(ErrorCode::kInvalidArgument, "gpu unet: weights " + network_->source() + " take " +
                                                           std::to_string(ic) + " input channels but the request has " +
                                                           std::to_string(given));
    }
    VkPhysicalDeviceProperties props;
    vkGetPhysicalDeviceProperties(ctx_->physical_device(), &props);
    const uint32_t formats = caller_formats(request);
    const bool images = has_image_inputs(request);
    // Tiles when the whole image's arena is above the cap (one tile of the padded image otherwise).
    UnetTileRules rules;
    rules.overlap = network_->tile_overlap();
    rules.min_tile = request.min_tile;
    rules.max_pixels = 0;
    const uint64_t cap = request.max_arena_bytes ? request.max_arena_bytes : props.limits.maxStorageBufferRange;
    rules.fits = [this, cap](uint32_t w, uint32_t h) { return plan_arena_bytes(w, h) <= cap; };
    const UnetTilePlan tiles = plan_unet_tiles(request.width, request.height, rules);
    if (tiles.tiles.size() > 1) {
        for (const GpuUnetImage* input : {&request.color, &request.albedo, &request.normal}) {
            if (input->buffer && !input->is_image() && input->buffer == request.output.buffer)
                return make_error(ErrorCode::kInvalidArgument, "gpu unet: the output aliases an input, which " +
                                                                   std::to_string(tiles.tiles.size()) +
                                                                   " tiles would read back denoised");
        }
    }
    const uint32_t pw = tiles.tile_width;
    const uint32_t ph = tiles.tile_height;
    const bool autoexposure = request.hdr && std::isnan(request.input_scale);
    const uint32_t bins_x = div_up(request.width, kBin);
    const uint32_t bins_y = div_up(request.height, kBin);
    HIMALAYA_TRY(ensure_size(pw, ph, bins_x * bins_y));
    last_tile_count_ = tiles.tiles.size();

    // A fresh descriptor set per call: the previous one may still be in use by the GPU.
    const rhi::DescriptorSetLayout* layouts[] = {&set_layout_};
    // Two sets: the last layer's, whose output binding is the caller's image, and everyone
    // else's, whose output binding is the arena. unet_conv.comp statically writes the output
    // binding, so the caller's image must not be bound to the passes that do not declare it.
    auto pool = rhi::DescriptorPool::create(*ctx_, layouts, 2);
    if (!pool) return pool.error();
    pool_ = std::move(*pool);
    VkDescriptorSet sets[2];
    for (uint32_t k = 0; k < 2; ++k) {
        auto set_or = pool_.allocate(set_layout_);
        if (!set_or) return set_or.error();
        const VkDescriptorSet set = *set_or;
        rhi::write_storage_buffer(*ctx_, set, kArena, arena_.handle());
        rhi::write_storage_buffer(*ctx_, set, kWeights, weights_.handle());
        rhi::write_storage_buffer(*ctx_, set, kState, state_.handle());
        write_caller_inputs(*ctx_, set, request, {kColor, kAlbedo, kNormal}, kImageBindings, *spares_);
        rhi::write_storage_buffer(*ctx_, set, kOutput, k == 0 ? arena_.handle() : request.output.buffer);
        sets[k] = set;
    }

    const graph::BufferId arena = graph.import_buffer("gpu unet arena", arena_.handle(), arena_.size(), arena_state_);
    const graph::BufferId weights =
        graph.import_buffer("gpu unet weights", weights_.handle(), weights_.size(), weights_state_);
    const graph::BufferId state = graph.import_buffer("gpu unet state", state_.handle(), state_.size(), state_state_);
    const ImportedImages ids = import_images(graph, request, "gpu unet");
    const uint32_t w = request.width;
    // The transforms' dispatches (the convolutions are recorded by the kernel).
    auto bind = [set = sets[0]](VkCommandBuffer cmd, const rhi::Pipeline& pipeline, const void* push,
                                uint32_t push_bytes) {
        vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline.handle());
        vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline.layout(), 0, 1, &set, 0, nullptr);
        vkCmdPushConstants(cmd, pipeline.layout(), VK_SHADER_STAGE_COMPUTE_BIT, 0, push_bytes, push);
    };

    if (autoexposure) {
        const BinsPush push{request.color.pixel_index(0, 0, w),
                            request.color.row_stride(w),
                            request.width,
                            request.height,
                            bins_x,
                            bins_y,
                            formats};
        graph::PassBuilder pass = graph.add_pass("gpu unet exposure bins");
        ids.use_inputs(pass, true);
        pass.use(state, graph::Use::kStorageWriteCompute)
            .execute([this, bind, push, image = request.color.is_image()](VkCommandBuffer cmd) {
                bind(cmd, image ? exposure_bins_img_ : exposure_bins_, &push, sizeof(push));
                vkCmdDispatch(cmd, push.bins_x, push.bins_y, 1);
            });
    }
    ExposurePush exposure_push{bins_x * bins_y, autoexposure ? 0u : 1u,
                               std::isnan(request.input_scale) ? 1.0f : request.input_scale};
    graph.add_pass("gpu unet exposure")
        .use(state, autoexposure ? graph::Use::kStorageReadWriteCompute : graph::Use::kStorageWriteCompute)
        .execute([this, bind, exposure_push](VkCommandBuffer cmd) {
            bind(cmd, exposure_, &exposure_push, sizeof(exposure_push));
            vkCmdDispatch(cmd, 1, 1, 1);
        });

    const uint32_t transfer = request.hdr ? 0u : request.srgb ? 2u : 1u;
    for (const UnetTile& tile : tiles.tiles) {
        const uint32_t suffix_tiles = uint32_t(tiles.tiles.size());
        const std::string suffix = suffix_tiles > 1 ? " (tile " + std::to_string(&tile - tiles.tiles.data() + 1) + "/" +
                                                          std::to_string(suffix_tiles) + ")"
                                                    : std::string();
        const InputPush input_push{request.color.pixel_index(tile.in_x, tile.in_y, w),
                                   request.color.row_stride(w),
                                   has_albedo ? request.albedo.pixel_index(tile.in_x, tile.in_y, w) : 0u,
                                   has_albedo ? request.albedo.row_stride(w) : 0u,
                                   has_normal ? request.normal.pixel_index(tile.in_x, tile.in_y, w) : 0u,
                                   has_normal ? request.normal.row_stride(w) : 0u,
                                   tile.in_width,
                                   tile.in_height,
                                   pw,
                                   ph,
                                   uint32_t(tensor_offsets_[0]),
                                   ic,
                                   transfer,
                                   request.hdr ? 1u : 0u,
                                   pu_norm_scale(),
                                   formats,
                                   tile.tensor_x,
                                   tile.tensor_y};
        graph::PassBuilder input = graph.add_pass("gpu unet input" + suffix);
        ids.use_inputs(input);
        input.use(state, graph::Use::kStorageReadCompute)
            .use(arena, graph::Use::kStorageWriteCompute)
            .execute([this, bind, input_push, images](VkCommandBuffer cmd) {
                bind(cmd, images ? input_img_ : input_, &input_push, sizeof(input_push));
                vkCmdDispatch(cmd, div_up(input_push.padded_width, kTileW), div_up(input_push.padded_height, kTileH),
                              1);
            });

        for (const Layer& layer : layers_) {
            const size_t k = size_t(&layer - layers_.data());
            ConvDispatch push{};
            push.src0 = uint32_t(tensor_offsets_[size_t(layer.src0)]);
            push.src1 = layer.src1 >= 0 ? uint32_t(tensor_offsets_[size_t(layer.src1)]) : 0u;
            push.dst = layer.dst >= 0 ? uint32_t(tensor_offsets_[size_t(layer.dst)]) : 0u;
            push.weights = layer.weights;
            push.bias = layer.bias;
            push.chunks0 = layer.chunks0;
            push.chunks1 = layer.chunks1;
            push.up0 = layer.subpixel ? 2u : layer.up0 ? 1u : 0u;
            push.width = pw / layer.scale;
            push.height = ph / layer.scale;
            push.mode = layer.final ? ConvMode::kOutput : layer.pool ? ConvMode::kPool : ConvMode::kStore;
            push.out_pixel = request.output.pixel_index(tile.out_x, tile.out_y, w);
            push.out_row = request.output.row_stride(w);
            push.image_width = tile.out_width;
            push.image_height = tile.out_height;
            push.transfer = transfer;
            push.hdr = request.hdr ? 1u : 0u;
            push.rcp_norm_scale = pu_rcp_norm_scale();
            push.out_format = request.output.format();
            push.keep_x = tile.tensor_x + (tile.out_x - tile.in_x);
            push.keep_y = tile.tensor_y + (tile.out_y - tile.in_y);
            push.out_blocks = layer.out_blocks;
            graph::PassBuilder pass = graph.add_pass("gpu unet " + layer.name + suffix);
            pass.use(arena, layer.final ? graph::Use::kStorageReadCompute : graph::Use::kStorageReadWriteCompute)
                .use(weights, graph::Use::kStorageReadCompute);
            if (layer.final)
                pass.use(state, graph::Use::kStorageReadCompute)
                    .use(ids.output.buffer, graph::Use::kStorageReadWriteCompute);  // atomics: UNET_STORE_RGB
            const VkDescriptorSet set = layer.final ? sets[1] : sets[0];
            const uint32_t variant = layer_variants_[k];
            const rhi::GpuTimer* timer = &tile == tiles.tiles.data() ? layer_timer_ : nullptr;
            pass.execute([this, set, push, variant, timer, k](VkCommandBuffer cmd) {
                if (timer) timer->write(cmd, uint32_t(2 * k));
                conv_->record(cmd, set, push, variant);
                if (timer) timer->write(cmd, uint32_t(2 * k + 1));
            });
        }
    }
    return {};
}

Status GpuUnet::record(VkCommandBuffer cmd, const GpuUnetRequest& request) {
    return record_in_own_graph(ctx_, cmd, request, [this](graph::RenderGraph& graph, const GpuUnetRequest& req) {
        return add_passes(graph, req);
    });
}

}  // namespace himalaya::denoise

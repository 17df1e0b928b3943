#include <himalaya/denoise/gpu/gpu_unet_denoiser.h>

#include <himalaya/denoise/unet/unet_weights.h>
#include <himalaya/rhi/commands.h>

#include <cstring>

namespace himalaya::denoise {

// Every denoise() waited for its submission, so nothing of ours is in flight; the buffers and the
// GpuUnet release through the context (declared first, so destroyed last).
GpuUnetDenoiser::~GpuUnetDenoiser() = default;

Result<std::unique_ptr<GpuUnetDenoiser>> GpuUnetDenoiser::create(GpuUnetDenoiserOptions options) {
    std::error_code ec;
    if (options.weights.empty()) {
        return make_error(ErrorCode::kNotFound,
                          "unet-gpu: no weights given (set a .tza file or a folder of OIDN weights with --weights "
                          "or HIMALAYA_WEIGHTS)");
    }
    if (!std::filesystem::exists(options.weights, ec))
        return make_error(ErrorCode::kNotFound, "unet-gpu: weights " + options.weights.string() + " do not exist");
    std::unique_ptr<GpuUnetDenoiser> d(new GpuUnetDenoiser());
    d->options_ = std::move(options);
    d->ctx_ = d->options_.context;
    if (!d->ctx_) {
        auto ctx = rhi::Context::create();
        if (!ctx) return ctx.error();
        d->own_context_ = std::move(*ctx);
        d->ctx_ = d->own_context_.get();
    }
    if (d->ctx_->info().features.timestamps) {
        auto timer = rhi::GpuTimer::create(*d->ctx_, 2);
        if (timer) d->timer_ = std::move(*timer);
    }
    d->folder_ = std::filesystem::is_directory(d->options_.weights, ec);
    if (!d->folder_) {
        auto network = UnetNetwork::load(d->options_.weights);
        if (!network) return network.error();
        auto unet = GpuUnet::create(*d->ctx_, std::make_shared<const UnetNetwork>(std::move(*network)),
                                    unet_kernel_for(d->options_.quality));
        if (!unet) return unet.error();
        d->unet_ = std::move(*unet);
        d->network_path_ = d->options_.weights;
    }
    return d;
}

double GpuUnetDenoiser::flops(uint32_t width, uint32_t height) const {
    if (!unet_ || width == 0 || height == 0) return 0.0;
    return unet_->network().flops((width + 15) / 16 * 16, (height + 15) / 16 * 16);
}

std::string GpuUnetDenoiser::detail() const {
    std::string s = "device " + ctx_->info().name;
    if (!network_path_.empty()) s += ", weights " + network_path_.string();
    return s;
}

Status GpuUnetDenoiser::prepare(const DenoiseRequest& request) {
    if (!folder_) return {};
    auto path = find_unet_weights(options_.weights, UnetFeatures::of(request), options_.quality);
    if (!path) return path.error();
    if (unet_ && *path == network_path_) return {};
    auto network = UnetNetwork::load(*path);
    if (!network) return network.error();
    auto unet = GpuUnet::create(*ctx_, std::make_shared<const UnetNetwork>(std::move(*network)),
                                unet_kernel_for(options_.quality));
    if (!unet) return unet.error();
    unet_ = std::move(*unet);
    network_path_ = *path;
    return {};
}

Status GpuUnetDenoiser::denoise(const DenoiseRequest& request, const DenoiseControl& control) {
    try {
        return run(request, control);
    } catch (const std::exception& e) {
        return exception_error("unet-gpu", &e);
    }
}

Status GpuUnetDenoiser::run(const DenoiseRequest& request, const DenoiseControl& control) {
    HIMALAYA_TRY(validate_request(request));
    if (control.cancelled()) return make_error(ErrorCode::kCancelled, "unet-gpu: denoising cancelled");
    HIMALAYA_TRY(prepare(request));
    const uint32_t w = request.color.width;
    const uint32_t h = request.color.height;
    const VkDeviceSize bytes = VkDeviceSize(w) * h * 4 * sizeof(float);
    const HostImageView* views[3] = {&request.color, &request.albedo, &request.normal};
    for (size_t i = 0; i < 4; ++i) {
        if (i < 3 && !views[i]->data) continue;
        if (!images_[i].valid() || images_[i].size() != bytes) {
            const rhi::MemoryUsage memory = i < 3 ? rhi::MemoryUsage::kCpuToGpu : rhi::MemoryUsage::kGpuToCpu;
            auto buffer =
                rhi::Buffer::create(*ctx_, {bytes, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, memory, "unet-gpu image"});
            if (!buffer) return buffer.error();
            images_[i] = std::move(*buffer);
        }
        if (i == 3) break;
        float* dst = static_cast<float*>(images_[i].mapped());
        for (uint32_t y = 0; y < h; ++y) {
            for (uint32_t x = 0; x < w; ++x) {
                float* p = dst + (size_t(y) * w + x) * 4;
                for (uint32_t c = 0; c < 3; ++c) p[c] = views[i]->load(x, y, c);
                p[3] = 1.0f;
            }
        }
        HIMALAYA_TRY(images_[i].flush());
    }

    graph::ResourceState states[4];
    GpuUnetRequest req;
    for (size_t i = 0; i < 4; ++i) {
        if (i < 3 && !views[i]->data) continue;
        GpuUnetImage image{images_[i].handle(), bytes, 0, 0, &states[i]};
        (i == 0 ? req.color : i == 1 ? req.albedo : i == 2 ? req.normal : req.output) = image;
    }
    req.width = w;
    req.height = h;
    req.hdr = request.hdr;
    req.srgb = request.srgb;
    req.input_scale = request.input_scale;
    graph::RenderGraph graph(ctx_);
    HIMALAYA_TRY(unet_->add_passes(graph, req));
    const graph::BufferId out = graph.import_buffer("unet-gpu readback", images_[3].handle(), bytes, states[3]);
    graph.add_pass("unet-gpu readback").use(out, graph::Use::kHostRead);
    HIMALAYA_TRY(graph.compile());
    if (control.cancelled()) return make_error(ErrorCode::kCancelled, "unet-gpu: denoising cancelled");
    HIMALAYA_TRY(rhi::one_time_submit(*ctx_, [&](VkCommandBuffer cmd) {
        if (timer_) {
            timer_->begin(cmd);
            timer_->write(cmd, 0);
        }
        graph.execute(cmd);
        if (timer_) timer_->write(cmd, 1);
    }));
    last_gpu_ms_ = 0.0;
    if (timer_) {
        auto ticks = timer_->read(2);
        if (ticks && (*ticks)[1] >= (*ticks)[0]) last_gpu_ms_ = timer_->ticks_to_ms((*ticks)[1] - (*ticks)[0]);
    }
    HIMALAYA_TRY(images_[3].invalidate());
    const float* src = static_cast<const float*>(images_[3].mapped());
    for (uint32_t y = 0; y < h; ++y) {
        for (uint32_t x = 0; x < w; ++x) {
            for (uint32_t c = 0; c < 3; ++c) request.output.store(x, y, c, src[(size_t(y) * w + x) * 4 + c]);
        }
    }
    control.report(1.0f);
    return {};
}

Result<std::unique_ptr<DenoiseBackend>> create_gpu_unet_backend(const DenoiseBackendOptions& options,
                                                                rhi::Context* context) {
    HIMALAYA_TRY(validate_backend_options(options));
    GpuUnetDenoiserOptions gpu;
    gpu.weights = options.weights;
    if (gpu.weights.empty()) {
        auto found = find_default_weights();
        if (!found) return found.error();
        gpu.weights = *found;
    }
    auto quality = parse_denoise_quality(options.quality);
    if (!quality) return quality.error();
    gpu.quality = *quality;
    gpu.context = context;
    auto denoiser = GpuUnetDenoiser::create(std::move(gpu));
    if (!denoiser) return denoiser.error();
    return std::unique_ptr<DenoiseBackend>(std::move(*denoiser));
}

}  // namespace himalaya::denoise

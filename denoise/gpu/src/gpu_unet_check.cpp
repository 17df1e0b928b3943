// GpuUnet's probe denoise and the check that picks a convolution kernel at creation
// (create_checked, kAuto): the candidate kernel's output against the portable kernel's.
#include <himalaya/denoise/gpu/gpu_unet.h>
#include <himalaya/rhi/commands.h>

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace himalaya::denoise {

KernelAgreement compare_kernel_outputs(const std::vector<float>& actual, const std::vector<float>& expected) {
    KernelAgreement r;
    double sum = 0.0;
    size_t count = 0;
    const size_t n = std::min(actual.size(), expected.size());
    for (size_t i = 0; i < n; ++i) {
        if (i % 4 == 3) continue;  // alpha
        const double a = actual[i], e = expected[i];
        const double diff = std::abs(a - e);
        const double rel = diff / (std::abs(a) + std::abs(e) + 0.01);
        if (!std::isfinite(rel) || (diff > 0.02 && rel > 0.05)) ++r.outliers;
        sum += std::isfinite(rel) ? rel : 0.0;
        ++count;
    }
    if (actual.size() != expected.size()) r.outliers += std::max(actual.size(), expected.size()) - n;
    r.mean_rel = count > 0 ? sum / double(count) : 0.0;
    return r;
}

Result<std::vector<float>> GpuUnet::probe(uint32_t width, uint32_t height) {
    if (width == 0 || height == 0) return make_error(ErrorCode::kInvalidArgument, "gpu unet: empty probe");
    const VkDeviceSize bytes = VkDeviceSize(width) * height * 4 * sizeof(float);
    rhi::Buffer images[4];  // color, albedo, normal, output
    graph::ResourceState states[4];
    GpuUnetRequest req;
    req.width = width;
    req.height = height;
    const uint32_t inputs = network().input_channels();
    for (uint32_t i = 0; i < 4; ++i) {
        if (i > 0 && i < 3 && inputs < 3 * (i + 1)) continue;
        auto b = rhi::Buffer::create(
            *ctx_, {bytes, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT,
                    i == 3 ? rhi::MemoryUsage::kGpuToCpu : rhi::MemoryUsage::kCpuToGpu, "gpu unet probe"});
        if (!b) return b.error();
        images[i] = std::move(*b);
        auto* px = static_cast<float*>(images[i].mapped());
        for (uint32_t k = 0; k < width * height * 4; ++k) {
            uint32_t hash = (k + 1) * 2654435761u ^ (i * 0x9e3779b9u);
            hash ^= hash >> 15;
            const float u = float(hash & 0xffffu) / 65535.0f;
            const uint32_t x = (k / 4) % width, y = (k / 4) / width;
            const float smooth = 0.5f + 0.4f * std::sin(float(x) * 0.05f + float(i)) * std::cos(float(y) * 0.07f);
            px[k] = i == 0 ? smooth * (0.5f + u) * 2.0f : i == 2 ? 2.0f * smooth - 1.0f : smooth;
        }
        HIMALAYA_TRY(images[i].flush());
        (i == 0   ? req.color
         : i == 1 ? req.albedo
         : i == 2 ? req.normal
                  : req.output) = GpuUnetImage{images[i].handle(), bytes, 0, 0, &states[i]};
    }
    graph::RenderGraph graph(ctx_);
    HIMALAYA_TRY(add_passes(graph, req));
    const graph::BufferId out = graph.import_buffer("gpu unet probe output", images[3].handle(), bytes, states[3]);
    graph.add_pass("gpu unet probe readback").use(out, graph::Use::kHostRead);
    HIMALAYA_TRY(graph.compile());
    HIMALAYA_TRY(rhi::one_time_submit(*ctx_, [&](VkCommandBuffer cmd) { graph.execute(cmd); }));
    HIMALAYA_TRY(images[3].invalidate());
    const auto* px = static_cast<const float*>(images[3].mapped());
    return std::vector<float>(px, px + size_t(width) * height * 4);
}

Result<std::unique_ptr<GpuUnet>> GpuUnet::create_checked(rhi::Context& ctx,
                                                         const std::shared_ptr<const UnetNetwork>& network,
                                                         GpuUnetKernel candidate, uint32_t probe_size,
                                                         double max_mean_rel) {
    auto portable = create(ctx, network, GpuUnetKernel::kPortable);
    if (!portable) return portable.error();
    if (candidate == GpuUnetKernel::kPortable || candidate == GpuUnetKernel::kAuto) return portable;
    // A candidate that cannot be built or run here leaves the portable kernel, which denoises.
    const auto fall_back = [&](std::string why) -> Result<std::unique_ptr<GpuUnet>> {
        const std::string prefix = "gpu unet: ";  // errors of create() carry it; the log line adds it
        if (why.rfind(prefix, 0) == 0) why.erase(0, prefix.size());
        (*portable)->kernel_note_ = why + ": the portable kernel runs";
        spdlog::warn("gpu unet: {}", (*portable)->kernel_note_);
        return std::move(*portable);
    };
    auto expected = (*portable)->probe(probe_size, probe_size);
    if (!expected) return expected.error();
    auto fast = create(ctx, network, candidate);
    if (!fast) return fall_back(fast.error().message);
    auto actual = (*fast)->probe(probe_size, probe_size);
    if (!actual) return fall_back(std::string((*fast)->kernel_name()) + ": " + actual.error().message);
    const KernelAgreement a = compare_kernel_outputs(*actual, *expected);
    char line[256];
    std::snprintf(line, sizeof(line), "%s on a %ux%u probe against the portable kernel: mean relErr %.2g, %zu outliers",
                  (*fast)->kernel_name(), probe_size, probe_size, a.mean_rel, a.outliers);
    if (a.agree(max_mean_rel)) {
        (*fast)->kernel_note_ = std::string(line) + ": kept";
        return fast;
    }
    // The fast path disagrees: a driver or kernel bug on this device. Denoise correctly, slower.
    return fall_back(std::string(line) + ": rejected");
}

}  // namespace himalaya::denoise

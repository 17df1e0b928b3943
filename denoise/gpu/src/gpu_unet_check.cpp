// GpuUnet's probe denoise and the check that picks a convolution kernel at creation
// (create_checked, kAuto): the candidate kernel's output against the portable kernel's.
#include <himalaya/denoise/gpu/gpu_unet.h>
#include <himalaya/rhi/commands.h>

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <span>
#include <string>
#include <vector>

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

struct GpuUnet::ProbeImages {
    rhi::Buffer images[4];  // color, albedo, normal, output
    graph::ResourceState states[4];
    GpuUnetRequest request;
    VkDeviceSize bytes = 0;
};

Result<std::unique_ptr<GpuUnet::ProbeImages>> GpuUnet::make_probe(uint32_t width, uint32_t height) {
    if (width == 0 || height == 0) return make_error(ErrorCode::kInvalidArgument, "gpu unet: empty probe");
    auto p = std::make_unique<ProbeImages>();
    p->bytes = VkDeviceSize(width) * height * 4 * sizeof(float);
    GpuUnetRequest& req = p->request;
    req.width = width;
    req.height = height;
    const uint32_t inputs = network().input_channels();
    for (uint32_t i = 0; i < 4; ++i) {
        if (i > 0 && i < 3 && inputs < 3 * (i + 1)) continue;
        auto b = rhi::Buffer::create(
            *ctx_, {p->bytes, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT,
                    i == 3 ? rhi::MemoryUsage::kGpuToCpu : rhi::MemoryUsage::kCpuToGpu, "gpu unet probe"});
        if (!b) return b.error();
        p->images[i] = std::move(*b);
        auto* px = static_cast<float*>(p->images[i].mapped());
        for (uint32_t k = 0; k < width * height * 4; ++k) {
            uint32_t hash = (k + 1) * 2654435761u ^ (i * 0x9e3779b9u);
            hash ^= hash >> 15;
            const float u = float(hash & 0xffffu) / 65535.0f;
            const uint32_t x = (k / 4) % width, y = (k / 4) / width;
            const float smooth = 0.5f + 0.4f * std::sin(float(x) * 0.05f + float(i)) * std::cos(float(y) * 0.07f);
            px[k] = i == 0 ? smooth * (0.5f + u) * 2.0f : i == 2 ? 2.0f * smooth - 1.0f : smooth;
        }
        HIMALAYA_TRY(p->images[i].flush());
        (i == 0   ? req.color
         : i == 1 ? req.albedo
         : i == 2 ? req.normal
                  : req.output) = GpuUnetImage{p->images[i].handle(), p->bytes, 0, 0, &p->states[i]};
    }
    return p;
}

Result<std::vector<float>> GpuUnet::probe(uint32_t width, uint32_t height) {
    auto p = make_probe(width, height);
    if (!p) return p.error();
    graph::RenderGraph graph(ctx_);
    HIMALAYA_TRY(add_passes(graph, (*p)->request));
    const graph::BufferId out =
        graph.import_buffer("gpu unet probe output", (*p)->images[3].handle(), (*p)->bytes, (*p)->states[3]);
    graph.add_pass("gpu unet probe readback").use(out, graph::Use::kHostRead);
    HIMALAYA_TRY(graph.compile());
    HIMALAYA_TRY(rhi::one_time_submit(*ctx_, [&](VkCommandBuffer cmd) { graph.execute(cmd); }));
    HIMALAYA_TRY((*p)->images[3].invalidate());
    const auto* px = static_cast<const float*>((*p)->images[3].mapped());
    return std::vector<float>(px, px + size_t(width) * height * 4);
}

Result<std::vector<GpuUnetLayerTuning>> GpuUnet::tune(uint32_t width, uint32_t height, uint32_t repeats) {
    const std::vector<std::string> names = variants();
    if (names.empty())
        return make_error(ErrorCode::kUnsupported,
                          std::string("gpu unet: the ") + kernel_name() + " kernel has no variants to tune");
    if (repeats == 0) return make_error(ErrorCode::kInvalidArgument, "gpu unet: tune needs at least one repeat");
    std::vector<uint32_t> all(names.size());
    for (size_t v = 0; v < all.size(); ++v) all[v] = uint32_t(v + 1);
    HIMALAYA_TRY(prepare_variants(all));
    auto timer = rhi::GpuTimer::create(*ctx_, uint32_t(2 * layer_variants_.size()));
    if (!timer) return timer.error();
    auto p = make_probe(width, height);
    if (!p) return p.error();
    std::vector<GpuUnetLayerTuning> result(layer_variants_.size());
    const std::vector<std::string> layers = layer_names();
    for (size_t k = 0; k < layers.size(); ++k) result[k].layer = layers[k];
    const std::vector<uint32_t> kept = layer_variants_;
    // Restores the table on every way out; a successful run replaces it below.
    struct Restore {
        GpuUnet* unet;
        std::vector<uint32_t> table;
        ~Restore() {
            unet->layer_variants_ = std::move(table);
            unet->layer_timer_ = nullptr;
        }
    } restore{this, kept};
    layer_timer_ = &*timer;
    for (uint32_t v = 1; v <= names.size(); ++v) {
        layer_variants_.assign(layer_variants_.size(), v);
        std::vector<std::vector<double>> ms(layer_variants_.size());
        for (uint32_t r = 0; r < repeats; ++r) {
            graph::RenderGraph graph(ctx_);
            HIMALAYA_TRY(add_passes(graph, (*p)->request));
            if (last_tile_count_ != 1) {
                return make_error(ErrorCode::kInvalidArgument, "gpu unet: tune at " + std::to_string(width) + "x" +
                                                                   std::to_string(height) +
                                                                   " would be tiled; tune at a smaller size");
            }
            HIMALAYA_TRY(graph.compile());
            HIMALAYA_TRY(rhi::one_time_submit(*ctx_, [&](VkCommandBuffer cmd) {
                timer->begin(cmd);
                graph.execute(cmd);
            }));
            auto ticks = timer->read(uint32_t(2 * layer_variants_.size()));
            if (!ticks) return ticks.error();
            for (size_t k = 0; k < layer_variants_.size(); ++k)
                ms[k].push_back(timer->ticks_to_ms((*ticks)[2 * k + 1] - (*ticks)[2 * k]));
        }
        for (size_t k = 0; k < layer_variants_.size(); ++k) {
            std::sort(ms[k].begin(), ms[k].end());
            result[k].ms.push_back(ms[k][ms[k].size() / 2]);
        }
    }
    std::vector<uint32_t> table(layer_variants_.size());
    for (size_t k = 0; k < layer_variants_.size(); ++k) {
        const auto best = std::min_element(result[k].ms.begin(), result[k].ms.end());
        result[k].variant = uint32_t(best - result[k].ms.begin()) + 1;
        table[k] = result[k].variant;
    }
    restore.table = std::move(table);
    return result;
}

Result<std::unique_ptr<GpuUnet>> GpuUnet::create_checked(rhi::Context& ctx,
                                                         const std::shared_ptr<const UnetNetwork>& network,
                                                         GpuUnetKernel candidate, uint32_t probe_size,
                                                         double max_mean_rel) {
    return create_checked(ctx, network, std::span<const GpuUnetKernel>(&candidate, 1), probe_size, max_mean_rel);
}

Result<std::unique_ptr<GpuUnet>> GpuUnet::create_checked(rhi::Context& ctx,
                                                         const std::shared_ptr<const UnetNetwork>& network,
                                                         std::span<const GpuUnetKernel> candidates, uint32_t probe_size,
                                                         double max_mean_rel) {
    auto portable = create(ctx, network, GpuUnetKernel::kPortable);
    if (!portable) return portable.error();
    std::string notes;  // what happened to each candidate, "; "-separated
    auto note = [&notes](std::string why) {
        const std::string prefix = "gpu unet: ";  // errors of create() carry it; the log line adds it
        if (why.rfind(prefix, 0) == 0) why.erase(0, prefix.size());
        notes += (notes.empty() ? "" : "; ") + why;
    };
    std::vector<float> expected;
    for (const GpuUnetKernel candidate : candidates) {
        if (candidate == GpuUnetKernel::kPortable || candidate == GpuUnetKernel::kAuto ||
            candidate == GpuUnetKernel::kAutoAcc16)
            continue;
        if (expected.empty()) {
            auto probe = (*portable)->probe(probe_size, probe_size);
            if (!probe) return probe.error();
            expected = std::move(*probe);
        }
        // A candidate that cannot be built or run here, or disagrees (a driver or kernel bug on
        // this device), leaves the next one, and finally the portable kernel, which denoises.
        auto fast = create(ctx, network, candidate);
        if (!fast) {
            note(fast.error().message);
            continue;
        }
        auto actual = (*fast)->probe(probe_size, probe_size);
        if (!actual) {
            note(std::string((*fast)->kernel_name()) + ": " + actual.error().message);
            continue;
        }
        const KernelAgreement a = compare_kernel_outputs(*actual, expected);
        char line[256];
        std::snprintf(line, sizeof(line),
                      "%s on a %ux%u probe against the portable kernel: mean relErr %.2g, %zu outliers",
                      (*fast)->kernel_name(), probe_size, probe_size, a.mean_rel, a.outliers);
        if (a.agree(max_mean_rel)) {
            note(std::string(line) + ": kept");
            (*fast)->kernel_note_ = notes;
            return fast;
        }
        note(std::string(line) + ": rejected");
    }
    if (!notes.empty()) {
        (*portable)->kernel_note_ = notes + ": the portable kernel runs";
        spdlog::warn("gpu unet: {}", (*portable)->kernel_note_);
    }
    return portable;
}

}  // namespace himalaya::denoise

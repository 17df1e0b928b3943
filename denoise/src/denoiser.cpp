// The asynchronous Denoiser: state machine, staging buffers, worker thread, cancellation, backoff.
// See denoiser.h for the contract and docs/denoiser.md for the frame protocol and the reasons.
#include <himalaya/base/half.h>
#include <himalaya/denoise/denoiser.h>

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <exception>
#include <stop_token>
#include <utility>

namespace himalaya::denoise {

namespace {

using Clock = std::chrono::steady_clock;

constexpr uint64_t kWaitSliceNs = 5'000'000;  // semaphore wait slice: bounds destroy() latency
constexpr double kMaxBackoffS = 30.0;
constexpr float kHalfMax = 65504.0f;       // largest finite binary16
constexpr VkDeviceSize kBeautyTexel = 16;  // RGBA32F
constexpr VkDeviceSize kAuxTexel = 8;      // RGBA16F

double ms_between(Clock::time_point a, Clock::time_point b) {
    return std::chrono::duration<double, std::milli>(b - a).count();
}

double now_s() {
    return std::chrono::duration<double>(Clock::now().time_since_epoch()).count();
}

Error cancelled_error() {
    return make_error(ErrorCode::kCancelled, "denoise job cancelled");
}

Error internal_error(const char* where, const std::exception* e) {
    return exception_error(std::string("denoiser: ") + where, e);
}

// NaN becomes 0 and magnitudes beyond binary16 clamp to its largest finite value, so the denoised
// image never holds NaN or Inf (the tonemapper would turn them into black or white holes).
uint16_t to_display_half(float v) {
    if (std::isnan(v)) return 0;
    return base::float_to_half(std::clamp(v, -kHalfMax, kHalfMax));
}

// RGBA32F -> RGBA16F (alpha = 1) in place, front to back: pixel i's 8 output bytes overwrite only
// bytes of pixels <= i/2, which have been read already. Returns false when cancelled (polled per row).
bool convert_to_half_in_place(void* data, uint32_t width, uint32_t height, const std::atomic<bool>& cancel) {
    auto* bytes = static_cast<std::byte*>(data);
    const uint16_t one = base::float_to_half(1.0f);
    for (uint32_t y = 0; y < height; ++y) {
        if (cancel.load(std::memory_order_acquire)) return false;
        const size_t row = size_t(y) * width;
        for (uint32_t x = 0; x < width; ++x) {
            const size_t i = row + x;
            float rgb[3];
            std::memcpy(rgb, bytes + i * kBeautyTexel, sizeof(rgb));
            const uint16_t h[4] = {to_display_half(rgb[0]), to_display_half(rgb[1]), to_display_half(rgb[2]), one};
            std::memcpy(bytes + i * kAuxTexel, h, sizeof(h));
        }
    }
    return true;
}

bool same_extent(const graph::ImportedImage& image, uint32_t width, uint32_t height) {
    return image.extent.width == width && image.extent.height == height;
}

}  // namespace

const char* denoise_state_name(DenoiseState state) {
    switch (state) {
        case DenoiseState::kIdle:
            return "idle";
        case DenoiseState::kReadbackPending:
            return "readback pending";
        case DenoiseState::kProcessing:
            return "processing";
        case DenoiseState::kUploadPending:
            return "upload pending";
    }
    return "unknown";
}

VkSemaphoreSubmitInfo TimelineSignal::submit_info() const {
    VkSemaphoreSubmitInfo info{VK_STRUCTURE_TYPE_SEMAPHORE_SUBMIT_INFO};
    info.semaphore = semaphore;
    info.value = value;
    info.stageMask = VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT;
    return info;
}

struct Denoiser::Staging {
    rhi::Buffer beauty;  // RGBA32F readback; after the job, the RGBA16F result in its first half
    rhi::Buffer albedo;  // RGBA16F readback
    rhi::Buffer normal;  // RGBA16F readback
    uint32_t width = 0;
    uint32_t height = 0;

    [[nodiscard]] VkDeviceSize pixels() const { return VkDeviceSize(width) * height; }
    [[nodiscard]] VkDeviceSize bytes() const { return pixels() * (kBeautyTexel + 2 * kAuxTexel); }
};

struct Denoiser::BackendSlot {
    DenoiseBackendOptions options;
    std::function<Result<std::unique_ptr<DenoiseBackend>>(const DenoiseBackendOptions&)> factory;
    std::unique_ptr<DenoiseBackend> backend;  // created by the first worker that needs it
};

struct Denoiser::Job {
    // Set by the main thread before the worker starts; read-only afterwards.
    std::shared_ptr<Staging> staging;
    std::shared_ptr<BackendSlot> backend;  // touched only by this job's worker while it runs
    bool clean_aux = true;
    VkResult injected_wait_result = VK_SUCCESS;  // DenoiserFaults::readback_wait_result at launch
    uint64_t wait_value = 0;
    uint32_t generation = 0;
    uint32_t sample_count = 0;
    Clock::time_point launched;

    std::atomic<bool> cancel{false};    // set by the main thread (or any stop request)
    std::atomic<bool> finished{false};  // release-stored last by the worker
    std::optional<Error> error;         // written by the worker before `finished`

    // The worker's body. Never throws.
    void run(const std::stop_token& stop, Denoiser& owner) noexcept;

private:
    [[nodiscard]] bool stopped(const std::stop_token& stop) const {
        return stop.stop_requested() || cancel.load(std::memory_order_acquire);
    }
    [[nodiscard]] Status execute(const std::stop_token& stop, Denoiser& owner, DenoiseTimings& timings);
};

Status Denoiser::Job::execute(const std::stop_token& stop, Denoiser& owner, DenoiseTimings& timings) {
    // 1. Wait for the frame that recorded the readback, in short slices (the value may never be
    // signalled if that frame is never submitted), at most readback_timeout_s.
    const Clock::time_point deadline =
        launched + std::chrono::duration_cast<Clock::duration>(
                       std::chrono::duration<double>(std::min(owner.options_.readback_timeout_s, 1e6)));
    for (;;) {
        if (stopped(stop)) return cancelled_error();
        const VkResult r =
            injected_wait_result != VK_SUCCESS ? injected_wait_result : owner.timeline_.wait(wait_value, kWaitSliceNs);
        if (r == VK_SUCCESS) break;
        if (r != VK_TIMEOUT) return vk_error("vkWaitSemaphores (denoise readback)", r);
        if (Clock::now() >= deadline) {
            Error e = make_error(ErrorCode::kVulkanError,
                                 "the frame recording the denoise readback did not complete within " +
                                     std::to_string(owner.options_.readback_timeout_s) +
                                     " s (never submitted, or the GPU hangs); job dropped");
            e.vk_result = VK_TIMEOUT;
            return e;
        }
    }
    const Clock::time_point ready = Clock::now();
    // 2. The graph's host-read barrier made the copies available; make them visible to the host.
    HIMALAYA_TRY(staging->beauty.invalidate());
    HIMALAYA_TRY(staging->albedo.invalidate());
    HIMALAYA_TRY(staging->normal.invalidate());
    if (stopped(stop)) return cancelled_error();

    // 3. The backend, created on first use (weights may take a while to load; not on the main thread).
    if (!backend->backend) {
        auto created = backend->factory(backend->options);
        if (!created) {
            Error e = created.error();
            e.message = "cannot create denoiser '" + backend->options.name + "': " + e.message;
            return e;
        }
        if (!*created) {
            return make_error(ErrorCode::kInternal,
                              "denoiser factory returned no backend for '" + backend->options.name + "'");
        }
        backend->backend = std::move(*created);
    }
    if (stopped(stop)) return cancelled_error();

    // 4. Filter in place: the output aliases the color view exactly.
    const uint32_t w = staging->width;
    const uint32_t h = staging->height;
    DenoiseRequest request;
    request.color = HostImageView{staging->beauty.mapped(), PixelFormat::kFloat4, w, h};
    request.albedo = HostImageView{staging->albedo.mapped(), PixelFormat::kHalf4, w, h};
    request.normal = HostImageView{staging->normal.mapped(), PixelFormat::kHalf4, w, h};
    request.output = request.color;
    request.hdr = true;
    request.clean_aux = clean_aux;
    DenoiseControl control;
    control.cancel = &cancel;
    control.progress = [this, &owner](float fraction) {
        if (!cancel.load(std::memory_order_relaxed)) owner.progress_.store(fraction, std::memory_order_relaxed);
    };
    const Clock::time_point filter_start = Clock::now();
    const Status filtered = backend->backend->denoise(request, control);
    const Clock::time_point filter_end = Clock::now();
    if (!filtered) {
        if (cancel.load(std::memory_order_acquire)) return cancelled_error();
        Error e = filtered.error();
        e.message = "denoiser '" + backend->options.name + "' failed: " + e.message;
        return e;
    }

    // 5. RGBA16F result into the first half of the beauty buffer, made visible to the device.
    if (!convert_to_half_in_place(staging->beauty.mapped(), w, h, cancel)) return cancelled_error();
    HIMALAYA_TRY(staging->beauty.flush(0, staging->pixels() * kAuxTexel));
    const Clock::time_point done = Clock::now();

    timings.readback_wait_ms = ms_between(launched, ready);
    timings.filter_ms = ms_between(filter_start, filter_end);
    timings.upload_ms = ms_between(filter_end, done);
    timings.total_ms = ms_between(launched, done);
    timings.sample_count = sample_count;
    timings.width = w;
    timings.height = h;
    return {};
}

void Denoiser::Job::run(const std::stop_token& stop, Denoiser& owner) noexcept {
    try {
        // Any stop request (destroy, a jthread destructor) also raises the flag the backend polls.
        const std::stop_callback on_stop(stop, [this] { cancel.store(true, std::memory_order_release); });
        DenoiseTimings timings;
        Status status;
        try {
            status = execute(stop, owner, timings);
        } catch (const std::exception& e) {
            status = internal_error("worker", &e);
        } catch (...) {
            status = internal_error("worker", nullptr);
        }
        DenoiseState expected = DenoiseState::kProcessing;
        if (status) {
            // Under the lock, so last_timings() never shows the timings of a result that was
            // cancelled (the main thread won the race and stored kIdle).
            const std::lock_guard lock(owner.info_mutex_);
            if (owner.state_.compare_exchange_strong(expected, DenoiseState::kUploadPending, std::memory_order_acq_rel,
                                                     std::memory_order_acquire)) {
                owner.timings_ = timings;
                owner.progress_.store(1.0f, std::memory_order_relaxed);
            }
        } else {
            error = status.error();
            owner.state_.compare_exchange_strong(expected, DenoiseState::kIdle, std::memory_order_acq_rel,
                                                 std::memory_order_acquire);
        }
    } catch (...) {
        // Only the stop_callback or the mutex could throw here; keep the state machine moving.
        if (!error) error = internal_error("worker", nullptr);
        DenoiseState expected = DenoiseState::kProcessing;
        owner.state_.compare_exchange_strong(expected, DenoiseState::kIdle, std::memory_order_acq_rel,
                                             std::memory_order_acquire);
    }
    finished.store(true, std::memory_order_release);
}

Result<std::unique_ptr<Denoiser>> Denoiser::create(rhi::Context& ctx, const DenoiserOptions& options) {
    if (!std::isfinite(options.readback_timeout_s) || options.readback_timeout_s <= 0.0) {
        return make_error(ErrorCode::kInvalidArgument, "readback_timeout_s must be finite and > 0, got " +
                                                           std::to_string(options.readback_timeout_s));
    }
    if (!std::isfinite(options.failure_backoff_s) || options.failure_backoff_s < 0.0) {
        return make_error(ErrorCode::kInvalidArgument, "failure_backoff_s must be finite and >= 0, got " +
                                                           std::to_string(options.failure_backoff_s));
    }
    HIMALAYA_TRY(validate_denoise_device(options.backend.device));
    if (!options.backend_factory) {
        return make_error(ErrorCode::kInvalidArgument,
                          "DenoiserOptions::backend_factory is empty (e.g. denoise::create_denoise_backend from "
                          "<himalaya/denoise/backends.h>, or one backend's create function)");
    }
    try {
        std::unique_ptr<Denoiser> denoiser(new Denoiser(ctx, options));
        auto timeline = rhi::TimelineSemaphore::create(ctx, 0, "Denoise Timeline");
        if (!timeline) return timeline.error();
        denoiser->timeline_ = std::move(*timeline);
        denoiser->backend_ = std::make_shared<BackendSlot>();
        denoiser->backend_->options = denoiser->options_.backend;
        denoiser->backend_->factory = denoiser->options_.backend_factory;
        return denoiser;
    } catch (const std::exception& e) {
        return internal_error("create", &e);
    }
}

Denoiser::~Denoiser() {
    destroy();
}

bool Denoiser::worker_running() const {
    return worker_.joinable() && job_ && !job_->finished.load(std::memory_order_acquire);
}

DenoiseTimings Denoiser::last_timings() const {
    const std::lock_guard lock(info_mutex_);
    return timings_;
}

std::string Denoiser::last_error() const {
    const std::lock_guard lock(info_mutex_);
    return last_error_;
}

void Denoiser::report_error(const Error& error, bool back_off) {
    try {
        {
            const std::lock_guard lock(info_mutex_);
            last_error_ = error.message;
        }
        error_count_.fetch_add(1);
        if (back_off && options_.failure_backoff_s > 0.0) {
            ++consecutive_failures_;
            const double factor = std::ldexp(1.0, int(std::min<uint32_t>(consecutive_failures_ - 1, 30)));
            backoff_s_ = std::min(kMaxBackoffS, options_.failure_backoff_s * factor);
            backoff_until_s_ = now_s() + backoff_s_;
            spdlog::error("denoiser: {} (no new denoise for {:.3g} s)", error.message, backoff_s_);
        } else {
            spdlog::error("denoiser: {}", error.message);
        }
    } catch (...) {
        // Logging or the string copy failed (out of memory): the count above still tells the UI.
    }
}

void Denoiser::reap_worker() {
    if (!worker_.joinable() || !job_ || !job_->finished.load(std::memory_order_acquire)) return;
    try {
        worker_.join();  // the worker has finished: this returns at once
    } catch (...) {
        worker_.detach();  // cannot happen for a joinable thread other than this one; never throw
    }
    if (job_->error) {
        const bool cancelled =
            job_->error->code == ErrorCode::kCancelled && job_->cancel.load(std::memory_order_acquire);
        if (!cancelled) report_error(*job_->error, true);
        if (job_->error->vk_result == VK_TIMEOUT || job_->error->code == ErrorCode::kDeviceLost) {
            // The readback copy may still land in these buffers (a late or hung GPU): give them to
            // deferred destruction and allocate fresh ones on the next request.
            staging_.reset();
            memory_bytes_.store(0);
        }
        job_->error.reset();
        return;
    }
    consecutive_failures_ = 0;
    backoff_s_ = 0.0;
    backoff_until_s_ = 0.0;
    const std::lock_guard lock(info_mutex_);
    last_error_.clear();
}

void Denoiser::cancel_job(const char* why) {
    if (job_ && worker_.joinable()) {
        job_->cancel.store(true, std::memory_order_release);
        worker_.request_stop();
    }
    if (upload_recorded_) {
        // The upload was recorded but complete_upload() never came: assume the frame holding it is
        // the next submission (or an earlier one), and keep the staging until that completes.
        upload_release_ = ctx_->recording_point();
    }
    const DenoiseState previous = state_.exchange(DenoiseState::kIdle, std::memory_order_acq_rel);
    readback_recorded_ = upload_ready_ = upload_recorded_ = false;
    progress_.store(0.0f, std::memory_order_relaxed);
    if (previous != DenoiseState::kIdle) {
        spdlog::debug("denoiser: {} job of generation {} dropped ({})", denoise_state_name(previous), generation_, why);
    }
}

Status Denoiser::ensure_staging(uint32_t width, uint32_t height) {
    if (staging_ && staging_->width == width && staging_->height == height) return {};
    // The old buffers go through deferred destruction: the GPU may still be copying into them.
    job_.reset();
    staging_.reset();
    memory_bytes_.store(0);
    auto staging = std::make_shared<Staging>();
    staging->width = width;
    staging->height = height;
    const VkDeviceSize pixels = staging->pixels();
    if (options_.faults.fail_staging_allocation) {
        return make_error(ErrorCode::kOutOfMemory, "cannot allocate " + std::to_string(staging->bytes() >> 20) +
                                                       " MiB of denoise staging memory (injected fault)");
    }
    auto beauty = rhi::Buffer::create(
        *ctx_, {pixels * kBeautyTexel, VK_BUFFER_USAGE_TRANSFER_DST_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT,
                rhi::MemoryUsage::kGpuToCpu, "Denoise Staging Beauty"});
    if (!beauty) return beauty.error();
    auto albedo = rhi::Buffer::create(*ctx_, {pixels * kAuxTexel, VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                                              rhi::MemoryUsage::kGpuToCpu, "Denoise Staging Albedo"});
    if (!albedo) return albedo.error();
    auto normal = rhi::Buffer::create(*ctx_, {pixels * kAuxTexel, VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                                              rhi::MemoryUsage::kGpuToCpu, "Denoise Staging Normal"});
    if (!normal) return normal.error();
    if (!beauty->mapped() || !albedo->mapped() || !normal->mapped()) {
        return make_error(ErrorCode::kUnsupported, "denoise staging memory is not host-visible");
    }
    staging->beauty = std::move(*beauty);
    staging->albedo = std::move(*albedo);
    staging->normal = std::move(*normal);
    staging_ = std::move(staging);
    // Fresh buffers: no earlier access to wait for.
    beauty_state_ = albedo_state_ = normal_state_ = graph::ResourceState{};
    ++staging_allocations_;
    memory_bytes_.store(staging_->bytes());
    return {};
}

Result<bool> Denoiser::request_denoise(uint32_t generation, uint32_t sample_count, uint32_t width, uint32_t height) {
    if (destroyed_) return make_error(ErrorCode::kInvalidArgument, "request_denoise after destroy()");
    if (width == 0 || height == 0) {
        return make_error(ErrorCode::kInvalidArgument,
                          "cannot denoise a " + std::to_string(width) + "x" + std::to_string(height) + " image");
    }
    try {
        reap_worker();
        if (state() != DenoiseState::kIdle || worker_running()) return false;
        if (backoff_until_s_ > 0.0 && now_s() < backoff_until_s_) return false;
        if (!ensure_device()) return false;
        // GPU: the next job's passes are ordered after the upload copy by the graph's states.
        if (mode_ == Mode::kCpu && !ctx_->reached(upload_release_)) return false;
        if (Status staged = mode_ == Mode::kGpu ? Status{} : ensure_staging(width, height); !staged) {
            // Out of memory is a failed job, not a failed frame: reported once (last_error,
            // error_count), backed off, and the caller's path tracing goes on without denoising.
            report_error(staged.error(), true);
            return false;
        }
        generation_ = generation;
        sample_count_ = sample_count;
        width_ = width;
        height_ = height;
        readback_recorded_ = upload_ready_ = upload_recorded_ = false;
        progress_.store(0.0f, std::memory_order_relaxed);
        state_.store(DenoiseState::kReadbackPending, std::memory_order_release);
        spdlog::debug("denoiser: requested generation {} ({} samples, {}x{})", generation, sample_count, width, height);
        return true;
    } catch (const std::exception& e) {
        return internal_error("request_denoise", &e);
    }
}

Status Denoiser::record_readback(graph::RenderGraph& graph, graph::ImageId beauty, graph::ImageId albedo,
                                 graph::ImageId normal) {
    if (state() != DenoiseState::kReadbackPending || (mode_ != Mode::kGpu && !staging_) || readback_recorded_) {
        return make_error(ErrorCode::kInvalidOperation,
                          std::string("record_readback in state ") + denoise_state_name(state()) +
                              (readback_recorded_ ? " (already recorded)" : " (call request_denoise first)"));
    }
    try {
        const graph::ImportedImage& b = graph.image(beauty);
        const graph::ImportedImage& a = graph.image(albedo);
        const graph::ImportedImage& n = graph.image(normal);
        const uint32_t w = width_;
        const uint32_t h = height_;
        std::string problem;
        if (b.format != VK_FORMAT_R32G32B32A32_SFLOAT)
            problem = "the beauty image is not R32G32B32A32_SFLOAT";
        else if (a.format != VK_FORMAT_R16G16B16A16_SFLOAT)
            problem = "the albedo image is not R16G16B16A16_SFLOAT";
        else if (n.format != VK_FORMAT_R16G16B16A16_SFLOAT)
            problem = "the normal image is not R16G16B16A16_SFLOAT";
        else if (!same_extent(b, w, h) || !same_extent(a, w, h) || !same_extent(n, w, h)) {
            problem = "the readback images must all be " + std::to_string(w) + "x" + std::to_string(h) + " (beauty " +
                      std::to_string(b.extent.width) + "x" + std::to_string(b.extent.height) + ")";
        }
        if (!problem.empty()) {
            Error error = make_error(ErrorCode::kInvalidArgument, "record_readback: " + problem);
            report_error(error, false);
            cancel_job("bad readback images");
            return error;
        }
        if (mode_ == Mode::kGpu) {
            if (Status added = gpu_stage_->add_denoise(graph, {beauty, albedo, normal, w, h}); !added) {
                Error error = added.error();
                error.message = std::string(gpu_stage_->name()) + ": " + error.message;
                report_error(error, true);
                cancel_job("GPU denoise not recorded");
                return error;
            }
            memory_bytes_.store(gpu_stage_->memory_bytes());
            readback_recorded_ = true;
            return {};
        }
        const graph::BufferId bb = graph.import_buffer("Denoise Staging Beauty", staging_->beauty.handle(),
                                                       staging_->beauty.size(), beauty_state_);
        const graph::BufferId ab = graph.import_buffer("Denoise Staging Albedo", staging_->albedo.handle(),
                                                       staging_->albedo.size(), albedo_state_);
        const graph::BufferId nb = graph.import_buffer("Denoise Staging Normal", staging_->normal.handle(),
                                                       staging_->normal.size(), normal_state_);
        const VkImage images[3] = {b.image, a.image, n.image};
        const VkBuffer buffers[3] = {staging_->beauty.handle(), staging_->albedo.handle(), staging_->normal.handle()};
        graph.add_pass("Denoise Readback")
            .use(beauty, graph::Use::kTransferSrc)
            .use(albedo, graph::Use::kTransferSrc)
            .use(normal, graph::Use::kTransferSrc)
            .use(bb, graph::Use::kTransferDst)
            .use(ab, graph::Use::kTransferDst)
            .use(nb, graph::Use::kTransferDst)
            .execute([w, h, i0 = images[0], i1 = images[1], i2 = images[2], b0 = buffers[0], b1 = buffers[1],
                      b2 = buffers[2]](VkCommandBuffer cmd) {
                VkBufferImageCopy region{};
                region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
                region.imageExtent = {w, h, 1};
                vkCmdCopyImageToBuffer(cmd, i0, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, b0, 1, &region);
                vkCmdCopyImageToBuffer(cmd, i1, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, b1, 1, &region);
                vkCmdCopyImageToBuffer(cmd, i2, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, b2, 1, &region);
            });
        // Pure-sync pass: the graph emits the TRANSFER -> HOST barrier the worker's read needs.
        graph.add_pass("Denoise Readback Host Read")
            .use(bb, graph::Use::kHostRead)
            .use(ab, graph::Use::kHostRead)
            .use(nb, graph::Use::kHostRead);
        readback_recorded_ = true;
        return {};
    } catch (const std::exception& e) {
        Error error = internal_error("record_readback", &e);
        report_error(error, false);
        cancel_job("record_readback failed");
        return error;
    }
}

Status Denoiser::record_readback(VkCommandBuffer cmd, VkImage beauty, VkImage albedo, VkImage normal) {
    graph::RenderGraph& g = *direct_graph();  // the graph overload checks the state
    const VkExtent2D extent{width_, height_};
    graph::ResourceState states[3] = {graph::ready_for(graph::Use::kTransferSrc),
                                      graph::ready_for(graph::Use::kTransferSrc),
                                      graph::ready_for(graph::Use::kTransferSrc)};
    const graph::ImageId b =
        g.import_image("Host Beauty", {beauty, VK_NULL_HANDLE, VK_FORMAT_R32G32B32A32_SFLOAT, extent}, states[0]);
    const graph::ImageId a =
        g.import_image("Host Albedo", {albedo, VK_NULL_HANDLE, VK_FORMAT_R16G16B16A16_SFLOAT, extent}, states[1]);
    const graph::ImageId n =
        g.import_image("Host Normal", {normal, VK_NULL_HANDLE, VK_FORMAT_R16G16B16A16_SFLOAT, extent}, states[2]);
    HIMALAYA_TRY(record_readback(g, b, a, n));
    return execute_direct(cmd);
}

graph::RenderGraph* Denoiser::direct_graph() {
    if (!direct_graph_) direct_graph_ = std::make_unique<graph::RenderGraph>(ctx_);
    direct_graph_->reset();
    return direct_graph_.get();
}

Status Denoiser::execute_direct(VkCommandBuffer cmd) {
    HIMALAYA_TRY(direct_graph_->compile());
    direct_graph_->execute(cmd);
    return {};
}

Result<TimelineSignal> Denoiser::launch_processing() {
    if (state() != DenoiseState::kReadbackPending || !readback_recorded_) {
        return make_error(ErrorCode::kInvalidOperation,
                          std::string("launch_processing in state ") + denoise_state_name(state()) +
                              (state() == DenoiseState::kReadbackPending ? " without a recorded readback" : ""));
    }
    try {
        if (mode_ == Mode::kGpu) {
            gpu_wait_value_ = ++timeline_value_;
            gpu_launched_ = Clock::now();
            state_.store(DenoiseState::kProcessing, std::memory_order_release);
            return TimelineSignal{timeline_.handle(), gpu_wait_value_};
        }
        if (worker_.joinable()) worker_.join();  // finished (request_denoise checked); returns at once
        auto job = std::make_shared<Job>();
        job->staging = staging_;
        job->backend = backend_;
        job->clean_aux = options_.clean_aux;
        job->injected_wait_result = options_.faults.readback_wait_result;
        job->wait_value = ++timeline_value_;
        job->generation = generation_;
        job->sample_count = sample_count_;
        job->launched = Clock::now();
        job_ = job;
        state_.store(DenoiseState::kProcessing, std::memory_order_release);
        worker_ = std::jthread([job, this](const std::stop_token& stop) { job->run(stop, *this); });
        return TimelineSignal{timeline_.handle(), job->wait_value};
    } catch (const std::exception& e) {
        Error error = internal_error("launch_processing", &e);
        report_error(error, false);
        job_.reset();
        cancel_job("launch failed");
        return error;
    }
}

bool Denoiser::poll_upload_ready(uint32_t current_generation) {
    try {
        reap_worker();
        if (state() == DenoiseState::kProcessing && generation_ != current_generation) {
            cancel_job("generation changed");
            return false;
        }
        if (mode_ == Mode::kGpu && state() == DenoiseState::kProcessing) poll_gpu_job();
        const DenoiseState s = state();
        if (s != DenoiseState::kUploadPending) return false;
        if (generation_ != current_generation) {
            spdlog::debug("denoiser: discarding stale result (generation {} vs current {})", generation_,
                          current_generation);
            cancel_job("stale result");
            return false;
        }
        upload_ready_ = true;
        return true;
    } catch (...) {
        return false;  // only logging can throw here
    }
}

Status Denoiser::record_upload(graph::RenderGraph& graph, graph::ImageId denoised) {
    if (state() != DenoiseState::kUploadPending || !upload_ready_ || upload_recorded_ ||
        (mode_ != Mode::kGpu && !staging_)) {
        return make_error(ErrorCode::kInvalidOperation, std::string("record_upload in state ") +
                                                            denoise_state_name(state()) +
                                                            " without a ready result (poll_upload_ready first)");
    }
    try {
        const graph::ImportedImage& image = graph.image(denoised);
        const uint32_t w = width_;
        const uint32_t h = height_;
        if (image.format != VK_FORMAT_R16G16B16A16_SFLOAT || !same_extent(image, w, h)) {
            Error error = make_error(ErrorCode::kInvalidArgument,
                                     "record_upload: the denoised image must be R16G16B16A16_SFLOAT and " +
                                         std::to_string(w) + "x" + std::to_string(h));
            report_error(error, false);
            cancel_job("bad upload image");
            return error;
        }
        if (mode_ == Mode::kGpu) {
            if (Status added = gpu_stage_->add_copy_result(graph, denoised); !added) {
                report_error(added.error(), false);
                cancel_job("GPU result copy not recorded");
                return added;
            }
            upload_recorded_ = true;
            return {};
        }
        const graph::BufferId buffer = graph.import_buffer("Denoise Staging Beauty", staging_->beauty.handle(),
                                                           staging_->beauty.size(), beauty_state_);
        graph.add_pass("Denoise Upload Host Write").use(buffer, graph::Use::kHostWrite);
        graph.add_pass("Denoise Upload")
            .use(buffer, graph::Use::kTransferSrc)
            .use(denoised, graph::Use::kTransferDst)
            .execute([w, h, src = staging_->beauty.handle(), dst = image.image](VkCommandBuffer cmd) {
                VkBufferImageCopy region{};
                region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
                region.imageExtent = {w, h, 1};
                vkCmdCopyBufferToImage(cmd, src, dst, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, &region);
            });
        upload_recorded_ = true;
        return {};
    } catch (const std::exception& e) {
        Error error = internal_error("record_upload", &e);
        report_error(error, false);
        cancel_job("record_upload failed");
        return error;
    }
}

Status Denoiser::record_upload(VkCommandBuffer cmd, VkImage denoised) {
    graph::RenderGraph& g = *direct_graph();
    graph::ResourceState state = graph::ready_for(graph::Use::kTransferDst);
    const graph::ImageId d = g.import_image(
        "Host Denoised", {denoised, VK_NULL_HANDLE, VK_FORMAT_R16G16B16A16_SFLOAT, VkExtent2D{width_, height_}}, state);
    HIMALAYA_TRY(record_upload(g, d));
    return execute_direct(cmd);
}

Status Denoiser::complete_upload() {
    if (state() != DenoiseState::kUploadPending || !upload_recorded_) {
        return make_error(ErrorCode::kInvalidOperation, std::string("complete_upload in state ") +
                                                            denoise_state_name(state()) + " without a recorded upload");
    }
    upload_release_ = ctx_->submitted_point();
    readback_recorded_ = upload_ready_ = upload_recorded_ = false;
    state_.store(DenoiseState::kIdle, std::memory_order_release);
    spdlog::debug("denoiser: upload of generation {} submitted (timeline {} / host {})", generation_,
                  upload_release_.own, upload_release_.host);
    return {};
}

void Denoiser::abort() {
    cancel_job("abort");
}

void Denoiser::cancel_stale(uint32_t current_generation) {
    if (state() != DenoiseState::kIdle && generation_ != current_generation) cancel_job("generation changed");
}

void Denoiser::on_resize(uint32_t width, uint32_t height) {
    if (width == width_ && height == height_) return;  // e.g. a present-mode change: keep everything
    cancel_job("resize");
    width_ = width;
    height_ = height;
}

void Denoiser::set_faults(const DenoiserFaults& faults) {
    options_.faults = faults;
}

void Denoiser::set_backend(const DenoiseBackendOptions& backend) {
    try {
        cancel_job("backend changed");
        auto slot = std::make_shared<BackendSlot>();
        slot->options = backend;
        slot->factory = options_.backend_factory;
        options_.backend = backend;
        backend_ = std::move(slot);  // the old backend dies with the last job that uses it
        drop_gpu_stage();
        consecutive_failures_ = 0;
        backoff_s_ = 0.0;
        backoff_until_s_ = 0.0;
    } catch (const std::exception& e) {
        report_error(internal_error("set_backend", &e), false);
    }
}

void Denoiser::stop_worker() {
    if (!worker_.joinable()) return;
    if (job_) job_->cancel.store(true, std::memory_order_release);
    worker_.request_stop();
    try {
        worker_.join();
    } catch (...) {
        worker_.detach();  // unreachable: join of a joinable thread from another thread
    }
}

void Denoiser::destroy() {
    if (destroyed_) return;
    destroyed_ = true;
    cancel_job("destroy");
    stop_worker();
    drop_gpu_stage();
    gpu_retired_.clear();  // waits for abandoned stage creations (they use the context)
    job_.reset();
    staging_.reset();  // deferred destruction: after every submission made so far
    backend_.reset();
    timeline_.reset();
    memory_bytes_.store(0);
    upload_release_ = {};
}

bool Denoiser::ensure_device() {
    for (auto it = gpu_retired_.begin(); it != gpu_retired_.end();) {  // forget finished abandoned creations
        it = it->wait_for(std::chrono::seconds(0)) == std::future_status::ready ? gpu_retired_.erase(it) : it + 1;
    }
    if (mode_ == Mode::kCpu || mode_ == Mode::kGpu) return true;
    const std::string& device = options_.backend.device;
    if (mode_ == Mode::kUndecided) {
        const bool cpu_device = ctx_->info().type == VK_PHYSICAL_DEVICE_TYPE_CPU;
        if (device == "cpu" || (device == "auto" && (cpu_device || !options_.gpu_stage_factory))) {
            mode_ = Mode::kCpu;
            return true;
        }
        if (!options_.gpu_stage_factory) {
            report_error(make_error(ErrorCode::kUnsupported,
                                    "denoise device gpu: this Denoiser has no GPU stage factory "
                                    "(DenoiserOptions::gpu_stage_factory)"),
                         true);
            return false;
        }
        GpuStageFactory factory = options_.gpu_stage_factory;
        DenoiseBackendOptions backend = options_.backend;
        rhi::Context* ctx = ctx_;
        const bool clean_aux = options_.clean_aux;
        gpu_creating_ = std::async(std::launch::async,
                                   [factory = std::move(factory), backend = std::move(backend), ctx,
                                    clean_aux]() -> Result<std::unique_ptr<GpuDenoiseStage>> {
                                       try {
                                           return factory(*ctx, backend, clean_aux);
                                       } catch (const std::exception& e) {
                                           return internal_error("GPU stage creation", &e);
                                       }
                                   });
        mode_ = Mode::kGpuCreating;
    }
    if (gpu_creating_.wait_for(std::chrono::seconds(0)) != std::future_status::ready) return false;
    Result<std::unique_ptr<GpuDenoiseStage>> created = gpu_creating_.get();
    if (created && *created) {
        gpu_stage_ = std::move(*created);
        mode_ = Mode::kGpu;
        staging_.reset();  // the CPU path's memory is not needed (a winding-down worker keeps its own)
        memory_bytes_.store(gpu_stage_->memory_bytes());
        spdlog::info("denoiser: {} on the GPU ({})", gpu_stage_->name(), gpu_stage_->detail());
        return true;
    }
    const Error error =
        created ? make_error(ErrorCode::kInternal, "GPU stage factory returned nothing") : created.error();
    if (device == "auto" && error.code == ErrorCode::kUnsupported) {
        spdlog::info("denoiser: '{}' runs on the CPU ({})", options_.backend.name, error.message);
        mode_ = Mode::kCpu;
        return true;
    }
    mode_ = Mode::kUndecided;  // tried again after the backoff
    Error e = error;
    e.message = "cannot create the GPU denoiser '" + options_.backend.name + "': " + e.message;
    report_error(e, true);
    return false;
}

void Denoiser::poll_gpu_job() {
    const VkResult injected = options_.faults.readback_wait_result;
    const VkResult r = injected != VK_SUCCESS ? injected : timeline_.wait(gpu_wait_value_, 0);
    if (r == VK_TIMEOUT) {
        if (ms_between(gpu_launched_, Clock::now()) < options_.readback_timeout_s * 1000.0) return;
        Error e = make_error(ErrorCode::kVulkanError, "the frame recording the GPU denoise did not complete within " +
                                                          std::to_string(options_.readback_timeout_s) +
                                                          " s (never submitted, or the GPU hangs); job dropped");
        e.vk_result = VK_TIMEOUT;
        report_error(e, true);
        cancel_job("GPU denoise timed out");
        drop_gpu_stage();  // its memory may still be written by a late GPU: deferred, fresh next time
        return;
    }
    if (r != VK_SUCCESS) {
        report_error(vk_error("vkWaitSemaphores (GPU denoise)", r), true);
        cancel_job("GPU denoise failed");
        drop_gpu_stage();
        return;
    }
    DenoiseTimings t;
    t.filter_ms = gpu_stage_->last_gpu_ms();
    t.total_ms = ms_between(gpu_launched_, Clock::now());
    t.sample_count = sample_count_;
    t.width = width_;
    t.height = height_;
    {
        const std::lock_guard lock(info_mutex_);
        timings_ = t;
        last_error_.clear();
    }
    consecutive_failures_ = 0;
    backoff_s_ = 0.0;
    backoff_until_s_ = 0.0;
    progress_.store(1.0f, std::memory_order_relaxed);
    state_.store(DenoiseState::kUploadPending, std::memory_order_release);
}

void Denoiser::drop_gpu_stage() {
    gpu_stage_.reset();  // its memory goes through the context's deferred destruction
    if (gpu_creating_.valid()) gpu_retired_.push_back(std::move(gpu_creating_));
    memory_bytes_.store(staging_ ? staging_->bytes() : 0);
    mode_ = Mode::kUndecided;
}

void Denoiser::release_memory() {
    cancel_job("memory released");
    drop_gpu_stage();
    staging_.reset();  // a worker winding down keeps its own reference
    memory_bytes_.store(0);
}

std::string_view Denoiser::device() const {
    return mode_ == Mode::kCpu ? "cpu" : mode_ == Mode::kGpu ? "gpu" : "";
}

std::string Denoiser::gpu_detail() const {
    return gpu_stage_ ? std::string(gpu_stage_->name()) + ", " + gpu_stage_->detail() : std::string();
}

}  // namespace himalaya::denoise

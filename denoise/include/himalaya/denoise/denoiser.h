#pragma once
// The asynchronous Denoiser of the seed, done right (reference-himalaya.md §1.2, §6).
//
// State machine (one atomic, release stores / acquire loads):
//   Idle --request_denoise--> ReadbackPending --launch_processing--> Processing
//   Processing --worker succeeds--> UploadPending --poll_upload_ready(true) + complete_upload--> Idle
//   Processing --worker fails / is cancelled--> Idle;  UploadPending --stale generation--> Idle
//   abort() / on_resize() / destroy() / cancel_stale() / set_backend(), and poll_upload_ready() with
//   another generation: any state --> Idle (work in flight cancelled)
//
// Frame protocol (main thread):
//   1. if want && state()==Idle: request_denoise(generation, samples); record the readback pass
//      (record_readback) into this frame's graph or command buffer; signal = launch_processing();
//      add signal->submit_info() to this frame's vkQueueSubmit2 signal list (stage ALL_COMMANDS).
//   2. each frame: if poll_upload_ready(current_generation): record the upload pass
//      (record_upload) whose copy fills the denoised image; after submitting that frame, call
//      complete_upload() — the result counts as shown once that submission is made; the denoiser
//      keeps the staging memory untouched until that frame's Context::submitted_point() is reached
//      (the Context timeline for frames submitted with Context::submit, the host timeline for
//      host frames announced with Context::begin_host_submission).
//   Calls out of this order change nothing and return ErrorCode::kInvalidOperation.
//
// Recording into a host command buffer (no render graph): record_readback(cmd, ...) needs the three
// images in VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL with the host's writes made visible to
// VK_PIPELINE_STAGE_2_ALL_TRANSFER_BIT / VK_ACCESS_2_TRANSFER_READ_BIT by a barrier the host
// records before; they stay in that layout (a later write by the host needs an execution
// dependency on ALL_TRANSFER). record_upload(cmd, image) needs the denoised image in
// VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL with earlier accesses finished (host barrier before), and
// leaves it there written by ALL_TRANSFER / TRANSFER_WRITE: the host's barrier after makes it
// visible to its reads (e.g. FRAGMENT_SHADER / SHADER_SAMPLED_READ, SHADER_READ_ONLY_OPTIMAL).
// The barriers on the staging buffers (transfer -> host read, host write -> transfer) are ours.
//
// Staging memory (VMA, persistently mapped, GpuToCpu): beauty RGBA32F (16 B/px) and albedo/normal
// RGBA16F (8 B/px each) readback buffers: 32 B/px, ≈ 63 MiB at 1920x1080 (253 MiB at 3840x2160).
// There is no separate upload buffer: the backend filters in place (its output aliases the color
// view exactly, as DenoiseRequest allows), then the worker converts the RGBA32F result to RGBA16F
// in place into the first half of the beauty buffer (front to back: pixel i's 8 bytes overwrite
// only pixels <= i/2, already read), which the upload pass copies into the R16G16B16A16_SFLOAT
// denoised image. No private buffer; backend scratch (e.g. atrous ≈ 56 B/px) is not counted.
// Allocated on the first request, not at creation; reallocated only when the extent changes.
// vmaInvalidateAllocation after the GPU readback, vmaFlushAllocation before the upload copy.
//
// GPU backends (backend.device "gpu", or "auto" on a GPU whose backend has a GPU stage): the same
// states and calls, but record_readback records the stage's denoise passes into that frame (no
// staging memory, no worker thread), poll_upload_ready moves Processing -> UploadPending once the
// timeline shows that frame completed (never waits; a frame that does not complete within
// readback_timeout_s fails the job), and record_upload records the copy of the stage's result.
// The stage is created on a helper thread on the first request (request_denoise returns false
// until it exists). Cancellation only forgets the job: its passes still run, into the stage's
// memory, ordered before the next job's by the graph's resource states.
//
// Threading: every public function is main-thread only except state(), last_timings(),
// last_error(), error_count(), memory_bytes() and progress(), which any thread may call. At most one
// worker (std::jthread) exists at a time. It touches only its Job (the staging buffers and the
// backend slot it was launched with, its cancel flag, its result fields), the atomics, the
// Denoiser's timeline semaphore (wait only) and, under info_mutex_, the timings. The main thread
// does not touch a Job's staging memory or backend while its worker runs (a new cycle starts only
// after the previous worker has finished and been joined: the join orders the hand-over).
// Ordering: the worker writes the result into the staging memory, flushes it, then publishes it
// with a release compare-exchange Processing -> UploadPending; poll_upload_ready() acquires the
// state before the upload is recorded. A job's error is published by the release store of
// Job::finished (and the join); its timings under info_mutex_ with that compare-exchange.
// Cancellation (abort, cancel_stale, on_resize, set_backend) never waits: it sets the job's cancel
// flag, requests stop and returns; the worker polls both between steps (and the backend polls the
// flag inside its steps) and exits promptly; request_denoise() returns false until it has.
// destroy() joins, so it blocks for at most one backend step or one 5 ms semaphore-wait slice.
#include <himalaya/denoise/denoise_backend.h>
#include <himalaya/denoise/gpu_denoise_stage.h>
#include <himalaya/graph/render_graph.h>
#include <himalaya/rhi/buffer.h>
#include <himalaya/rhi/commands.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <future>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace himalaya::denoise {

enum class DenoiseState : uint8_t { kIdle, kReadbackPending, kProcessing, kUploadPending };
[[nodiscard]] const char* denoise_state_name(DenoiseState state);

// End-to-end timings of the last completed job, in milliseconds.
struct DenoiseTimings {
    double readback_wait_ms = 0.0;  // launch → GPU readback complete (timeline reached)
    double filter_ms = 0.0;         // backend run
    double upload_ms = 0.0;         // writing the upload buffer (conversion to RGBA16F + flush)
    double total_ms = 0.0;          // launch → result ready for upload
    uint32_t sample_count = 0;      // samples contained in the denoised image
    uint32_t width = 0;
    uint32_t height = 0;
};

// Test seam: faults the engine injects at fixed points, so tests reach every failure path on
// purpose rather than by luck. All off by default; hosts leave them so.
struct DenoiserFaults {
    // request_denoise fails to allocate the staging buffers (kOutOfMemory, as VMA would).
    bool fail_staging_allocation = false;
    // Not VK_SUCCESS: the worker's wait for the readback returns this (e.g. VK_ERROR_DEVICE_LOST,
    // what a wait reports after a submit lost the device) instead of waiting.
    VkResult readback_wait_result = VK_SUCCESS;
    bool operator==(const DenoiserFaults&) const = default;
};

struct DenoiserOptions {
    DenoiseBackendOptions backend;  // which backend; created lazily on the first job
    bool clean_aux = true;          // the path tracer's albedo/normal are accumulated (noise-free)
    // After a backend failure, no new request is accepted for this long (backoff), doubling on
    // each consecutive failure up to 30 s.
    double failure_backoff_s = 1.0;
    // The worker waits at most this long for the frame that records the readback to complete (a
    // frame never submitted, or a hung GPU); then the job fails with kVulkanError (VK_TIMEOUT)
    // instead of waiting forever.
    double readback_timeout_s = 10.0;
    DenoiserFaults faults;  // test seam, see DenoiserFaults
    // Required: makes the backend of the first job after creation or set_backend(), on the worker
    // thread, from `backend` (denoise::create_denoise_backend knows every backend by name; a host
    // can plug in one backend's create function or its own DenoiseBackend; tests inject
    // controllable ones). A failure counts as a worker error (reported at the next poll, backs
    // off). Must be callable from any thread. Empty: Denoiser::create fails with kInvalidArgument.
    BackendFactory backend_factory;
    // Makes the GPU stage of a backend for backend.device "gpu" or "auto" (denoise_gpu's
    // create_gpu_denoise_stage; see gpu_denoise_stage.h). Empty: "gpu" fails (reported like a
    // worker error), "auto" runs on the CPU.
    GpuStageFactory gpu_stage_factory;
};

// What launch_processing returns: put it in this frame's vkQueueSubmit2 signal list.
struct TimelineSignal {
    VkSemaphore semaphore = VK_NULL_HANDLE;
    uint64_t value = 0;
    [[nodiscard]] VkSemaphoreSubmitInfo submit_info() const;
};

class Denoiser {
public:
    [[nodiscard]] static Result<std::unique_ptr<Denoiser>> create(rhi::Context& ctx, const DenoiserOptions& options);
    ~Denoiser();  // = destroy()
    Denoiser(const Denoiser&) = delete;
    Denoiser& operator=(const Denoiser&) = delete;

    // Starts a cycle for the image of accumulation `generation` holding `sample_count` samples.
    // Pre: state() == kIdle, no cancelled worker still winding down, not backing off, and the last
    // upload frame completed (returns false otherwise, changing nothing). Allocates (or resizes)
    // the staging buffers for width x height; failing that (out of memory) is reported like a
    // worker error (last_error, error_count, backoff) and returns false. Error: empty extent,
    // after destroy().
    [[nodiscard]] Result<bool> request_denoise(uint32_t generation, uint32_t sample_count, uint32_t width,
                                               uint32_t height);

    // Records the readback pass "Denoise Readback" (copies of the three images into the staging
    // buffers, then the host-read barrier). Pre: kReadbackPending (else kInvalidOperation). The
    // images must be the width x height given to request_denoise, formats RGBA32F / RGBA16F /
    // RGBA16F (else kInvalidArgument and the cycle is dropped).
    [[nodiscard]] Status record_readback(graph::RenderGraph& graph, graph::ImageId beauty, graph::ImageId albedo,
                                         graph::ImageId normal);
    // The same into a host command buffer (layouts and barriers: see the header comment).
    [[nodiscard]] Status record_readback(VkCommandBuffer cmd, VkImage beauty, VkImage albedo, VkImage normal);

    // Pre: kReadbackPending and the readback recorded in the frame about to be submitted (else
    // kInvalidOperation). Starts the worker, which waits (in short slices) for the returned
    // signal. State → kProcessing. A failure to start the thread drops the cycle (→ kIdle).
    [[nodiscard]] Result<TimelineSignal> launch_processing();

    // True when a result for `current_generation` is ready to upload (state stays kUploadPending).
    // A result of another generation is discarded (→ kIdle), a job of another generation still
    // processing is cancelled. Also reports worker errors: call last_error() when it changes.
    [[nodiscard]] bool poll_upload_ready(uint32_t current_generation);

    // Records the upload pass "Denoise Upload" (host-write → copy of the result in the beauty
    // staging buffer into `denoised`, an R16G16B16A16_SFLOAT image with TRANSFER_DST usage, same
    // extent). Pre: poll_upload_ready returned true (else kInvalidOperation).
    [[nodiscard]] Status record_upload(graph::RenderGraph& graph, graph::ImageId denoised);
    // The same into a host command buffer (layouts and barriers: see the header comment).
    [[nodiscard]] Status record_upload(VkCommandBuffer cmd, VkImage denoised);

    // After submitting the upload frame (Context::submit, or the host's submit of a frame announced
    // with Context::begin_host_submission): the staging buffers may be reused once that frame's
    // Context::submitted_point() is reached; request_denoise returns false until then.
    // State → kIdle. Pre: the upload was recorded (else kInvalidOperation).
    [[nodiscard]] Status complete_upload();

    // Cancel the job in flight (if any) and return to kIdle; never blocks on a running filter
    // (the worker is told to stop and winds down on its own; see worker_running()).
    void abort();
    // The accumulation generation changed: cancels work for any other generation (cheap when idle).
    void cancel_stale(uint32_t current_generation);
    // New extent: cancels work; staging is reallocated on the next request only if the extent
    // really differs. The same extent as before (e.g. a present-mode change) is a no-op.
    void on_resize(uint32_t width, uint32_t height);
    // Stops the worker and frees everything; idempotent.
    void destroy();

    [[nodiscard]] DenoiseState state() const { return state_.load(std::memory_order_acquire); }
    [[nodiscard]] DenoiseTimings last_timings() const;
    // Empty when the last job succeeded; else the worker's error (kept until the next success).
    [[nodiscard]] std::string last_error() const;
    // Number of errors reported so far (a UI logs/shows each once).
    [[nodiscard]] uint32_t error_count() const { return error_count_.load(); }
    [[nodiscard]] uint64_t memory_bytes() const { return memory_bytes_.load(); }
    [[nodiscard]] uint32_t requested_generation() const { return generation_; }
    [[nodiscard]] uint32_t requested_sample_count() const { return sample_count_; }
    [[nodiscard]] const DenoiserOptions& options() const { return options_; }
    // Changes the backend (takes effect for the next job; cancels the current one). The new backend
    // is created lazily; the failure backoff is reset (it belonged to the old backend).
    void set_backend(const DenoiseBackendOptions& backend);
    // Test seam: replaces DenoiserOptions::faults; takes effect from the next request (a running
    // job keeps the faults it was launched with).
    void set_faults(const DenoiserFaults& faults);

    // Progress of the last job as reported by its backend, 0..1 (reset to 0 by a new request).
    [[nodiscard]] float progress() const { return progress_.load(std::memory_order_relaxed); }
    // True while a worker thread exists that has not finished (also a cancelled one winding down;
    // request_denoise returns false until it has). Main thread.
    [[nodiscard]] bool worker_running() const;
    // Length of the current failure backoff in seconds (0 when the last job did not fail). Main thread.
    [[nodiscard]] double backoff_s() const { return backoff_s_; }
    // How many times the staging buffers were (re)allocated: once per real extent change. Main thread.
    [[nodiscard]] uint32_t staging_allocation_count() const { return staging_allocations_; }
    // Cancels the job in flight and frees the staging memory and the GPU stage (denoising turned
    // off); the next request allocates again. Main thread.
    void release_memory();
    // Where the current backend runs: "cpu", "gpu", or "" until the first request decided it (and
    // while its GPU stage is being created). Main thread.
    [[nodiscard]] std::string_view device() const;
    // The GPU stage's name and detail (device, weights) once created, else empty. Main thread.
    [[nodiscard]] std::string gpu_detail() const;

    struct Job;          // shared with the worker
    struct Staging;      // the three mapped readback buffers of one extent
    struct BackendSlot;  // the options and lazily created backend; used by one worker at a time

private:
    explicit Denoiser(rhi::Context& ctx, const DenoiserOptions& options) : ctx_(&ctx), options_(options) {}
    [[nodiscard]] Status ensure_staging(uint32_t width, uint32_t height);
    // The graph the command-buffer overloads record through (reset on each call), and its execution.
    [[nodiscard]] graph::RenderGraph* direct_graph();
    [[nodiscard]] Status execute_direct(VkCommandBuffer cmd);
    void stop_worker();
    // Cancels the job in flight without waiting and returns to kIdle.
    void cancel_job(const char* why);
    // Joins a finished worker and reports its error (log once, count, back off). Never blocks on a
    // running worker.
    void reap_worker();
    // Keeps, counts and logs (once) an error; `back_off` starts or doubles the failure backoff.
    void report_error(const Error& error, bool back_off);
    // GPU mode: decides the device for the current backend, creates the stage; true when ready.
    [[nodiscard]] bool ensure_device();
    // GPU mode: Processing -> UploadPending once the job's frame completed (or the job fails).
    void poll_gpu_job();
    void drop_gpu_stage();

    enum class Mode : uint8_t { kUndecided, kCpu, kGpuCreating, kGpu };

    rhi::Context* ctx_;
    DenoiserOptions options_;
    rhi::TimelineSemaphore timeline_;
    uint64_t timeline_value_ = 0;
    std::atomic<DenoiseState> state_{DenoiseState::kIdle};
    std::shared_ptr<Job> job_;          // staging + backend + cancel flag of the current cycle
    std::shared_ptr<Staging> staging_;  // kept across cycles; replaced on a real extent change
    std::shared_ptr<BackendSlot> backend_;
    std::jthread worker_;
    std::unique_ptr<graph::RenderGraph> direct_graph_;
    uint32_t generation_ = 0;
    uint32_t sample_count_ = 0;
    uint32_t width_ = 0;
    uint32_t height_ = 0;
    graph::ResourceState beauty_state_, albedo_state_, normal_state_;
    std::atomic<uint32_t> error_count_{0};
    std::atomic<uint64_t> memory_bytes_{0};
    mutable std::mutex info_mutex_;
    DenoiseTimings timings_;
    std::string last_error_;
    double backoff_until_s_ = 0.0;
    double backoff_s_ = 0.0;
    rhi::SubmissionPoint upload_release_;  // reached: the staging memory is free again
    uint32_t consecutive_failures_ = 0;
    uint32_t staging_allocations_ = 0;
    bool readback_recorded_ = false;  // record_readback ran in this cycle
    bool upload_ready_ = false;       // poll_upload_ready returned true in this cycle
    bool upload_recorded_ = false;    // record_upload ran in this cycle
    bool destroyed_ = false;
    std::atomic<float> progress_{0.0f};
    // GPU backends (main thread only).
    Mode mode_ = Mode::kUndecided;
    std::unique_ptr<GpuDenoiseStage> gpu_stage_;
    std::future<Result<std::unique_ptr<GpuDenoiseStage>>> gpu_creating_;
    std::vector<std::future<Result<std::unique_ptr<GpuDenoiseStage>>>> gpu_retired_;  // abandoned creations
    uint64_t gpu_wait_value_ = 0;
    std::chrono::steady_clock::time_point gpu_launched_;
};

}  // namespace himalaya::denoise

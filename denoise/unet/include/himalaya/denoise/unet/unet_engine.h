#pragma once
// Runs a UnetNetwork on one tile tensor with oneDNN (fp32, CPU engine, OpenMP threads). Primitives
// and the activation arena are built once per tile size; activations share one arena planned from
// their lifetimes.
//
// Threading: one thread at a time per engine. The OpenMP thread count is that of the calling thread
// (set_unet_threads).
#include <himalaya/denoise/unet/unet_network.h>

#include <functional>
#include <memory>
#include <span>
#include <string>

namespace himalaya::denoise {

// Wall time of one step of a run: a conv (label = its tensor prefix, e.g. "enc_conv0"), "pool",
// "upsample", "concat" or "reorder" (a layout change oneDNN asked for), with the conv's FLOPs.
struct UnetStepTiming {
    std::string label;
    double seconds = 0.0;
    double flops = 0.0;
};

// The thread count that `threads` means (0 = all hardware threads, at least 1).
[[nodiscard]] uint32_t unet_thread_count(uint32_t threads);

// Sets the number of OpenMP threads that oneDNN uses for calls made from this thread (0 = all
// hardware threads).
void set_unet_threads(uint32_t threads);

// The activation layout of the convolutions. kAuto: oneDNN's choice per conv from the shapes
// (channel-blocked nChw8c / nChw16c on AVX2, NHWC on some AVX-512 hosts, where each concat then
// runs as a step); HIMALAYA_UNET_LAYOUT=blocked makes kAuto kBlocked. kBlocked: nChw16c (or nChw8c)
// wherever this ISA has a non-reference kernel for it, so every concat of OIDN's networks runs in
// place (docs/unet.md, "Compute").
enum class UnetLayout { kAuto, kBlocked };

class UnetEngine {
public:
    // Builds the primitives for a tile tensor of width x height (multiples of 16). kInvalidArgument
    // for a bad size, kInternal (with oneDNN's message) when oneDNN refuses.
    [[nodiscard]] static Result<std::unique_ptr<UnetEngine>> create(std::shared_ptr<const UnetNetwork> network,
                                                                    uint32_t width, uint32_t height,
                                                                    UnetLayout layout = UnetLayout::kAuto);
    // Bytes create() would allocate for this size (activation arena + oneDNN scratchpads), without
    // building any primitive; used by the tiling memory cap.
    [[nodiscard]] static Result<uint64_t> estimate_bytes(const UnetNetwork& network, uint32_t width, uint32_t height,
                                                         UnetLayout layout = UnetLayout::kAuto);
    ~UnetEngine();
    UnetEngine(const UnetEngine&) = delete;
    UnetEngine& operator=(const UnetEngine&) = delete;

    [[nodiscard]] uint32_t width() const;
    [[nodiscard]] uint32_t height() const;
    [[nodiscard]] const UnetNetwork& network() const;
    // The encoded input, planar C x H x W fp32. Its contents are undefined after run(): write every
    // element (zeros included) before each run.
    [[nodiscard]] std::span<float> input();
    // The network output (3 x H x W, planar), valid after a successful run().
    [[nodiscard]] std::span<const float> output() const;
    // Bytes held by the activation arena.
    [[nodiscard]] uint64_t arena_bytes() const;
    // Per step of the last run(), in program order (zeros before the first; a cancelled run leaves
    // the steps it did not reach at zero).
    [[nodiscard]] std::span<const UnetStepTiming> step_timings() const;
    // Runs every op in order. After each one, `step` gets the fraction of the FLOPs done so far; if
    // it returns false the run stops with kCancelled. Never throws.
    [[nodiscard]] Status run(const std::function<bool(double)>& step);

private:
    struct Impl;
    explicit UnetEngine(std::unique_ptr<Impl> impl);
    std::unique_ptr<Impl> impl_;
};

}  // namespace himalaya::denoise

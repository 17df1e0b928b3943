#pragma once
// The "unet" DenoiseBackend: OIDN's RT filter (transforms, weights choice, tiling) around a
// UnetEngine. create_unet_backend() (unet_backend.h) builds one from DenoiseBackendOptions; tests
// and benchmarks may build one directly to reach the extra settings.
//
// Threading: like every DenoiseBackend, one thread at a time; DenoiseControl::cancel from any thread.
// The oneDNN thread count applies to the thread that calls denoise().
#include <himalaya/denoise/denoise_backend.h>
#include <himalaya/denoise/unet/unet_engine.h>
#include <himalaya/denoise/unet/unet_tiling.h>
#include <himalaya/denoise/unet/unet_weights.h>

#include <filesystem>
#include <memory>
#include <vector>

namespace himalaya::denoise {

struct UnetDenoiserOptions {
    std::filesystem::path weights;  // a .tza file, or a folder of OIDN weight files
    DenoiseQuality quality = DenoiseQuality::kHigh;
    uint32_t threads = 0;                   // oneDNN threads; 0 = all hardware threads
    size_t max_memory_mb = 0;               // 0: OIDN's default 2160x2160-px tile cap; else a memory budget
    uint32_t min_tile = 0;                  // 0: OIDN's rule (768 px); tests lower it to tile small images
    UnetLayout layout = UnetLayout::kAuto;  // the convs' activation layout (unet_engine.h)
};

class UnetDenoiser final : public DenoiseBackend {
public:
    // Checks the weights path: a file is loaded now (its errors surface here); a folder is only
    // checked to exist, the file in it is chosen per request. kNotFound names what is missing.
    [[nodiscard]] static Result<std::unique_ptr<UnetDenoiser>> create(UnetDenoiserOptions options);

    [[nodiscard]] std::string_view name() const override { return "unet"; }
    // Denoises as OIDN's RT filter does; kInvalidArgument when the weights' input channels do not
    // match the request's images, kNotFound when a weights folder lacks the file needed.
    [[nodiscard]] Status denoise(const DenoiseRequest& request, const DenoiseControl& control) override;
    // kInvalidArgument when the weights file takes another input set, kNotFound when a weights
    // folder lacks the file for it (as denoise() would fail).
    [[nodiscard]] Status check_inputs(bool albedo, bool normal) const override;
    // FLOPs of the convolutions actually run for width x height (every tile, overlaps included),
    // for the weights file given or the one used last; 0 before a folder's first request.
    [[nodiscard]] double flops(uint32_t width, uint32_t height) const override;
    // "weights <file>" of the last request (or of the weights file given).
    [[nodiscard]] std::string detail() const override {
        return network_path_.empty() ? std::string() : "weights " + network_path_.string();
    }

    // The tile plan this backend uses for `network` on an image of width x height.
    [[nodiscard]] UnetTilePlan plan(const UnetNetwork& network, uint32_t width, uint32_t height) const;
    // The network of the last request (or of the weights file), or null.
    [[nodiscard]] const UnetNetwork* network() const { return network_.get(); }
    // Tiles the last denoise() ran.
    [[nodiscard]] size_t last_tile_count() const { return last_tile_count_; }
    // Where the last successful denoise() spent its time: "input" (encoding the request into the
    // tile tensor), each engine step summed over the tiles (UnetStepTiming), then "output"
    // (decoding into the request's output). Empty before the first.
    [[nodiscard]] const std::vector<UnetStepTiming>& last_timings() const { return last_timings_; }

private:
    explicit UnetDenoiser(UnetDenoiserOptions options) : options_(std::move(options)) {}
    [[nodiscard]] Result<std::shared_ptr<const UnetNetwork>> network_for(const DenoiseRequest& request);
    [[nodiscard]] Status run(const DenoiseRequest& request, const DenoiseControl& control);

    UnetDenoiserOptions options_;
    bool folder_ = false;
    std::shared_ptr<const UnetNetwork> network_;
    std::filesystem::path network_path_;
    std::unique_ptr<UnetEngine> engine_;
    size_t last_tile_count_ = 0;
    std::vector<UnetStepTiming> last_timings_;
};

}  // namespace himalaya::denoise

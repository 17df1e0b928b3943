#include <himalaya/denoise/unet/unet_denoiser.h>

#include <himalaya/denoise/unet/unet_transforms.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <new>
#include <thread>
#include <vector>

namespace himalaya::denoise {
namespace {

std::string channels_text(uint32_t channels) {
    return channels == 9   ? "9 (color + albedo + normal)"
           : channels == 6 ? "6 (color + albedo)"
           : channels == 3 ? "3 (color)"
                           : std::to_string(channels);
}

// kInvalidArgument naming the weights when `network` takes another channel count than `features`.
Status channels_match(const UnetNetwork& network, const std::filesystem::path& path, const UnetFeatures& features) {
    if (network.input_channels() == features.channels()) return {};
    return make_error(ErrorCode::kInvalidArgument, "unet: weights " + path.string() + " take " +
                                                       channels_text(network.input_channels()) +
                                                       " input channels but the request has " + features.describe() +
                                                       " (" + std::to_string(features.channels()) + ")");
}

// Runs fn(first, end) over the rows [0, rows) in contiguous pieces on up to `threads` threads (the
// calling one takes the first piece), a piece being at least kMinPixels of `width`-pixel rows so
// that small tiles stay on one thread. fn must not throw. The transforms around the network are
// one pass over the tile each; on one thread they would cap the speed-up of the threaded convs.
template <class F>
void for_row_pieces(uint32_t rows, uint32_t width, uint32_t threads, const F& fn) {
    constexpr uint64_t kMinPixels = uint64_t(64) << 10;
    const uint64_t most = std::max<uint64_t>(1, uint64_t(rows) * width / kMinPixels);
    const uint32_t pieces = uint32_t(std::min<uint64_t>({threads, most, std::max(rows, 1u)}));
    const auto bound = [&](uint32_t k) { return uint32_t(uint64_t(rows) * k / pieces); };
    std::vector<std::jthread> workers;
    workers.reserve(pieces - 1);
    for (uint32_t k = 1; k < pieces; ++k) workers.emplace_back([&, k] { fn(bound(k), bound(k + 1)); });
    fn(0u, bound(1));
}

}  // namespace

Result<std::unique_ptr<UnetDenoiser>> UnetDenoiser::create(UnetDenoiserOptions options) {
    std::error_code ec;
    if (options.weights.empty()) {
        return make_error(ErrorCode::kNotFound,
                          "unet: no weights given (set a .tza file or a folder of OIDN "
                          "weights with --weights or HIMALAYA_WEIGHTS)");
    }
    if (!std::filesystem::exists(options.weights, ec)) {
        return make_error(ErrorCode::kNotFound, "unet: weights " + options.weights.string() + " do not exist");
    }
    std::unique_ptr<UnetDenoiser> denoiser(new UnetDenoiser(std::move(options)));
    const std::filesystem::path& weights = denoiser->options_.weights;
    denoiser->folder_ = std::filesystem::is_directory(weights, ec);
    if (!denoiser->folder_) {
        auto network = UnetNetwork::load(weights);
        if (!network) return network.error();
        denoiser->network_ = std::make_shared<const UnetNetwork>(std::move(*network));
        denoiser->network_path_ = weights;
    }
    return denoiser;
}

Result<std::shared_ptr<const UnetNetwork>> UnetDenoiser::network_for(const DenoiseRequest& request) {
    const UnetFeatures features = UnetFeatures::of(request);
    if (folder_) {
        auto path = find_unet_weights(options_.weights, features, options_.quality);
        if (!path) return path.error();
        if (!network_ || *path != network_path_) {
            auto network = UnetNetwork::load(*path);
            if (!network) return network.error();
            network_ = std::make_shared<const UnetNetwork>(std::move(*network));
            network_path_ = *path;
            engine_.reset();
        }
    } else {
        auto names = unet_weight_candidates(features, options_.quality);  // rejects normal without albedo
        if (!names) return names.error();
    }
    HIMALAYA_TRY(channels_match(*network_, network_path_, features));
    return network_;
}

Status UnetDenoiser::check_inputs(bool albedo, bool normal) const {
    UnetFeatures features;
    features.albedo = albedo;
    features.normal = normal;
    features.clean_aux = true;
    if (folder_) {
        auto path = find_unet_weights(options_.weights, features, options_.quality);
        if (!path) return path.error();
        return {};
    }
    auto names = unet_weight_candidates(features, options_.quality);  // rejects normal without albedo
    if (!names) return names.error();
    return channels_match(*network_, network_path_, features);
}

UnetTilePlan UnetDenoiser::plan(const UnetNetwork& network, uint32_t width, uint32_t height) const {
    UnetTileRules rules;
    rules.overlap = network.tile_overlap();
    rules.min_tile = options_.min_tile;
    if (options_.max_memory_mb > 0) {
        rules.max_pixels = 0;
        const uint64_t budget = uint64_t(options_.max_memory_mb) << 20;
        // Packed weights and the fp32 copy, plus the activation arena of that tile size.
        rules.fits = [&network, budget, layout = options_.layout](uint32_t w, uint32_t h) {
            auto bytes = UnetEngine::estimate_bytes(network, w, h, layout);
            return bytes && 2 * network.weight_bytes() + *bytes <= budget;
        };
    }
    return plan_unet_tiles(width, height, rules);
}

double UnetDenoiser::flops(uint32_t width, uint32_t height) const {
    if (!network_ || width == 0 || height == 0) return 0.0;
    const UnetTilePlan p = plan(*network_, width, height);
    return double(p.tiles.size()) * network_->flops(p.tile_width, p.tile_height);
}

Status UnetDenoiser::denoise(const DenoiseRequest& request, const DenoiseControl& control) {
    try {
        return run(request, control);
    } catch (const std::bad_alloc&) {
        return make_error(ErrorCode::kInternal, "unet: out of memory; set a lower max_memory_mb");
    } catch (const std::exception& e) {
        return exception_error("unet", &e);
    }
}

Status UnetDenoiser::run(const DenoiseRequest& request, const DenoiseControl& control) {
    last_tile_count_ = 0;
    HIMALAYA_TRY(validate_request(request));
    if (control.cancelled()) return make_error(ErrorCode::kCancelled, "unet: denoising cancelled");
    auto network = network_for(request);
    if (!network) return network.error();
    const UnetNetwork& net = **network;
    set_unet_threads(options_.threads);

    const uint32_t width = request.color.width;
    const uint32_t height = request.color.height;
    const ColorTransform color = ColorTransform::for_request(request);  // exposure over the whole image
    const UnetTilePlan tiles = plan(net, width, height);
    if (!engine_ || &engine_->network() != &net || engine_->width() != tiles.tile_width ||
        engine_->height() != tiles.tile_height) {
        engine_.reset();
        auto engine = UnetEngine::create(*network, tiles.tile_width, tiles.tile_height, options_.layout);
        if (!engine) return engine.error();
        engine_ = std::move(*engine);
    }

    // With several tiles, an output aliasing an input would feed later tiles denoised pixels
    // (validate_request allows only exact aliasing, so comparing data pointers suffices).
    const void* out_data = request.output.data;
    const bool aliased = tiles.tiles.size() > 1 && (out_data == request.color.data || out_data == request.albedo.data ||
                                                    out_data == request.normal.data);
    std::vector<float> staging(aliased ? size_t(width) * height * 3 : 0);

    const uint32_t tw = tiles.tile_width;
    const uint32_t th = tiles.tile_height;
    const size_t plane = size_t(tw) * th;
    const double tile_share = 1.0 / double(tiles.tiles.size());
    std::atomic<bool> non_finite = false;
    const uint32_t threads = unet_thread_count(options_.threads);
    // Timings of this request: "input" (encoding into the tile), the engine's steps, "output".
    std::vector<UnetStepTiming> timings{{"input", 0.0, 0.0}};
    for (const UnetStepTiming& t : engine_->step_timings()) timings.push_back({t.label, 0.0, 0.0});
    timings.push_back({"output", 0.0, 0.0});
    using Clock = std::chrono::steady_clock;
    auto since = [](Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); };
    for (size_t k = 0; k < tiles.tiles.size(); ++k) {
        if (control.cancelled()) return make_error(ErrorCode::kCancelled, "unet: denoising cancelled");
        const UnetTile& tile = tiles.tiles[k];
        auto t0 = Clock::now();
        const std::span<float> in = engine_->input();
        // Each piece zeroes its rows of the tensor (padding included), then encodes the image rows
        // that land in them.
        for_row_pieces(th, tw, threads, [&](uint32_t first, uint32_t end) {
            for (uint32_t c = 0; c < net.input_channels(); ++c)
                std::fill(in.begin() + ptrdiff_t(c * plane + size_t(first) * tw),
                          in.begin() + ptrdiff_t(c * plane + size_t(end) * tw), 0.0f);
            const uint32_t lo = std::max(first, tile.tensor_y);
            const uint32_t hi = std::min(end, tile.tensor_y + tile.in_height);
            for (uint32_t r = lo; r < hi; ++r) {
                const uint32_t iy = tile.in_y + (r - tile.tensor_y);
                const size_t row = size_t(r) * tw + tile.tensor_x;
                for (uint32_t x = 0; x < tile.in_width; ++x) {
                    const uint32_t ix = tile.in_x + x;
                    for (uint32_t c = 0; c < 3; ++c) {
                        in[c * plane + row + x] = color.encode(request.color.load(ix, iy, c));
                        if (request.albedo.data)
                            in[(3 + c) * plane + row + x] = encode_albedo(request.albedo.load(ix, iy, c));
                        if (request.normal.data)
                            in[(6 + c) * plane + row + x] = encode_normal(request.normal.load(ix, iy, c));
                    }
                }
            }
        });
        timings.front().seconds += since(t0);
        HIMALAYA_TRY(engine_->run([&](double fraction) {
            control.report(float((double(k) + fraction) * tile_share));
            return !control.cancelled();
        }));
        const std::span<const UnetStepTiming> steps = engine_->step_timings();
        for (size_t i = 0; i < steps.size(); ++i) {
            timings[i + 1].seconds += steps[i].seconds;
            timings[i + 1].flops += steps[i].flops;
        }
        t0 = Clock::now();
        const std::span<const float> out = engine_->output();
        for_row_pieces(tile.out_height, tile.out_width, threads, [&](uint32_t first, uint32_t end) {
            bool bad = false;
            for (uint32_t y = first; y < end; ++y) {
                const uint32_t oy = tile.out_y + y;
                const size_t row = size_t(tile.tensor_y + (oy - tile.in_y)) * tw + tile.tensor_x;
                for (uint32_t x = 0; x < tile.out_width; ++x) {
                    const uint32_t ox = tile.out_x + x;
                    const size_t at = row + (ox - tile.in_x);
                    for (uint32_t c = 0; c < 3; ++c) {
                        const float raw = out[c * plane + at];
                        const float v = color.decode(raw);
                        bad = bad || !std::isfinite(raw) || !std::isfinite(v);
                        if (aliased) {
                            staging[(size_t(oy) * width + ox) * 3 + c] = v;
                        } else {
                            request.output.store(ox, oy, c, v);
                        }
                    }
                }
            }
            if (bad) non_finite.store(true, std::memory_order_relaxed);
        });
        timings.back().seconds += since(t0);
    }
    // Finite weights can still overflow (fp16 weights near 65504 give +Inf everywhere): an output
    // of Inf/NaN is an error, never a silent success.
    if (non_finite.load()) {
        return make_error(ErrorCode::kFormatError, "unet: weights " + network_path_.string() +
                                                       " produce non-finite values (Inf/NaN) on this image; they are "
                                                       "out of range or corrupt");
    }
    if (aliased) {
        for (uint32_t y = 0; y < height; ++y) {
            for (uint32_t x = 0; x < width; ++x) {
                for (uint32_t c = 0; c < 3; ++c)
                    request.output.store(x, y, c, staging[(size_t(y) * width + x) * 3 + c]);
            }
        }
    }
    last_tile_count_ = tiles.tiles.size();
    last_timings_ = std::move(timings);
    control.report(1.0f);
    return {};
}

}  // namespace himalaya::denoise

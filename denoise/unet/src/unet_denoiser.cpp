#include <himalaya/denoise/unet/unet_denoiser.h>

#include <himalaya/denoise/unet/unet_transforms.h>

#include <algorithm>
#include <cmath>
#include <new>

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
        rules.fits = [&network, budget](uint32_t w, uint32_t h) {
            auto bytes = UnetEngine::estimate_bytes(network, w, h);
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
        auto engine = UnetEngine::create(*network, tiles.tile_width, tiles.tile_height);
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
    bool non_finite = false;
    for (size_t k = 0; k < tiles.tiles.size(); ++k) {
        if (control.cancelled()) return make_error(ErrorCode::kCancelled, "unet: denoising cancelled");
        const UnetTile& tile = tiles.tiles[k];
        std::span<float> in = engine_->input();
        std::fill(in.begin(), in.end(), 0.0f);
        for (uint32_t y = 0; y < tile.in_height; ++y) {
            const uint32_t iy = tile.in_y + y;
            const size_t row = size_t(tile.tensor_y + y) * tw + tile.tensor_x;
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
        HIMALAYA_TRY(engine_->run([&](double fraction) {
            control.report(float((double(k) + fraction) * tile_share));
            return !control.cancelled();
        }));
        const std::span<const float> out = engine_->output();
        for (uint32_t y = 0; y < tile.out_height; ++y) {
            const uint32_t oy = tile.out_y + y;
            const size_t row = size_t(tile.tensor_y + (oy - tile.in_y)) * tw + tile.tensor_x;
            for (uint32_t x = 0; x < tile.out_width; ++x) {
                const uint32_t ox = tile.out_x + x;
                const size_t at = row + (ox - tile.in_x);
                for (uint32_t c = 0; c < 3; ++c) {
                    const float raw = out[c * plane + at];
                    const float v = color.decode(raw);
                    non_finite = non_finite || !std::isfinite(raw) || !std::isfinite(v);
                    if (aliased) {
                        staging[(size_t(oy) * width + ox) * 3 + c] = v;
                    } else {
                        request.output.store(ox, oy, c, v);
                    }
                }
            }
        }
    }
    // Finite weights can still overflow (fp16 weights near 65504 give +Inf everywhere): an output
    // of Inf/NaN is an error, never a silent success.
    if (non_finite) {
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
    control.report(1.0f);
    return {};
}

}  // namespace himalaya::denoise

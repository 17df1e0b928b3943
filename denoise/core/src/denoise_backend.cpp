// Host image views and request validation.
#include <himalaya/base/half.h>
#include <himalaya/denoise/denoise_backend.h>

#include <cmath>
#include <cstring>

namespace himalaya::denoise {

namespace {

std::byte* pixel_address(const HostImageView& view, uint32_t x, uint32_t y) {
    return static_cast<std::byte*>(view.data) + size_t(y) * view.effective_row_stride() +
           size_t(x) * view.effective_pixel_stride();
}

std::string size_text(const HostImageView& view) {
    return std::to_string(view.width) + "x" + std::to_string(view.height);
}

// First byte past the last pixel of a valid view.
const std::byte* view_end(const HostImageView& view) {
    return static_cast<const std::byte*>(view.data) + size_t(view.height - 1) * view.effective_row_stride() +
           size_t(view.width - 1) * view.effective_pixel_stride() + pixel_format_size(view.format);
}

bool same_layout(const HostImageView& a, const HostImageView& b) {
    return a.data == b.data && a.format == b.format && a.width == b.width && a.height == b.height &&
           a.effective_pixel_stride() == b.effective_pixel_stride() &&
           a.effective_row_stride() == b.effective_row_stride();
}

bool overlaps(const HostImageView& a, const HostImageView& b) {
    const auto* a0 = static_cast<const std::byte*>(a.data);
    const auto* b0 = static_cast<const std::byte*>(b.data);
    return a0 < view_end(b) && b0 < view_end(a);
}

Status check_strides(const HostImageView& view, const char* what) {
    const size_t pixel = pixel_format_size(view.format);
    if (view.effective_pixel_stride() < pixel) {
        return make_error(ErrorCode::kInvalidArgument,
                          std::string(what) + " pixel stride " + std::to_string(view.effective_pixel_stride()) +
                              " is smaller than its pixel (" + std::to_string(pixel) + " bytes)");
    }
    if (view.effective_row_stride() < view.effective_pixel_stride() * view.width) {
        return make_error(ErrorCode::kInvalidArgument,
                          std::string(what) + " row stride " + std::to_string(view.effective_row_stride()) +
                              " is smaller than a row of " + std::to_string(view.width) + " pixels (" +
                              std::to_string(view.effective_pixel_stride() * view.width) + " bytes)");
    }
    return {};
}

}  // namespace

float HostImageView::load(uint32_t x, uint32_t y, uint32_t c) const {
    const std::byte* p = pixel_address(*this, x, y);
    if (pixel_format_is_half(format)) {
        uint16_t h = 0;
        std::memcpy(&h, p + size_t(c) * sizeof(uint16_t), sizeof(h));
        return base::half_to_float(h);
    }
    float f = 0.0f;
    std::memcpy(&f, p + size_t(c) * sizeof(float), sizeof(f));
    return f;
}

void HostImageView::store(uint32_t x, uint32_t y, uint32_t c, float v) const {
    std::byte* p = pixel_address(*this, x, y);
    const bool has_alpha = format == PixelFormat::kFloat4 || format == PixelFormat::kHalf4;
    if (pixel_format_is_half(format)) {
        const uint16_t h = base::float_to_half(v);
        std::memcpy(p + size_t(c) * sizeof(uint16_t), &h, sizeof(h));
        if (has_alpha && c == 2) {
            const uint16_t one = base::float_to_half(1.0f);
            std::memcpy(p + 3 * sizeof(uint16_t), &one, sizeof(one));
        }
        return;
    }
    std::memcpy(p + size_t(c) * sizeof(float), &v, sizeof(v));
    if (has_alpha && c == 2) {
        const float one = 1.0f;
        std::memcpy(p + 3 * sizeof(float), &one, sizeof(one));
    }
}

Result<DenoiseQuality> parse_denoise_quality(std::string_view name) {
    if (name.empty() || name == "high") return DenoiseQuality::kHigh;
    if (name == "balanced") return DenoiseQuality::kBalanced;
    if (name == "fast") return DenoiseQuality::kFast;
    return make_error(ErrorCode::kInvalidArgument,
                      "unknown denoise quality '" + std::string(name) + "' (available: fast, balanced, high)");
}

Status validate_denoise_device(std::string_view device) {
    if (device == "cpu" || device == "gpu" || device == "auto") return {};
    return make_error(ErrorCode::kInvalidArgument,
                      "unknown denoise device '" + std::string(device) + "' (expected cpu, gpu or auto)");
}

Status validate_backend_options(const DenoiseBackendOptions& options) {
    HIMALAYA_TRY(validate_denoise_device(options.device));
    if (options.threads > kMaxDenoiseThreads) {
        return make_error(ErrorCode::kInvalidArgument, "--threads " + std::to_string(options.threads) +
                                                           " is more than the " + std::to_string(kMaxDenoiseThreads) +
                                                           " worker threads a denoiser accepts");
    }
    return {};
}

Status validate_request(const DenoiseRequest& request) {
    if (!request.color.valid()) {
        return make_error(ErrorCode::kInvalidArgument, "color image is missing or empty");
    }
    if (!request.output.valid()) {
        return make_error(ErrorCode::kInvalidArgument, "output image is missing or empty");
    }
    if (request.normal.data != nullptr && request.albedo.data == nullptr) {
        return make_error(ErrorCode::kInvalidArgument, "normal requires albedo (normal given without albedo)");
    }
    struct Named {
        const HostImageView* view;
        const char* name;
    };
    const Named views[] = {{&request.color, "color"},
                           {&request.albedo, "albedo"},
                           {&request.normal, "normal"},
                           {&request.output, "output"}};
    for (const Named& v : views) {
        if (v.view->data == nullptr) continue;  // optional and absent
        if (v.view->width != request.color.width || v.view->height != request.color.height) {
            return make_error(ErrorCode::kInvalidArgument, std::string(v.name) + " is " + size_text(*v.view) +
                                                               " but color is " + size_text(request.color));
        }
        HIMALAYA_TRY(check_strides(*v.view, v.name));
    }
    for (const Named& v : views) {
        if (v.view->data == nullptr || v.view == &request.output) continue;
        if (overlaps(request.output, *v.view) && !same_layout(request.output, *v.view)) {
            return make_error(ErrorCode::kInvalidArgument,
                              std::string("output overlaps ") + v.name +
                                  " without aliasing it exactly (same data, format and strides)");
        }
    }
    if (request.hdr && request.srgb) {
        return make_error(ErrorCode::kInvalidArgument, "srgb applies only to LDR color, but hdr is set");
    }
    if (!std::isnan(request.input_scale) && !(std::isfinite(request.input_scale) && request.input_scale > 0.0f)) {
        return make_error(ErrorCode::kInvalidArgument,
                          "input_scale " + std::to_string(request.input_scale) +
                              " must be positive and finite (or NaN for automatic exposure)");
    }
    return {};
}

}  // namespace himalaya::denoise
